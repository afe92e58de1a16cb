//! Input trust: the ONE place that judges the values of a PLC read. Decoding is total (a
//! NaN, an infinity or a sentinel arrives here as a value); this module turns the read into
//! controller inputs, or says why it must not be acted on. Pure: the caller passes the
//! times (seconds on a monotonic clock).
//!
//! The rules, in order:
//! - a read older than `cycle.max_input_age_ms` (its time to live) describes a crane that
//!   may have moved on: FAULT stale input;
//! - a PLC heartbeat that has not ADVANCED (forward difference modulo 2^16 in 1..=32767)
//!   for longer than `cycle.heartbeat_timeout_ms` means a frozen PLC repeating old values:
//!   FAULT heartbeat frozen (a register alternating between two values, or running
//!   backwards, is frozen; `trust_window::HeartbeatWatch`);
//! - position, velocity, cable length and operator demand must be finite and within their
//!   row of the one range table (`plc::plausible`, filled by `PhysicalLimits::for_settings`:
//!   velocity and speed reference within 1.5 x `controller.limits.max_speed`, demand within
//!   2 x `max_acceleration`, cable length within `controller.cable_length_min..=max`), else
//!   FAULT invalid input naming the signal; the operator's demand is the joystick speed
//!   reference when the PLC gives one (NaN = not provided), else the acceleration demand.
//!   The controller checks none of these again: what it is stepped on has passed here;
//! - the mass must be physically possible when finite (else FAULT), and a raw reading
//!   above `controller.mass_max` faults at once (mass out of range); a NaN/infinite mass
//!   (or its sentinel) is passed on as NaN and the controller's load-cell filter holds the
//!   last good value for at most `control::sense::mass_filter::MAX_HELD_SAMPLES` steps (status
//!   bit 12), then faults, which the daemon reports as invalid input: mass; more than
//!   `cycle.max_invalid_share` of the readings of the last `cycle.invalid_window_ms`
//!   non-finite is FAULT invalid input: mass even when no two are consecutive;
//! - a mapped sway sensor with no usable value (NaN, sentinel, infinity, beyond
//!   `max_abs_sway`) is dropped for this cycle, not a fault (status bit 8, the sensorless
//!   estimate takes over); more than `cycle.max_invalid_share` of its readings dropped
//!   within the window and the sensor is treated as absent until the share is back below;
//! - positioning signals are optional: a NaN target means "no target", a non-finite hoist
//!   target or speed means "unknown"; none of them faults; an infinite target is refused
//!   (status bit 10, [`Validated::target_refused`]);
//! - reserved control-word bits are ignored (and counted);
//! - more than `cycle.max_mode_changes_per_s` control-word changes within a second is
//!   FAULT mode flapping until the word has been steady for `cycle.mode_steady_ms`.
//!
//! Every signal whose value was not used as read is in [`Validated::rejected`] (the
//! `antisway_invalid_inputs_total` counter counts it once per cycle).

use crate::control::{ControllerInputs, FaultReason};
pub use crate::plc::plausible::PhysicalLimits;
use crate::plc::{PlcInputs, Signal, SignalSet, Value};
use crate::settings::CycleSettings;

use super::fault::DaemonFault;
use super::trust_window::{FlapWatch, HeartbeatWatch, ShareWindow};

/// `v` if it is plausible for `signal` (the one range table, `plc::plausible`), else the
/// signal's fault.
fn usable(limits: &PhysicalLimits, signal: Signal, v: f64) -> Result<f64, DaemonFault> {
    if limits.plausible(signal, v) {
        Ok(v)
    } else {
        Err(DaemonFault::InvalidInput(signal))
    }
}

/// A read that may be acted on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Validated {
    pub inputs: ControllerInputs,
    /// Signals whose value was not used as read this cycle (dropped sway reading, held
    /// mass, an infinite hoist target or speed, reserved control-word bits).
    pub rejected: SignalSet,
    /// The mass is non-finite and the controller holds its last good value.
    pub mass_held: bool,
    /// The target was refused here (infinite): status bit 10, counted and logged.
    pub target_refused: bool,
    /// The target as read (`None`: absent or NaN), infinite ones included.
    pub raw_target: Option<f64>,
    /// Path mode requested (control word bit 3).
    pub path: bool,
}

