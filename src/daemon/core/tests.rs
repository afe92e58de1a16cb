//! Unit tests of `core` (the module's private items through `super::*`).

use super::*;
use crate::plc::ControlWord;

const CONTROL_ENABLE: u16 = ControlWord::ENABLE;
const CONTROL_SHADOW: u16 = ControlWord::SHADOW;

use crate::daemon::validate::sample_read as raw;

/// Runs `n` good cycles of 10 ms starting at `t0`; returns the last report and the time.
fn run(core: &mut CycleCore, t0: f64, n: usize, cw: u16, demand: f64) -> (CycleReport, f64) {
    let mut t = t0;
    let mut last = None;
    for _ in 0..n {
        let hb = (t * 100.0).round() as u16;
        let r = core.step(Ok((raw(hb, cw, demand), t)), t + 0.001);
        assert!(r.outputs.acceleration_command.is_finite());
        last = Some(r);
        t += 0.01;
    }
    (last.unwrap(), t)
}

#[test]
fn enable_request_goes_active_and_sets_only_the_active_bit_family() {
    let mut core = CycleCore::new(&Settings::default()).unwrap();
    // demand 0: the fixed read stands still (a demand it never follows would be
    // `inconsistent_input`)
    let (r, _) = run(&mut core, 0.0, 200, CONTROL_ENABLE, 0.0);
    assert_eq!(r.mode, Mode::Active);
    assert!(
        r.outputs.status_word.has(StatusWord::ACTIVE),
        "{:?}",
        r.outputs.status_word
    );
    assert!(!r.outputs.status_word.has(StatusWord::FAULT));
    assert!(!r.outputs.status_word.has(StatusWord::SHADOW));
    assert!(
        r.outputs.frequency_hz > 0.09 && r.outputs.frequency_hz < 0.11,
        "{}",
        r.outputs.frequency_hz
    );
}

#[test]
fn shadow_writes_the_operator_demand() {
    let mut core = CycleCore::new(&Settings::default()).unwrap();
    let (r, _) = run(&mut core, 0.0, 100, CONTROL_SHADOW | CONTROL_ENABLE, 0.37);
    assert_eq!(r.mode, Mode::Shadow);
    assert_eq!(r.outputs.acceleration_command, 0.37);
    assert!(r.outputs.status_word.has(StatusWord::SHADOW));
    assert!(!r.outputs.status_word.has(StatusWord::ACTIVE));
}

#[test]
fn lost_plc_faults_at_once_writes_no_stale_command_and_recovers_with_hysteresis() {
    let mut s = Settings::default(); // 200 ms recovery = 20 cycles
    s.cycle.max_coast_ms = 0.0; // no coasting: the first missing read faults
    let mut core = CycleCore::new(&s).unwrap();
    let (_, t) = run(&mut core, 0.0, 150, CONTROL_ENABLE, 0.3);
    let hb0 = core
        .step(Err(DaemonFault::PlcUnreachable), t)
        .outputs
        .daemon_heartbeat;
    let r = core.step(Err(DaemonFault::PlcUnreachable), t + 0.01);
    assert_eq!(r.mode, Mode::Fault);
    assert_eq!(
        r.outputs.acceleration_command, 0.0,
        "no fresh demand: nothing to copy"
    );
    assert_eq!(
        r.outputs.status_word,
        StatusWord(StatusWord::FAULT | StatusWord::STALE_INPUT)
    );
    assert_eq!(
        r.outputs.daemon_heartbeat,
        hb0.wrapping_add(1),
        "heartbeat keeps counting"
    );
    assert!(r.transition.is_none(), "same fault: no new transition");
    // back: 19 good cycles still in FAULT (bypass = operator demand), the 20th recovers
    let (r, t) = run(&mut core, t + 0.02, 19, CONTROL_ENABLE, 0.3);
    assert_eq!(r.mode, Mode::Fault);
    assert_eq!(r.outputs.acceleration_command, 0.3);
    assert!(!r.outputs.status_word.has(StatusWord::ACTIVE));
    let (r, t) = run(&mut core, t, 1, CONTROL_ENABLE, 0.3);
    assert!(matches!(
        r.transition,
        Some(Transition::Recovered { cycles: 20, .. })
    ));
    let (r, _) = run(&mut core, t, 150, CONTROL_ENABLE, 0.0);
    assert_eq!(r.mode, Mode::Active);
}

