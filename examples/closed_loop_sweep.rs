//! Parameter sweep twin of tests/offline/control/closed_loop.rs. Closed-loop checks of the controller on the NONLINEAR crane model (Eq. 22-27).
//!
//! Harness: ideal trolley drive (the acceleration command integrated exactly to trolley
//! velocity and position), the nonlinear model stepped at 1 ms, the controller at 10 ms with
//! the command held over its cycle. Operator: 40 m at up to 3 m/s and 0.5 m/s^2 (stops at
//! 19.33 s). Residual sway = max |x - u| from 5 s to 30 s after the operator's motion ends.

use antisway::control::{Controller, ControllerInputs, ControllerSettings, ShaperKind, SwaySource};
use antisway::model::{CraneParams, Hoist, NonlinearModel, State, Trolley};

const CYCLE: f64 = 0.01;
const SUBSTEPS: usize = 10;
const ACCEL: f64 = 0.5;
const SPEED: f64 = 3.0;
const DISTANCE: f64 = 40.0;

/// End of the operator's motion [s].
fn t_stop() -> f64 {
    2.0 * SPEED / ACCEL + (DISTANCE - SPEED * SPEED / ACCEL) / SPEED
}

/// The operator's acceleration demand at time t: accelerate, cruise, brake.
fn demand(t: f64) -> f64 {
    let ta = SPEED / ACCEL;
    let stop = t_stop();
    if t < ta {
        ACCEL
    } else if t < stop - ta {
        0.0
    } else if t < stop {
        -ACCEL
    } else {
        0.0
    }
}

#[derive(Debug, Clone, Copy)]
enum Control {
    None,
    Ssc(Variant),
}

#[derive(Debug, Clone, Copy)]
struct Variant {
    sensor: bool,
    retune: bool,
    shaper: ShaperKind,
}

const SSC: Variant = Variant {
    sensor: true,
    retune: true,
    shaper: ShaperKind::None,
};

#[derive(Debug, Clone, Copy)]
struct Outcome {
    residual: f64,
    peak: f64,
    final_position: f64,
    /// Largest |x - u| over the last 5 s (growing or not).
    tail: f64,
}

fn run(control: Control, mass: f64, lo0: f64, lo1: f64, extra: f64) -> Outcome {
    let params = CraneParams::default();
    let plant = NonlinearModel::new(params, mass).unwrap();
    let mut state: State = plant.equilibrium(0.0, lo0);
    let mut trolley = Trolley::at_rest(0.0);
    let stop = t_stop();
    let hoist_rate = (lo1 - lo0) / stop;
    let mut lo = lo0;
    let mut controller = match control {
        Control::None => None,
        Control::Ssc(v) => {
            let settings = ControllerSettings {
                sway_source: if v.sensor {
                    SwaySource::Sensor
                } else {
                    SwaySource::Estimate
                },
                retune_every_cycle: v.retune,
                shaper: match std::env::var("SHAPER").as_deref() {
                    Ok("zv") => ShaperKind::Zv,
                    Ok("zvd") => ShaperKind::Zvd,
                    Ok("ei") => ShaperKind::Ei,
                    _ => v.shaper,
                },
                feedback: env("FB", 1.0) > 0.5,
                frequency_model: if env("RIGID", 0.0) > 0.5 {
                    antisway::model::FrequencyModel::Rigid
                } else {
                    antisway::model::FrequencyModel::Elastic
                },
                shaper_tuning: if env("OPEN", 0.0) > 0.5 {
                    antisway::control::ShaperTuning::OpenLoop
                } else {
                    antisway::control::ShaperTuning::ClosedLoop
                },
                gain: env("KC", 0.6),
                delay_fraction: env("CF", 0.2),
                limits: antisway::control::Limits {
                    max_correction: env("MAXC", 1.5),
                    max_jerk: env("JERK", 4.0),
                    max_acceleration: env("AMAX", 1.0),
                    ..Default::default()
                },
                tracking: antisway::control::TrackingSettings {
                    bandwidth: env("TBW", 1.0),
                    damping: 1.0,
                },
                ..ControllerSettings::default()
            };
            Some(Controller::new(params, settings, CYCLE).unwrap())
        }
    };
    let t_end = stop + 30.0 + extra;
    let n = (t_end / CYCLE).round() as usize;
    let mut out = Outcome {
        residual: 0.0,
        peak: 0.0,
        final_position: 0.0,
        tail: 0.0,
    };
    for k in 0..n {
        let t = k as f64 * CYCLE;
        let op = demand(t);
        let cmd = match controller.as_mut() {
            None => op,
            Some(c) => {
                let inputs = ControllerInputs {
                    trolley_position: trolley.position,
                    trolley_velocity: trolley.velocity,
                    cable_length: lo,
                    mass,
                    sway_angle: Some(plant.sway_angle(&state, trolley.position)),
                    operator_acceleration: op,
                    enable: true,
                    shadow: false,
                    ..ControllerInputs::default()
                };
                let o = c.step(&inputs, CYCLE);
                assert!(o.acceleration.is_finite());
                o.acceleration
            }
        };
        trolley.acceleration = cmd;
        let rate = if t < stop { hoist_rate } else { 0.0 };
        for _ in 0..SUBSTEPS {
            let h = CYCLE / SUBSTEPS as f64;
            plant.step(&mut state, trolley, Hoist { length: lo, rate }, h);
            trolley = trolley.advanced(h);
            lo += rate * h;
        }
        let t1 = t + CYCLE;
        let sway = (state.x - trolley.position).abs();
        if t1 <= stop {
            out.peak = out.peak.max(sway);
        }
        if t1 >= stop + 5.0 && t1 <= stop + 30.0 {
            out.residual = out.residual.max(sway);
        }
        if t1 >= t_end - 5.0 {
            out.tail = out.tail.max(sway);
        }
    }
    out.final_position = trolley.position;
    out
}

