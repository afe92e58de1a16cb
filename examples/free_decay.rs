//! Free decay of an initial sway under SSC on the nonlinear model: measured damping ratio
//! (log decrement of |x - u| peaks) against the root analysis.
use antisway::control::feedback::tuning::analyse;
use antisway::control::{Controller, ControllerInputs, ControllerSettings};
use antisway::model::sway_mode;
use antisway::model::FrequencyModel;
use antisway::model::{CraneParams, Hoist, NonlinearModel, Trolley};
fn env(name: &str, d: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}
fn main() {
    let kc = env("KC", 0.6);
    let cf = env("CF", 0.2);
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
                    ..ControllerInputs::default()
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
        // Envelope decay rate: largest |x - u| over periods 1 and 3 after the release.
        let mode = sway_mode(&p, FrequencyModel::Elastic, lo, m);
        let t = mode.period;
        let env_in = |a: f64, b: f64| {
            peaks
                .iter()
                .filter(|(x, _)| *x >= a && *x < b)
                .map(|p| p.1)
                .fold(0.0, f64::max)
        };
        let a1 = env_in(t, 2.0 * t);
        let a3 = env_in(3.0 * t, 4.0 * t);
        let rate = (a1 / a3).ln() / (2.0 * t);
        println!(
            "{:.0} t {lo} m: envelope {a1:.3} m -> {a3:.3} m two periods later: decay rate {:.3} w \
             (root analysis: rightmost {:.3} w, pendulum root {:.3} w, zeta {:.3})",
            m / 1e3,
            rate / mode.omega,
            -pred.abscissa,
            -pred.dominant.re,
            pred.damping
        );
    }
}