#[test]
fn garbage_from_the_plc_never_reaches_the_wire() {
    let mut core = CycleCore::new(&Settings::default()).unwrap();
    let values = [f64::NAN, f64::INFINITY, -1e38, 1e-45, 0.0, 1e9];
    let mut t = 0.0;
    for (i, v) in values.iter().enumerate() {
        for field in [
            Signal::TrolleyPosition,
            Signal::TrolleyVelocity,
            Signal::CableLength,
            Signal::Mass,
            Signal::SwayAngle,
            Signal::OperatorAcceleration,
        ] {
            let r = raw(i as u16 * 8 + field as u16, CONTROL_ENABLE, 0.2).with(field, *v);
            let rep = core.step(Ok((r, t)), t);
            let o = rep.outputs;
            assert!(o.acceleration_command.is_finite() && o.acceleration_command.abs() <= 10.0);
            assert!(o.frequency_hz.is_finite() && o.sway_angle.is_finite());
            if rep.fault.is_some() {
                assert!(!o.status_word.has(StatusWord::ACTIVE));
            }
            t += 0.01;
        }
    }
}

#[test]
fn shutdown_clears_active_and_copies_a_fresh_demand_only() {
    let mut core = CycleCore::new(&Settings::default()).unwrap();
    let (_, t) = run(&mut core, 0.0, 50, CONTROL_ENABLE, 0.25);
    let o = core.shutdown_outputs(t);
    assert_eq!(o.status_word, StatusWord(0));
    assert_eq!(o.acceleration_command, 0.25);
    let o = core.shutdown_outputs(t + 1.0);
    assert_eq!(
        o.acceleration_command, 0.0,
        "demand older than its TTL is not copied"
    );
}

/// Defect: bypass copied the operator demand unclamped (5.0 m/s^2 was written while
/// `max_acceleration` is 1). Every mode clamps, flags bit 6. A demand beyond 2 x the
/// limit is no operator's (the validator's range for the signal): refused, and not copied.
#[test]
fn the_operator_demand_is_clamped_to_the_limits_in_every_mode() {
    for cw in [0, CONTROL_SHADOW | CONTROL_ENABLE, CONTROL_ENABLE] {
        let mut core = CycleCore::new(&Settings::default()).unwrap();
        let (r, t) = run(&mut core, 0.0, 50, cw, 1.8);
        assert_eq!(r.outputs.acceleration_command.abs(), 1.0, "cw {cw}: {r:?}");
        assert!(r.outputs.status_word.has(StatusWord::COMMAND_LIMITED));
        let (r, t) = run(&mut core, t, 5, cw, -1.9);
        assert!(r.outputs.acceleration_command >= -1.0, "{r:?}");
        assert!(r.outputs.status_word.has(StatusWord::COMMAND_LIMITED));
        // FAULT (an invalid cable length): bypass copies the demand, clamped
        let bad = raw(4242, cw, 1.8).with(Signal::CableLength, f64::NAN);
        let r = core.step(Ok((bad, t)), t);
        assert_eq!(r.mode, Mode::Fault);
        assert_eq!(r.outputs.acceleration_command, 1.0);
        assert!(r.outputs.status_word.has(StatusWord::COMMAND_LIMITED));
        // the last fresh demand (-1.9), clamped (with ENABLE the fixed read never follows
        // the daemon's command: `inconsistent_input`, so no demand of it is fresh)
        let fresh = if cw == CONTROL_ENABLE { 0.0 } else { -1.0 };
        assert_eq!(core.shutdown_outputs(t).acceleration_command, fresh);
        // 5 m/s^2: the validator's invalid input (it was the controller's
        // `demand_out_of_range`, with the demand copied clamped), so 0 is written
        let r = core.step(Ok((raw(4243, cw, 5.0), t + 0.01)), t + 0.01);
        assert_eq!(
            r.fault,
            Some(DaemonFault::InvalidInput(Signal::OperatorAcceleration))
        );
        assert_eq!((r.mode, r.outputs.acceleration_command), (Mode::Fault, 0.0));
    }
    // within the limits: not flagged, copied exactly
    let mut core = CycleCore::new(&Settings::default()).unwrap();
    let (r, _) = run(&mut core, 0.0, 50, 0, 0.4);
    assert_eq!(r.outputs.acceleration_command, 0.4);
    assert!(!r.outputs.status_word.has(StatusWord::COMMAND_LIMITED));
}

