//! Input trust: turns one raw PLC read into controller inputs, or says why it must not be
//! acted on. Pure: the caller passes the times (seconds on a monotonic clock).
//!
//! A read carries a time to live: if more than `cycle.max_input_age_ms` has passed since the
//! request was sent, the values describe a crane that may have moved on, and the cycle
//! bypasses instead of computing a command from them.

use super::wire::PlcInputs;
use crate::control::ControllerInputs;
use crate::settings::{CycleSettings, Settings};

use super::fault::{DaemonFault, Signal};

/// PLC control word bit 0: anti-sway enable request.
pub const CONTROL_ENABLE: u16 = 1 << 0;
/// PLC control word bit 1: shadow-only request (compute and publish, command = demand).
pub const CONTROL_SHADOW: u16 = 1 << 1;

/// Physical plausibility bounds. Values outside are sensor or mapping faults, not crane
/// states (a wrong scale or word order typically gives 1e38 or 1e-40, caught here).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicalLimits {
    /// |trolley position| bound [m] (longest quay-crane outreach + backreach is < 200 m).
    pub max_abs_position: f64,
    /// |trolley velocity| bound [m/s] (fast trolleys run at 4-5 m/s).
    pub max_abs_velocity: f64,
    /// Shortest cable length [m]: the reeving singularity a*R of the crane.
    pub min_cable_length: f64,
    /// Longest cable length [m].
    pub max_cable_length: f64,
    /// Heaviest suspended load [kg] (twin-40 + spreader stays below 150 t).
    pub max_mass: f64,
    /// |operator acceleration demand| bound [m/s^2].
    pub max_abs_demand: f64,
    /// |sway angle| a sensor may plausibly report [rad]; beyond it the sensor value is
    /// dropped (sensorless estimate takes over), not a fault.
    pub max_abs_sway: f64,
}

impl PhysicalLimits {
    /// Bounds for a crane with these settings.
    pub fn for_settings(s: &Settings) -> Self {
        Self {
            max_abs_position: 1000.0,
            max_abs_velocity: 10.0,
            min_cable_length: s.crane.min_cable_length(),
            max_cable_length: 200.0,
            max_mass: 200_000.0,
            max_abs_demand: 10.0,
            max_abs_sway: 1.0,
        }
    }
}

/// Tracks when the PLC heartbeat last changed.
#[derive(Debug, Clone, Copy, Default)]
struct HeartbeatWatch {
    last: Option<u16>,
    changed_at: f64,
}

/// A read that passed every check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Validated {
    pub inputs: ControllerInputs,
    /// The sway sensor sent a value outside [`PhysicalLimits::max_abs_sway`] (or NaN while
    /// the map says a sensor is fitted); it was dropped.
    pub sway_rejected: bool,
}

/// Validates reads cycle after cycle (it remembers the PLC heartbeat).
#[derive(Debug, Clone)]
pub struct InputValidator {
    limits: PhysicalLimits,
    max_age_s: f64,
    heartbeat_timeout_s: f64,
    heartbeat: HeartbeatWatch,
}

impl InputValidator {
    pub fn new(limits: PhysicalLimits, cycle: &CycleSettings) -> Self {
        Self {
            limits,
            max_age_s: cycle.max_input_age_ms / 1000.0,
            heartbeat_timeout_s: cycle.heartbeat_timeout_ms / 1000.0,
            heartbeat: HeartbeatWatch::default(),
        }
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
        match self.heartbeat.last {
            Some(last) if last == raw.plc_heartbeat => {
                if read_at - self.heartbeat.changed_at > self.heartbeat_timeout_s {
                    return Err(DaemonFault::HeartbeatFrozen);
                }
            }
            _ => {
                self.heartbeat = HeartbeatWatch {
                    last: Some(raw.plc_heartbeat),
                    changed_at: read_at,
                };
            }
        }
        let l = &self.limits;
        bounded(
            Signal::TrolleyPosition,
            raw.trolley_position,
            -l.max_abs_position,
            l.max_abs_position,
        )?;
        bounded(
            Signal::TrolleyVelocity,
            raw.trolley_velocity,
            -l.max_abs_velocity,
            l.max_abs_velocity,
        )?;
        bounded(
            Signal::CableLength,
            raw.cable_length,
            l.min_cable_length,
            l.max_cable_length,
        )?;
        bounded(Signal::Mass, raw.mass, f64::MIN_POSITIVE, l.max_mass)?;
        bounded(
            Signal::OperatorAcceleration,
            raw.operator_acceleration,
            -l.max_abs_demand,
            l.max_abs_demand,
        )?;
        if raw.cable_length <= l.min_cable_length {
            return Err(DaemonFault::InvalidInput(Signal::CableLength));
        }
        let (sway_angle, sway_rejected) = match raw.sway_angle {
            Some(a) if a.is_finite() && a.abs() <= l.max_abs_sway => (Some(a), false),
            Some(_) => (None, true),
            None => (None, false),
        };
        Ok(Validated {
            inputs: ControllerInputs {
                trolley_position: raw.trolley_position,
                trolley_velocity: raw.trolley_velocity,
                cable_length: raw.cable_length,
                mass: raw.mass,
                sway_angle,
                operator_acceleration: raw.operator_acceleration,
                enable: raw.control_word & CONTROL_ENABLE != 0,
                shadow: raw.control_word & CONTROL_SHADOW != 0,
                ..ControllerInputs::default()
            },
            sway_rejected,
        })
    }
}

