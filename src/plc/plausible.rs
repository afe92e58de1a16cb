//! The one range table: which value of each input signal is a crane state and which is a
//! sensor or mapping fault. A plain record of bounds and the rule that applies them to one
//! value; pure, and below everything that judges a value: the daemon's input validator
//! (`daemon::validate`, which adds what needs the stream: time to live, heartbeat, windows)
//! and calibration (`calibrate::input`, which drops the recorded rows that break it). The
//! controller judges nothing of its own: what it gets has passed this table.
//!
//! Here, in `plc`, because its rows are keyed by [`Signal`] and it knows nothing of the
//! controller or the settings; the bounds are filled from the settings by
//! `PhysicalLimits::for_settings` (in `settings`, where both are known).

use super::Signal;

/// A measured |trolley velocity| (or a joystick speed reference) above this multiple of
/// `controller.limits.max_speed` is beyond what the drive can do: a fault.
pub const VELOCITY_FACTOR: f64 = 1.5;

/// An |operator acceleration demand| above this multiple of
/// `controller.limits.max_acceleration` is a scaling error in the PLC mapping, not an
/// operator: a fault.
pub const DEMAND_FACTOR: f64 = 2.0;

/// Plausibility bounds, one range per signal. Values outside are sensor or mapping faults,
/// not crane states (a wrong scale or word order typically gives 1e38 or 1e-40, caught
/// here).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicalLimits {
    /// |trolley position| bound [m] (longest quay-crane outreach + backreach is < 200 m).
    pub max_abs_position: f64,
    /// |trolley velocity| and |joystick speed reference| bound [m/s]: the smaller of a
    /// physical bound (fast trolleys run at 4-5 m/s) and [`VELOCITY_FACTOR`] x the
    /// configured top speed.
    pub max_abs_velocity: f64,
    /// Shortest cable length [m] (`controller.cable_length_min`, which the controller keeps
    /// above the reeving singularity a*R of the crane).
    pub min_cable_length: f64,
    /// Longest cable length [m] (`controller.cable_length_max`).
    pub max_cable_length: f64,
    /// Heaviest suspended load a load cell may plausibly report [kg] (twin-40 + spreader
    /// stays below 150 t).
    pub max_mass: f64,
    /// `controller.mass_max`: a RAW reading above it faults at once (mass out of range),
    /// not only once the filtered mass gets there.
    pub mass_max: f64,
    /// |operator acceleration demand| bound [m/s^2]: the smaller of a physical bound and
    /// [`DEMAND_FACTOR`] x the configured acceleration limit.
    pub max_abs_demand: f64,
    /// |sway angle| a sensor may plausibly report [rad]; beyond it the sensor value is
    /// dropped (sensorless estimate takes over), not a fault.
    pub max_abs_sway: f64,
}

impl PhysicalLimits {
    /// Whether `demand` may be copied to the command register in bypass.
    pub fn demand_usable(&self, demand: f64) -> bool {
        self.plausible(Signal::OperatorAcceleration, demand)
    }

    /// Whether `v` is a plausible value of `signal`: the value rules of the daemon's
    /// validator, one value at a time (no time to live, heartbeat or window: those need
    /// the stream). `antisway calibrate` drops the recorded rows that fail them. Signals
    /// without a bound here (words, positioning signals, outputs) need a finite value.
    pub fn plausible(&self, signal: Signal, v: f64) -> bool {
        let within = |lo: f64, hi: f64| v.is_finite() && v >= lo && v <= hi;
        match signal {
            Signal::TrolleyPosition => within(-self.max_abs_position, self.max_abs_position),
            Signal::TrolleyVelocity | Signal::OperatorSpeedReference => {
                within(-self.max_abs_velocity, self.max_abs_velocity)
            }
            Signal::CableLength => within(self.min_cable_length, self.max_cable_length),
            Signal::Mass => within(f64::MIN_POSITIVE, self.max_mass),
            Signal::OperatorAcceleration => within(-self.max_abs_demand, self.max_abs_demand),
            Signal::SwayAngle => within(-self.max_abs_sway, self.max_abs_sway),
            _ => v.is_finite(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> PhysicalLimits {
        PhysicalLimits {
            max_abs_position: 1000.0,
            max_abs_velocity: 1.5 * 3.5,
            min_cable_length: 5.0,
            max_cable_length: 60.0,
            max_mass: 200_000.0,
            mass_max: 100_000.0,
            max_abs_demand: 2.0,
            max_abs_sway: 1.0,
        }
    }

    #[test]
    fn one_range_per_signal_inclusive_and_finite() {
        let l = limits();
        for (s, ok, bad) in [
            (Signal::TrolleyVelocity, 5.25, 5.26),
            (Signal::OperatorSpeedReference, -5.25, -5.6),
            (Signal::CableLength, 60.0, 60.01),
            (Signal::CableLength, 5.0, 4.99),
            (Signal::OperatorAcceleration, 2.0, 2.01),
            (Signal::Mass, 150_000.0, 0.0),
        ] {
            assert!(l.plausible(s, ok), "{s:?} {ok}");
            assert!(!l.plausible(s, bad), "{s:?} {bad}");
            assert!(!l.plausible(s, f64::NAN), "{s:?}");
        }
        assert!(l.plausible(Signal::HoistSpeed, 1e9));
        assert!(!l.plausible(Signal::HoistSpeed, f64::INFINITY));
    }
}