fn env(name: &str, d: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

/// The simulator's gust case: 50 t at 25 m, trolley at rest, half-sine 8 kN horizontal
/// force on the payload for 3 s from 2 s; residual = max |x - u| 5 s .. 30 s after it ends.
fn gust(control: bool) -> f64 {
    let params = CraneParams::default();
    let (mass, lo) = (50e3, 25.0);
    let plant = NonlinearModel::new(params, mass).unwrap();
    let mut state = plant.equilibrium(0.0, lo);
    let mut trolley = Trolley::at_rest(0.0);
    let settings = ControllerSettings {
        gain: env("KC", 0.6),
        delay_fraction: env("CF", 0.2),
        ..ControllerSettings::default()
    };
    let mut c = Controller::new(params, settings, CYCLE).unwrap();
    let mut residual: f64 = 0.0;
    for k in 0..4000 {
        let t = k as f64 * CYCLE;
        let o = c.step(
            &ControllerInputs {
                trolley_position: trolley.position,
                trolley_velocity: trolley.velocity,
                cable_length: lo,
                mass,
                sway_angle: Some(plant.sway_angle(&state, trolley.position)),
                operator_acceleration: 0.0,
                enable: control,
                shadow: false,
                ..ControllerInputs::default()
            },
            CYCLE,
        );
        trolley.acceleration = o.acceleration;
        for j in 0..SUBSTEPS {
            let h = CYCLE / SUBSTEPS as f64;
            let tt = t + j as f64 * h;
            plant.step(&mut state, trolley, Hoist::fixed(lo), h);
            if (2.0..5.0).contains(&tt) {
                let f = 8000.0 * (std::f64::consts::PI * (tt - 2.0) / 3.0).sin();
                state.vx += f / mass * h;
            }
            trolley = trolley.advanced(h);
        }
        let t1 = t + CYCLE;
        if (10.0..=35.0).contains(&t1) {
            residual = residual.max((state.x - trolley.position).abs());
        }
    }
    residual
}

fn main() {
    if env("GUST", 0.0) > 0.5 {
        let (a, b) = (gust(false), gust(true));
        println!("gust: none {a:.3} ssc {b:.3} ({:.1}%)", 100.0 * b / a);
        return;
    }
    let none_end = run(Control::None, 50e3, 25.0, 25.0, 0.0).final_position;
    let mut worst: f64 = 0.0;
    for mass in [20e3, 50e3, 80e3] {
        for lo in [15.0, 25.0, 35.0] {
            let base = run(Control::None, mass, lo, lo, 0.0);
            let ssc = run(Control::Ssc(SSC), mass, lo, lo, 60.0);
            let r = ssc.residual / base.residual;
            worst = worst.max(r);
            println!("{:3.0} t {lo:2.0} m: none {:6.3} ssc {:6.3} ({:5.1}%) peak {:6.3}/{:6.3} drift {:+.4}",
                mass / 1e3, base.residual, ssc.residual, 100.0 * r, ssc.peak, base.peak, ssc.final_position - none_end);
        }
    }
    println!("worst ratio {:.1}%", 100.0 * worst);
}
