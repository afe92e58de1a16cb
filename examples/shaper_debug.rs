use antisway::control::{Controller, ControllerInputs, ControllerSettings, ShaperKind};
use antisway::model::CraneParams;
fn main() {
    let s = ControllerSettings {
        feedback: false,
        shaper: ShaperKind::Zv,
        ..ControllerSettings::default()
    };
    let mut c = Controller::new(CraneParams::default(), s, 0.01).unwrap();
    let (mut x, mut v) = (0.0f64, 0.0f64);
    for k in 0..2500 {
        let t = k as f64 * 0.01;
        let op = if t < 6.0 {
            0.5
        } else if t < 13.33 {
            0.0
        } else if t < 19.33 {
            -0.5
        } else {
            0.0
        };
        let o = c.step(
            &ControllerInputs {
                trolley_position: x,
                trolley_velocity: v,
                cable_length: 35.0,
                mass: 50e3,
                sway_angle: None,
                operator_acceleration: op,
                enable: true,
                shadow: false,
            },
            0.01,
        );
        x += v * 0.01 + 0.5 * o.acceleration * 1e-4;
        v += o.acceleration * 0.01;
        if k % 50 == 0 {
            println!(
                "{t:5.2} op {op:5.2} cmd {:7.4} as {:7.4} f {:.4} x {x:7.3} v {v:6.3}",
                o.acceleration, o.anti_sway_acceleration, o.frequency_hz
            );
        }
    }
}
