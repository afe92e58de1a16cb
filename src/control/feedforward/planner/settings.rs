//! The planner's settings ([`PlannerSettings`]) and command limits ([`PlanLimits`]),
//! validated by [`Planner::new`](super::Planner::new), the error naming where each value
//! comes from.

use crate::control::settings::{Limits, SettingError};

/// Planner settings, built in code and not read from the settings file (there is no
/// `[controller.planner]` section): `positioning_planner` in `control/law/two_dof.rs` fills
/// them from `controller.drive_lag`, `controller.positioning.travel_min` / `travel_max`
/// and `controller.positioning.frequency_robustness`; the pulse level and the grid step
/// are fixed there. Errors name the key each value comes from, or say "(fixed in code)".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerSettings {
    /// Pulse level as a fraction of the max acceleration, in (0, 1]: a_ff = 0.9 x 0.5 =
    /// 0.45 m/s^2 leaves the feedback headroom (at 1.0 the hardest case overshot).
    pub feedforward_fraction: f64,
    /// Nominal drive lag time constant the prediction uses [s], in [0, 2].
    pub drive_lag: f64,
    /// Prediction grid step [s], in [0.001, 0.1]. The models are exact for held inputs;
    /// the step only limits how finely the lag's transients drive the sway model.
    pub step: f64,
    /// Lowest allowed target position [m]; `None`: no limit.
    pub travel_min: Option<f64>,
    /// Highest allowed target position [m]; `None`: no limit.
    pub travel_max: Option<f64>,
    /// Relative sway-frequency error r the move is made insensitive to, in [0, 0.1]:
    /// besides zero sway at the model frequency w, a move from rest also leaves the same
    /// sway at w (1 + r) as at w (1 - r) (its residual is stationary in the frequency), so
    /// the residual of a frequency error grows with its square instead of linearly (see
    /// `planner/robust.rs`). 0: off.
    pub frequency_robustness: f64,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            feedforward_fraction: 0.9,
            drive_lag: 0.1,
            step: 0.025,
            travel_min: None,
            travel_max: None,
            frequency_robustness: 0.0,
        }
    }
}

/// A [`SettingError`] for `key`: every check below reports the same way.
fn setting_error(key: &'static str, requirement: &'static str, value: f64) -> SettingError {
    SettingError {
        key,
        requirement,
        value: value.to_string(),
    }
}

impl PlannerSettings {
    /// Checks every value; the error names the setting it comes from.
    pub fn validate(&self) -> Result<(), SettingError> {
        let f = self.feedforward_fraction;
        if !(f.is_finite() && f > 0.0 && f <= 1.0) {
            return Err(setting_error(
                "planner.feedforward_fraction (fixed in code)",
                "in (0, 1]",
                f,
            ));
        }
        if !(self.drive_lag.is_finite() && (0.0..=2.0).contains(&self.drive_lag)) {
            return Err(setting_error(
                "controller.drive_lag",
                "in [0, 2] s",
                self.drive_lag,
            ));
        }
        if !(self.step.is_finite() && (0.001..=0.1).contains(&self.step)) {
            return Err(setting_error(
                "planner.step (fixed in code)",
                "in [0.001, 0.1] s",
                self.step,
            ));
        }
        for (key, v) in [
            ("controller.positioning.travel_min", self.travel_min),
            ("controller.positioning.travel_max", self.travel_max),
        ] {
            if let Some(v) = v {
                if !v.is_finite() {
                    return Err(setting_error(key, "a finite number", v));
                }
            }
        }
        let r = self.frequency_robustness;
        if !(r.is_finite() && (0.0..=0.1).contains(&r)) {
            return Err(setting_error(
                "controller.positioning.frequency_robustness",
                "in [0, 0.1]",
                r,
            ));
        }
        if let (Some(lo), Some(hi)) = (self.travel_min, self.travel_max) {
            if hi <= lo {
                return Err(setting_error(
                    "controller.positioning.travel_max",
                    "greater than controller.positioning.travel_min",
                    hi,
                ));
            }
        }
        Ok(())
    }
}

/// The command limits the plan respects. The two-DOF law fills them from
/// `controller.positioning.acceleration`, `controller.limits.max_jerk` and
/// `controller.positioning.speed`; errors name those keys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanLimits {
    /// |u| <= max_acceleration [m/s^2].
    pub max_acceleration: f64,
    /// |du/dt| <= max_jerk [m/s^3].
    pub max_jerk: f64,
    /// |v| <= max_speed at cruise [m/s].
    pub max_speed: f64,
}

impl Default for PlanLimits {
    /// The design crane: 0.5 m/s^2, 4 m/s^3, 3 m/s.
    fn default() -> Self {
        Self {
            max_acceleration: 0.5,
            max_jerk: 4.0,
            max_speed: 3.0,
        }
    }
}

/// The crane's own limits (`controller.limits`) taken whole, for a caller without
/// positioning settings of its own.
impl From<&Limits> for PlanLimits {
    fn from(l: &Limits) -> Self {
        Self {
            max_acceleration: l.max_acceleration,
            max_jerk: l.max_jerk,
            max_speed: l.max_speed,
        }
    }
}

impl PlanLimits {
    /// Checks every limit is finite and > 0; the error names the key it comes from.
    pub(super) fn validate(&self) -> Result<(), SettingError> {
        for (key, v) in [
            ("controller.positioning.acceleration", self.max_acceleration),
            ("controller.limits.max_jerk", self.max_jerk),
            ("controller.positioning.speed", self.max_speed),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(setting_error(key, "a finite number > 0", v));
            }
        }
        Ok(())
    }
}