impl Validated {
    /// The mapped sway sensor had no usable value (status bit 8).
    pub fn sway_rejected(&self) -> bool {
        self.rejected.contains(Signal::SwayAngle)
    }
}

/// Validates reads cycle after cycle (it remembers the PLC heartbeat).
#[derive(Debug, Clone)]
pub struct InputValidator {
    limits: PhysicalLimits,
    max_age_s: f64,
    heartbeat_timeout_s: f64,
    heartbeat: HeartbeatWatch,
    /// Unusable load-cell and sway-sensor readings over `cycle.invalid_window_ms`.
    mass_window: ShareWindow,
    sway_window: ShareWindow,
    max_invalid_share: f64,
    flap: FlapWatch,
}

impl InputValidator {
    pub fn new(limits: PhysicalLimits, cycle: &CycleSettings) -> Self {
        Self {
            limits,
            max_age_s: cycle.max_input_age_ms / 1000.0,
            heartbeat_timeout_s: cycle.heartbeat_timeout_ms / 1000.0,
            heartbeat: HeartbeatWatch::default(),
            mass_window: ShareWindow::new(cycle.invalid_window_reads()),
            sway_window: ShareWindow::new(cycle.invalid_window_reads()),
            max_invalid_share: cycle.max_invalid_share,
            flap: FlapWatch::new(cycle.max_mode_changes_per_s, cycle.mode_steady_ms / 1000.0),
        }
    }

    /// The bounds in use.
    pub fn limits(&self) -> &PhysicalLimits {
        &self.limits
    }

    /// Checks one read sent at `read_at` (request start) against the clock `now` [s].
    ///
    /// Order: age first (a stale read is never looked at), then the heartbeat (a frozen PLC
    /// repeats old values), then each value.
    pub fn check(
        &mut self,
        raw: &PlcInputs,
        read_at: f64,
        now: f64,
    ) -> Result<Validated, DaemonFault> {
        let age = now - read_at;
        if !(age.is_finite() && age <= self.max_age_s) {
            return Err(DaemonFault::StaleInput);
        }
        if self
            .heartbeat
            .observe(raw.word(Signal::PlcHeartbeat), read_at)
            > self.heartbeat_timeout_s
        {
            return Err(DaemonFault::HeartbeatFrozen);
        }
        let l = &self.limits;
        let value = |s: Signal| usable(l, s, raw.number(s));
        let trolley_position = value(Signal::TrolleyPosition)?;
        let trolley_velocity = value(Signal::TrolleyVelocity)?;
        let cable_length = value(Signal::CableLength)?;
        // The operator's intent: the joystick speed reference when the PLC gives one (NaN =
        // not provided), else the acceleration demand, which is then required.
        let operator_speed_reference = match raw.optional(Signal::OperatorSpeedReference) {
            Some(r) if r.is_nan() => None,
            Some(r) => Some(usable(l, Signal::OperatorSpeedReference, r)?),
            None => None,
        };
        let operator_acceleration = match (
            operator_speed_reference,
            raw.get(Signal::OperatorAcceleration),
        ) {
            (None, Some(Value::Number(_))) => value(Signal::OperatorAcceleration)?,
            // Mapped reference without a value, and no acceleration demand: no intent.
            (None, _) => return Err(DaemonFault::InvalidInput(Signal::OperatorSpeedReference)),
            // Unused while the reference is given: a usable value is passed on, else 0.
            (Some(_), Some(Value::Number(a))) if l.demand_usable(a) => a,
            (Some(_), _) => 0.0,
        };

        let mut rejected = SignalSet::EMPTY;
        let mass = raw.number(Signal::Mass);
        let mass_held = !mass.is_finite();
        if self.mass_window.push(mass_held) > self.max_invalid_share {
            return Err(DaemonFault::InvalidInput(Signal::Mass));
        }
        if mass_held {
            rejected.insert(Signal::Mass);
        } else {
            usable(l, Signal::Mass, mass)?;
            if mass > l.mass_max {
                return Err(DaemonFault::Controller(FaultReason::MassOutOfRange));
            }
        }
        let sway_angle = match raw.optional(Signal::SwayAngle) {
            Some(a) if l.plausible(Signal::SwayAngle, a) => Some(a),
            Some(_) => {
                rejected.insert(Signal::SwayAngle);
                None
            }
            None => None,
        };
        let sway_angle = match raw.optional(Signal::SwayAngle) {
            // A sensor that drops more than the share of its readings counts as absent.
            Some(_) if self.sway_window.push(sway_angle.is_none()) > self.max_invalid_share => {
                rejected.insert(Signal::SwayAngle);
                None
            }
            _ => sway_angle,
        };
        let mut known = |signal: Signal, v: Option<f64>| match v {
            Some(x) if x.is_finite() => Some(x),
            Some(x) => {
                if x.is_infinite() {
                    rejected.insert(signal);
                }
                None
            }
            None => None,
        };
        let hoist_target = known(Signal::HoistTarget, raw.optional(Signal::HoistTarget));
        let hoist_speed = known(Signal::HoistSpeed, raw.optional(Signal::HoistSpeed));
        let cw = raw.control_word();
        if cw.reserved() != 0 {
            rejected.insert(Signal::ControlWord);
        }
        if self
            .flap
            .observe(cw.bits() & crate::plc::ControlWord::DEFINED, read_at)
        {
            return Err(DaemonFault::ModeFlapping);
        }
        // NaN = no target; an infinite one is refused here (status bit 10).
        let target = raw.optional(Signal::TargetPosition).filter(|t| !t.is_nan());
        let target_refused = target.is_some_and(f64::is_infinite);
        if target_refused {
            rejected.insert(Signal::TargetPosition);
        }
        Ok(Validated {
            inputs: ControllerInputs {
                trolley_position,
                trolley_velocity,
                cable_length,
                mass: if mass_held { f64::NAN } else { mass },
                sway_angle,
                operator_acceleration,
                operator_speed_reference,
                enable: cw.enable(),
                shadow: cw.shadow(),
                positioning: cw.positioning(),
                target_position: target.filter(|t| t.is_finite()),
                hoist_target,
                hoist_speed,
            },
            rejected,
            mass_held,
            target_refused,
            raw_target: target,
            path: cw.path(),
        })
    }
}

