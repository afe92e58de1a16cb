//! One trust authority: the ranges only the controller used to hold (a velocity beyond
//! 1.5 x `max_speed`, a demand beyond 2 x `max_acceleration`, a cable length outside
//! `controller.cable_length_min..=max`) are rows of the daemon's one range table. A read
//! with such a value is refused by the daemon's validator under its own fault name
//! (`invalid_input`, the signal named), counted, the crane in bypass, and ACTIVE returns
//! after the one recovery setting (`cycle.recovery_ms`), not after a recovery of the
//! controller's own on top of it.

use super::{counter, parked};
use antisway::control::Mode;
use antisway::daemon::core::CycleReport;
use antisway::daemon::DaemonFault;
use antisway::plc::{Signal, StatusWord, Value};
use antisway::settings::Settings;

fn active(r: &CycleReport) -> bool {
    r.outputs.status_word.has(StatusWord::ACTIVE)
}

#[test]
fn a_value_only_the_controller_refused_is_the_validators_invalid_input_counted_bypass() {
    let s = Settings::default();
    let c = &s.controller;
    let v = 1.6 * c.limits.max_speed;
    // (what is forced, the signal named): the demand is the operator's intent only while
    // the PLC gives no speed reference (NaN = not provided)
    let cases = [
        (vec![(Signal::TrolleyVelocity, v)], Signal::TrolleyVelocity),
        (vec![(Signal::TrolleyVelocity, -v)], Signal::TrolleyVelocity),
        (
            vec![(Signal::OperatorSpeedReference, v)],
            Signal::OperatorSpeedReference,
        ),
        (
            vec![
                (Signal::OperatorSpeedReference, f64::NAN),
                (
                    Signal::OperatorAcceleration,
                    2.5 * c.limits.max_acceleration,
                ),
            ],
            Signal::OperatorAcceleration,
        ),
        (
            vec![(Signal::CableLength, c.cable_length_max + 1.0)],
            Signal::CableLength,
        ),
    ];
    let recovery = s.cycle.recovery_ms / 1000.0;
    for (forced, signal) in cases {
        let mut h = parked();
        h.run_until(5.0, active).expect("never ACTIVE");
        h.run(1.0);
        let episodes = counter(&h, "antisway_faults_total{reason=\"invalid_input\"}");
        let series = format!(
            "antisway_invalid_inputs_total{{signal=\"{}\"}}",
            signal.name()
        );
        let rejected = counter(&h, &series);
        for &(sig, x) in &forced {
            h.force(sig, Value::Number(x));
        }
        let bad = forced[forced.len() - 1].1;
        for k in 0..30 {
            let r = h.cycle();
            let label = format!("{signal:?} = {bad}, cycle {k}");
            assert_eq!(r.fault, Some(DaemonFault::InvalidInput(signal)), "{label}");
            assert_eq!(r.mode, Mode::Fault, "{label}");
            assert!(
                r.controller.is_none(),
                "the controller is not stepped: {label}"
            );
            assert!(r.rejected.contains(signal), "{label}");
            let w = r.outputs.status_word;
            assert!(
                w.has(StatusWord::FAULT) && !w.has(StatusWord::ACTIVE),
                "{label}"
            );
            // bypass: the operator's demand (0 here), or 0 when the demand is the bad value
            assert_eq!(r.outputs.acceleration_command, 0.0, "{label}");
        }
        assert_eq!(
            counter(&h, "antisway_faults_total{reason=\"invalid_input\"}"),
            episodes + 1.0,
            "one episode: {signal:?}"
        );
        assert!(
            counter(&h, &series) > rejected,
            "{series} not counted for {bad}"
        );
        for &(sig, _) in &forced {
            h.release(sig);
        }
        let t0 = h.time();
        let back = h
            .run_until(3.0, active)
            .map(|(_, t)| t - t0)
            .expect("not ACTIVE again");
        println!("{signal:?} = {bad}: ACTIVE again {back:.2} s after the release");
        // The one recovery (200 ms) and a cycle or two of the write, not the controller's
        // former second (1.2 s in all).
        assert!(
            back >= recovery - 1e-9 && back <= recovery + 0.05,
            "{signal:?}: ACTIVE again after {back} s"
        );
    }
}
