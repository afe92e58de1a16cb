//! Free decay of an initial sway under SSC on the nonlinear model: measured damping ratio
//! (log decrement of |x - u| peaks) against the root analysis.
use antisway::control::tuning::analyse;
use antisway::control::{Controller, ControllerInputs, ControllerSettings};
use antisway::model::{CraneParams, Hoist, NonlinearModel, Trolley};
fn env(name: &str, d: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}
fn main() {
    let kc = env("KC", 0.4);
    let cf = env("CF", 0.25);
    let p = CraneParams::default();
    let pred = analyse(kc, cf).unwrap();
    for (m, lo) in [(20e3, 15.0), (50e3, 25.0), (80e3, 35.0)] {
        let plant = NonlinearModel::new(p, m).unwrap();
        // payload 0.5 m behind the trolley: equilibrium at -0.5, trolley at 0
        let mut s = plant.equilibrium(-0.5, lo);
        let mut tr = Trolley::at_rest(0.0);
        let settings = ControllerSettings {
            gain: kc,
            delay_fraction: cf,
            ..ControllerSettings::default()
        };
        let mut c = Controller::new(p, settings, 0.01).unwrap();
        let mut peaks = vec![];
        let (mut prev, mut prev2) = (0.0f64, 0.0f64);
        for k in 0..6000 {
            let o = c.step(
                &ControllerInputs {
                    trolley_position: tr.position,
                    trolley_velocity: tr.velocity,
                    cable_length: lo,
                    mass: m,
                    sway_angle: Some(plant.sway_angle(&s, tr.position)),
                    operator_acceleration: 0.0,
                    enable: true,
                    shadow: false,
                },
                0.01,
            );
            tr.acceleration = o.acceleration;
            for _ in 0..10 {
                plant.step(&mut s, tr, Hoist::fixed(lo), 1e-3);
                tr = tr.advanced(1e-3);
            }
            let y = (s.x - tr.position).abs();
            if prev > prev2 && prev > y && k > 1 {
                peaks.push((k as f64 * 0.01, prev));
            }
            prev2 = prev;
            prev = y;
        }
        let ps: Vec<_> = peaks
            .iter()
            .take(8)
            .map(|(t, v)| format!("{t:.1}:{v:.3}"))
            .collect();
        // half-period log decrement
        let n = peaks.len().min(6);
        let mut zs = vec![];
        for i in 1..n {
            let d = (peaks[i - 1].1 / peaks[i].1).ln();
            zs.push(d / (d * d + std::f64::consts::PI.powi(2)).sqrt());
        }
        println!(
            "{m} {lo}: peaks {ps:?}\n   measured zeta per half period {zs:.3?}, predicted {:.3}",
            pred.damping
        );
    }
}