/// A plausible read (the daemon's unit tests share it): trolley parked at 10 m (a fixed read
/// with a velocity would be a position that never moves: `inconsistent_input`),
/// 25 m of cable, 30 t, 0.01 rad of sway, this heartbeat, control word and demand.
#[cfg(test)]
pub(crate) fn sample_read(heartbeat: u16, control_word: u16, demand: f64) -> PlcInputs {
    PlcInputs::default()
        .with(Signal::TrolleyPosition, 10.0)
        .with(Signal::TrolleyVelocity, 0.0)
        .with(Signal::CableLength, 25.0)
        .with(Signal::Mass, 30_000.0)
        .with(Signal::SwayAngle, 0.01)
        .with(Signal::OperatorAcceleration, demand)
        .with(Signal::PlcHeartbeat, heartbeat)
        .with(Signal::ControlWord, control_word)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plc::ControlWord;

    fn raw(hb: u16) -> PlcInputs {
        sample_read(hb, ControlWord::ENABLE, 0.5)
    }

    fn validator() -> InputValidator {
        let s = crate::settings::Settings::default();
        InputValidator::new(PhysicalLimits::for_settings(&s), &s.cycle)
    }

    #[test]
    fn good_read_maps_every_field_and_control_bits() {
        let mut v = validator();
        let ok = v.check(&raw(1), 0.0, 0.001).unwrap();
        assert_eq!(ok.inputs.trolley_position, 10.0);
        assert_eq!(ok.inputs.cable_length, 25.0);
        assert_eq!(ok.inputs.sway_angle, Some(0.01));
        assert!(ok.inputs.enable && !ok.inputs.shadow && !ok.inputs.positioning);
        assert!(ok.rejected.is_empty() && !ok.mass_held);
        let r = raw(2).with(
            Signal::ControlWord,
            ControlWord(ControlWord::SHADOW | ControlWord::POSITIONING | 0xff00),
        );
        let ok = v.check(&r, 0.01, 0.011).unwrap();
        assert!(!ok.inputs.enable && ok.inputs.shadow && ok.inputs.positioning);
        assert!(
            ok.rejected.contains(Signal::ControlWord),
            "reserved bits set"
        );
    }

    #[test]
    fn a_read_past_its_time_to_live_is_never_acted_on() {
        let mut v = validator(); // 50 ms bound
        assert!(v.check(&raw(1), 1.0, 1.049).is_ok());
        assert_eq!(v.check(&raw(2), 1.0, 1.051), Err(DaemonFault::StaleInput));
        assert_eq!(
            v.check(&raw(3), 1.0, f64::NAN),
            Err(DaemonFault::StaleInput)
        );
    }

    #[test]
    fn frozen_heartbeat_trips_after_the_bound_and_clears_when_it_moves() {
        let mut v = validator(); // 500 ms bound
        for i in 0..50 {
            let t = i as f64 * 0.01;
            assert!(v.check(&raw(7), t, t).is_ok(), "t={t}");
        }
        assert!(v.check(&raw(7), 0.5, 0.5).is_ok());
        assert_eq!(
            v.check(&raw(7), 0.51, 0.51),
            Err(DaemonFault::HeartbeatFrozen)
        );
        assert!(v.check(&raw(8), 0.52, 0.52).is_ok());
        // wrap-around counts as a change
        assert!(v.check(&raw(u16::MAX), 0.53, 0.53).is_ok());
        assert!(v.check(&raw(0), 0.54, 0.54).is_ok());
    }

    #[test]
    fn non_finite_and_impossible_values_name_the_signal() {
        let mut v = validator();
        let cases = [
            (Signal::TrolleyPosition, f64::NAN),
            (Signal::TrolleyVelocity, f64::INFINITY),
            (Signal::CableLength, f64::NAN),
            (Signal::CableLength, 1.0), // below a*R = 1.95 m
            (Signal::Mass, 0.0),
            (Signal::Mass, 1e38),
            (Signal::OperatorAcceleration, -1e9),
        ];
        for (i, (sig, bad)) in cases.into_iter().enumerate() {
            let r = raw(i as u16).with(sig, bad);
            let t = i as f64 * 0.01;
            assert_eq!(v.check(&r, t, t), Err(DaemonFault::InvalidInput(sig)));
        }
    }

    /// The decoder hands over NaN for a NaN register or the sentinel: exactly what a real
    /// read delivers (`Some(NaN)` for a mapped sensor, `None` only for an unmapped one).
    #[test]
    fn a_mapped_sway_sensor_without_a_usable_value_is_rejected_not_faulted() {
        let mut v = validator();
        for (i, bad) in [f64::NAN, f64::INFINITY, 3.0].into_iter().enumerate() {
            let r = raw(i as u16).with(Signal::SwayAngle, bad);
            let ok = v.check(&r, 0.01 * i as f64, 0.01 * i as f64).unwrap();
            assert_eq!(ok.inputs.sway_angle, None);
            assert!(ok.sway_rejected(), "{bad}");
        }
        let r = raw(9).with(Signal::SwayAngle, None);
        let ok = v.check(&r, 0.05, 0.05).unwrap();
        assert!(!ok.sway_rejected() && ok.inputs.sway_angle.is_none());
    }

    #[test]
    fn a_non_finite_mass_is_held_not_faulted() {
        let mut v = validator();
        let r = raw(1).with(Signal::Mass, f64::NAN);
        let ok = v.check(&r, 0.0, 0.0).unwrap();
        assert!(ok.mass_held && ok.inputs.mass.is_nan());
        assert!(ok.rejected.contains(Signal::Mass));
    }

    #[test]
    fn positioning_signals_are_optional_and_never_fault() {
        let mut v = validator();
        let r = raw(1)
            .with(Signal::TargetPosition, f64::NAN)
            .with(Signal::HoistTarget, f64::NAN)
            .with(Signal::HoistSpeed, f64::NEG_INFINITY);
        let ok = v.check(&r, 0.0, 0.0).unwrap();
        assert_eq!(ok.inputs.target_position, None, "NaN = no target");
        assert_eq!(
            (ok.inputs.hoist_target, ok.inputs.hoist_speed),
            (None, None)
        );
        assert!(ok.rejected.contains(Signal::HoistSpeed));
        assert!(!ok.rejected.contains(Signal::HoistTarget), "NaN = unknown");
        let r = raw(2)
            .with(Signal::TargetPosition, 40.0)
            .with(Signal::HoistTarget, 12.5)
            .with(Signal::HoistSpeed, 0.8);
        let ok = v.check(&r, 0.01, 0.01).unwrap();
        assert_eq!(ok.inputs.target_position, Some(40.0));
        assert_eq!(
            (ok.inputs.hoist_target, ok.inputs.hoist_speed),
            (Some(12.5), Some(0.8))
        );
        // An infinite target is refused here (status bit 10), NaN stays "no target".
        for (i, inf) in [f64::INFINITY, f64::NEG_INFINITY].into_iter().enumerate() {
            let r = raw(3 + i as u16).with(Signal::TargetPosition, inf);
            let t = 0.02 + 0.01 * i as f64;
            let ok = v.check(&r, t, t).unwrap();
            assert_eq!(ok.inputs.target_position, None);
            assert!(ok.target_refused && ok.rejected.contains(Signal::TargetPosition));
        }
        let r = raw(9).with(Signal::TargetPosition, f64::NAN);
        assert!(!v.check(&r, 0.05, 0.05).unwrap().target_refused);
    }

    #[test]
    fn a_heartbeat_alternating_between_two_values_is_frozen() {
        let mut v = validator(); // 500 ms bound
        let mut first = None;
        for k in 0..100u16 {
            let t = f64::from(k) * 0.01;
            if v.check(&raw(40 + k % 2), t, t) == Err(DaemonFault::HeartbeatFrozen) {
                first.get_or_insert(t);
            }
        }
        let t = first.expect("alternating heartbeat taken as alive");
        assert!((0.5..=0.52).contains(&t), "frozen at {t}");
        // advancing by 3 per read across the wrap is alive
        let mut v = validator();
        for k in 0..100u16 {
            let t = f64::from(k) * 0.01;
            let hb = 65_400u16.wrapping_add(3 * k);
            assert!(v.check(&raw(hb), t, t).is_ok(), "hb {hb}");
        }
    }

    #[test]
    fn a_load_cell_nan_most_of_the_time_faults_though_never_ten_in_a_row() {
        let mut v = validator(); // 50 % of 1 s
        let mut first = None;
        for k in 0..300u16 {
            let t = f64::from(k) * 0.01;
            let mass = if k % 10 == 0 { 30_000.0 } else { f64::NAN };
            let r = raw(k).with(Signal::Mass, mass);
            if v.check(&r, t, t) == Err(DaemonFault::InvalidInput(Signal::Mass)) {
                first.get_or_insert(k);
            }
        }
        // the 51st NaN of the window
        assert_eq!(first, Some(56));
        // a NaN now and then (10 %) never faults
        let mut v = validator();
        for k in 0..1000u16 {
            let t = f64::from(k) * 0.01;
            let mass = if k % 10 == 0 { f64::NAN } else { 30_000.0 };
            assert!(v.check(&raw(k).with(Signal::Mass, mass), t, t).is_ok());
        }
    }

    #[test]
    fn a_sway_sensor_dropping_most_readings_counts_as_absent() {
        let mut v = validator();
        let mut absent = 0;
        for k in 0..300u16 {
            let t = f64::from(k) * 0.01;
            let a = if k % 4 == 0 { 0.01 } else { f64::NAN };
            let ok = v.check(&raw(k).with(Signal::SwayAngle, a), t, t).unwrap();
            assert!(ok.inputs.sway_angle.is_none() || k % 4 == 0);
            if k >= 200 && k % 4 == 0 {
                assert!(
                    ok.inputs.sway_angle.is_none() && ok.sway_rejected(),
                    "k={k}"
                );
                absent += 1;
            }
        }
        assert_eq!(absent, 25);
    }

    #[test]
    fn a_control_word_toggling_every_read_is_mode_flapping_until_steady() {
        let mut v = validator(); // 4 changes per s, steady 1 s
        let mut first = None;
        let mut t = 0.0;
        for k in 0..100u16 {
            let cw = if k % 2 == 0 {
                ControlWord::ENABLE
            } else {
                ControlWord::ENABLE | ControlWord::SHADOW
            };
            let r = sample_read(k, cw, 0.5);
            if v.check(&r, t, t) == Err(DaemonFault::ModeFlapping) {
                first.get_or_insert(k);
            }
            t += 0.01;
        }
        assert_eq!(first, Some(5), "the 5th change within a second");
        let mut back = None;
        for k in 100..300u16 {
            if v.check(&sample_read(k, ControlWord::ENABLE, 0.5), t, t)
                .is_ok()
            {
                back.get_or_insert(k);
            }
            t += 0.01;
        }
        // the last change was read 100 (back to ENABLE); steady for 1 s from there
        assert!(back.is_some_and(|k| (199..=201).contains(&k)), "{back:?}");
    }
}
