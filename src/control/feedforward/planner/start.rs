//! Where a plan starts: the state at t = 0 ([`PlanStart`]) and the hoist forecast
//! ([`HoistForecast`]) the rope length follows during the move.

use super::PlanError;
use crate::control::feedforward::drive_model::LaggedTrolley;
use crate::control::modal::Oscillator;

/// Where the hoist is going: the forecast of the rope length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoistForecast {
    /// Target (unstretched) rope length [m].
    pub target: f64,
    /// Hoist speed toward it, magnitude [m/s].
    pub speed: f64,
}

impl HoistForecast {
    /// The rope length `t` [s] after it was `from` [m]: toward the target at the speed,
    /// held there once reached.
    pub fn length_after(&self, from: f64, t: f64) -> f64 {
        let span = self.target - from;
        from + (self.speed * t).min(span.abs()).copysign(span)
    }
}

/// The state a plan starts from (t = 0 of the plan).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStart {
    /// Trolley position, velocity and drive acceleration (the model behind the lag).
    pub trolley: LaggedTrolley,
    /// The acceleration command being sent now [m/s^2]; the plan ramps it to zero at the
    /// jerk limit first.
    pub command: f64,
    /// Model sway now (phi, phi') [rad, rad/s]; the plan cancels it.
    pub sway: Oscillator,
    /// Rope (unstretched cable) length now [m].
    pub rope_length: f64,
    /// Where the hoist is going; `None`: the length stays.
    pub hoist: Option<HoistForecast>,
}

impl PlanStart {
    /// At rest at `x`, no sway, rope length `lo`, no hoisting.
    pub fn at_rest(x: f64, lo: f64) -> Self {
        Self {
            trolley: LaggedTrolley::at_rest(x),
            command: 0.0,
            sway: Oscillator::REST,
            rope_length: lo,
            hoist: None,
        }
    }

    /// Every input finite and in its domain: a PLC value that is not is an error, not a panic.
    pub(super) fn validate(&self) -> Result<(), PlanError> {
        let bad = |name, value: f64| Err(PlanError::InvalidInput { name, value });
        for (name, v) in [
            ("trolley position", self.trolley.x),
            ("trolley velocity", self.trolley.v),
            ("trolley acceleration", self.trolley.a),
            ("command", self.command),
            ("sway angle", self.sway.phi),
            ("sway rate", self.sway.rate),
        ] {
            if !v.is_finite() {
                return bad(name, v);
            }
        }
        if !(self.rope_length.is_finite() && self.rope_length > 0.0) {
            return bad("rope length", self.rope_length);
        }
        if let Some(h) = self.hoist {
            if !(h.target.is_finite() && h.target > 0.0) {
                return bad("hoist target", h.target);
            }
            if !(h.speed.is_finite() && h.speed >= 0.0) {
                return bad("hoist speed", h.speed);
            }
        }
        Ok(())
    }
}
