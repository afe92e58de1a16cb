//! The range table (`plc::plausible::PhysicalLimits`) filled from the settings: here, where
//! both the controller's limits and the crane are known, so that the table itself stays a
//! plain record below the daemon and calibration, and both fill it the same way.

use crate::plc::contract::MAX_SWAY_ANGLE;
use crate::plc::plausible::{PhysicalLimits, DEMAND_FACTOR, VELOCITY_FACTOR};

use super::Settings;

/// Physical bounds that hold whatever the settings say: |position| [m], |velocity| [m/s],
/// longest cable [m], heaviest load a cell may report [kg], |demand| [m/s^2].
const POSITION: f64 = 1000.0;
const VELOCITY: f64 = 10.0;
const CABLE: f64 = 200.0;
const MASS: f64 = 200_000.0;
const DEMAND: f64 = 10.0;

impl PhysicalLimits {
    /// Bounds for a crane with these settings: one range per signal, the narrower of the
    /// physical bound and what the controller is configured for (velocity and speed
    /// reference within [`VELOCITY_FACTOR`] x `controller.limits.max_speed`, demand within
    /// [`DEMAND_FACTOR`] x `controller.limits.max_acceleration`, the cable length within
    /// `controller.cable_length_min..=cable_length_max`).
    pub fn for_settings(s: &Settings) -> Self {
        let c = &s.controller;
        Self {
            max_abs_position: POSITION,
            max_abs_velocity: (VELOCITY_FACTOR * c.limits.max_speed).min(VELOCITY),
            min_cable_length: c.cable_length_min.max(s.crane.min_cable_length()),
            max_cable_length: c.cable_length_max.min(CABLE),
            max_mass: MASS,
            mass_max: c.mass_max,
            max_abs_demand: (DEMAND_FACTOR * c.limits.max_acceleration).min(DEMAND),
            max_abs_sway: MAX_SWAY_ANGLE,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plc::Signal;

    #[test]
    fn the_controller_ranges_are_rows_of_the_table() {
        let s = Settings::default();
        let l = PhysicalLimits::for_settings(&s);
        let v = s.controller.limits.max_speed;
        assert!(l.plausible(Signal::TrolleyVelocity, 1.5 * v));
        assert!(!l.plausible(Signal::TrolleyVelocity, 1.6 * v));
        assert!(!l.plausible(Signal::OperatorSpeedReference, -1.6 * v));
        let a = s.controller.limits.max_acceleration;
        assert!(!l.plausible(Signal::OperatorAcceleration, 2.1 * a));
        assert!(l.plausible(Signal::CableLength, s.controller.cable_length_max));
        assert!(!l.plausible(Signal::CableLength, s.controller.cable_length_max + 0.1));
        assert!(!l.plausible(Signal::CableLength, s.controller.cable_length_min - 0.1));
    }
}
