//! Closed-loop checks of the controller on the NONLINEAR crane model (Eq. 22-27).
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
                shaper: v.shaper,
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
    // Sway at the end must be gone for the drift check to mean anything.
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

#[test]
fn ssc_feedback_halves_residual_sway_on_the_grid_and_does_not_drift() {
    let none_end = run(Control::None, 50e3, 25.0, 25.0, 0.0).final_position;
    let mut report = String::new();
    for mass in [20e3, 50e3, 80e3] {
        for lo in [15.0, 25.0, 35.0] {
            let base = run(Control::None, mass, lo, lo, 0.0);
            // 60 s more than the residual window: the drift is judged once the sway has died.
            let ssc = run(Control::Ssc(SSC), mass, lo, lo, 60.0);
            let est = run(
                Control::Ssc(Variant {
                    sensor: false,
                    ..SSC
                }),
                mass,
                lo,
                lo,
                60.0,
            );
            report += &format!(
                "{:3.0} t {lo:2.0} m: none {:6.3} m, ssc {:6.3} m ({:4.1}%), sensorless {:6.3} m, drift {:+.4} m (sensorless {:+.4} m)\n",
                mass / 1e3,
                base.residual,
                ssc.residual,
                100.0 * ssc.residual / base.residual,
                est.residual,
                ssc.final_position - none_end,
                est.final_position - none_end,
            );
            assert!(
                ssc.residual <= 0.5 * base.residual,
                "{mass} kg {lo} m: {ssc:?} vs {base:?}\n{report}"
            );
            assert!(
                (ssc.final_position - none_end).abs() < 0.05,
                "drift {mass} kg {lo} m: {} vs {none_end}\n{report}",
                ssc.final_position
            );
            assert!(
                (est.final_position - none_end).abs() < 0.05,
                "sensorless drift {mass} kg {lo} m: {}\n{report}",
                est.final_position
            );
        }
    }
    println!("{report}");
}

#[test]
fn per_cycle_retuning_stays_stable_while_hoisting_and_a_frozen_delay_does_not() {
    let mut report = String::new();
    for (lo0, lo1) in [(15.0, 35.0), (35.0, 15.0)] {
        let base = run(Control::None, 50e3, lo0, lo1, 30.0);
        let tuned = run(Control::Ssc(SSC), 50e3, lo0, lo1, 30.0);
        let frozen = run(
            Control::Ssc(Variant {
                retune: false,
                ..SSC
            }),
            50e3,
            lo0,
            lo1,
            30.0,
        );
        report += &format!(
            "{lo0} -> {lo1} m: none {:.3} m, per-cycle {:.3} m (tail {:.4}), frozen {:.3} m (tail {:.4})\n",
            base.residual, tuned.residual, tuned.tail, frozen.residual, frozen.tail
        );
        assert!(tuned.residual < 0.5 * base.residual, "{report}");
        assert!(frozen.residual > tuned.residual, "{report}");
    }
    println!("{report}");
}