fn bounded(signal: Signal, v: f64, min: f64, max: f64) -> Result<(), DaemonFault> {
    if v.is_finite() && v >= min && v <= max {
        Ok(())
    } else {
        Err(DaemonFault::InvalidInput(signal))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(hb: u16) -> PlcInputs {
        PlcInputs {
            trolley_position: 12.0,
            trolley_velocity: 1.5,
            cable_length: 25.0,
            mass: 30_000.0,
            sway_angle: Some(0.02),
            operator_acceleration: 0.5,
            plc_heartbeat: hb,
            control_word: CONTROL_ENABLE,
        }
    }

    fn validator() -> InputValidator {
        let s = Settings::default();
        InputValidator::new(PhysicalLimits::for_settings(&s), &s.cycle)
    }

    #[test]
    fn good_read_maps_every_field_and_control_bits() {
        let mut v = validator();
        let ok = v.check(&raw(1), 0.0, 0.001).unwrap();
        assert_eq!(ok.inputs.trolley_position, 12.0);
        assert_eq!(ok.inputs.cable_length, 25.0);
        assert_eq!(ok.inputs.sway_angle, Some(0.02));
        assert!(ok.inputs.enable && !ok.inputs.shadow);
        let mut r = raw(2);
        r.control_word = CONTROL_SHADOW | 0xff00;
        let ok = v.check(&r, 0.01, 0.011).unwrap();
        assert!(!ok.inputs.enable && ok.inputs.shadow);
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
        type Case = (fn(&mut PlcInputs), Signal);
        let cases: [Case; 6] = [
            (|r| r.trolley_position = f64::NAN, Signal::TrolleyPosition),
            (
                |r| r.trolley_velocity = f64::INFINITY,
                Signal::TrolleyVelocity,
            ),
            (|r| r.cable_length = 1.0, Signal::CableLength), // below a*R = 1.95 m
            (|r| r.mass = 0.0, Signal::Mass),
            (|r| r.mass = 1e38, Signal::Mass),
            (
                |r| r.operator_acceleration = -1e9,
                Signal::OperatorAcceleration,
            ),
        ];
        for (i, (mutate, sig)) in cases.iter().enumerate() {
            let mut r = raw(i as u16);
            mutate(&mut r);
            let t = i as f64 * 0.01;
            assert_eq!(v.check(&r, t, t), Err(DaemonFault::InvalidInput(*sig)));
        }
    }

    #[test]
    fn implausible_sway_sensor_is_dropped_not_faulted() {
        let mut v = validator();
        let mut r = raw(1);
        r.sway_angle = Some(f64::NAN);
        let ok = v.check(&r, 0.0, 0.0).unwrap();
        assert_eq!(ok.inputs.sway_angle, None);
        assert!(ok.sway_rejected);
        r.plc_heartbeat = 2;
        r.sway_angle = Some(3.0);
        assert!(v.check(&r, 0.01, 0.01).unwrap().sway_rejected);
        r.plc_heartbeat = 3;
        r.sway_angle = None;
        let ok = v.check(&r, 0.02, 0.02).unwrap();
        assert!(!ok.sway_rejected && ok.inputs.sway_angle.is_none());
    }
}