/// Defect: a write the PLC refuses left the daemon ACTIVE. It is a fault
/// (`write_rejected`) from the next cycle until writes are taken again.
#[test]
fn a_refused_write_faults_the_next_cycle_and_recovers_with_hysteresis() {
    let mut core = CycleCore::new(&Settings::default()).unwrap();
    // The fixed read stands still: ACTIVE on it with demand 0 (a demand the velocity
    // never follows is `inconsistent_input`).
    let (r, t) = run(&mut core, 0.0, 200, CONTROL_ENABLE, 0.0);
    assert_eq!(r.mode, Mode::Active);
    core.write_done(Some(DaemonFault::WriteRejected));
    let r = core.step(Ok((raw(5000, CONTROL_ENABLE, 0.3), t)), t);
    assert_eq!(r.fault, Some(DaemonFault::WriteRejected));
    assert_eq!(r.mode, Mode::Fault);
    assert!(!r.outputs.status_word.has(StatusWord::ACTIVE));
    assert!(r.outputs.status_word.has(StatusWord::FAULT));
    assert_eq!(r.outputs.acceleration_command, 0.3, "bypass: the demand");
    assert!(matches!(
        r.transition,
        Some(Transition::Faulted {
            reason: DaemonFault::WriteRejected,
            ..
        })
    ));
    // still refused: same episode, no new transition
    core.write_done(Some(DaemonFault::WriteRejected));
    let r = core.step(Ok((raw(5001, CONTROL_ENABLE, 0.3), t + 0.01)), t + 0.01);
    assert!(r.transition.is_none() && r.mode == Mode::Fault);
    core.write_done(None);
    let (r, _) = run(&mut core, t + 0.02, 200, CONTROL_ENABLE, 0.0);
    assert_eq!(r.mode, Mode::Active);
}

/// Defect: a raw mass above `controller.mass_max` stayed ACTIVE for 2 s (the check was on
/// the filtered mass). It faults on the first such read.
#[test]
fn a_raw_mass_above_mass_max_faults_at_once() {
    let mut core = CycleCore::new(&Settings::default()).unwrap(); // mass_max 100 t
    let (r, t) = run(&mut core, 0.0, 200, CONTROL_ENABLE, 0.0);
    assert_eq!(r.mode, Mode::Active);
    let heavy = raw(6000, CONTROL_ENABLE, 0.0).with(Signal::Mass, 150_000.0);
    let r = core.step(Ok((heavy, t)), t);
    assert_eq!(
        r.fault,
        Some(DaemonFault::Controller(
            crate::control::FaultReason::MassOutOfRange
        ))
    );
    assert!(!r.outputs.status_word.has(StatusWord::ACTIVE));
}

#[test]
fn payload_offset_is_the_equivalent_pendulum_length_times_the_angle() {
    // f of a 25 m simple pendulum: L_e = g / w^2 = 25 m, phi = 0.01 rad -> 0.25 m.
    let f = (9.81f64 / 25.0).sqrt() / (2.0 * std::f64::consts::PI);
    assert!((payload_offset(9.81, f, 0.01) - 0.25).abs() < 1e-12);
    assert!((payload_offset(9.81, f, -0.02) + 0.5).abs() < 1e-12);
    assert!(payload_offset(9.81, 0.0, 0.01).is_nan());
    assert!(payload_offset(9.81, f, f64::NAN).is_nan());
}
