//! One cycle of the two-degree-of-freedom law as the front hands it over: the sway mode
//! along the rope-length forecast (the PLC's hoist target, else the measured hoist rate),
//! the hoist forecast for the planner and the rotation and tone notches' frequencies, all from the
//! model mass the front evaluates the mode with; then [`TwoDof::step`], and the command as
//! the front blends, limits and holds it to the authority envelope.

use crate::control::law::{LawCommand, LawCycle};
use crate::model::{rotation_omega_sq, stretch_omega_sq, sway_mode};

use super::{HoistForecast, LawInputs, SwayForecast, TwoDof};

/// A measured hoist rate below this [m/s] is encoder noise, not a hoist move.
pub const HOIST_RATE_DEADBAND: f64 = 0.05;

impl TwoDof {
    /// One cycle that is not a fault.
    pub fn cycle(&mut self, c: &LawCycle) -> LawCommand {
        let inputs = c.inputs;
        // The sway mode at any rope length with the model mass: the forecast, the mean
        // delay and the planner all take it from here.
        let (params, model_mass) = (*c.params, c.model_mass);
        let model = self.frequency_model;
        let (lo_min, lo_max) = self.rope_range;
        let forecast_mode =
            move |l: f64| sway_mode(&params, model, l.clamp(lo_min, lo_max), model_mass);
        let mode = c.mode;
        // Where the rope is going: the PLC's hoist target at its speed when given, else the
        // measured hoist rate over one period. The mode at the hoist target is evaluated
        // once per cycle.
        let lo = inputs.cable_length;
        let rate = c.hoist_rate;
        let target_mode = inputs
            .hoist_target
            .filter(|t| (lo_min..=lo_max).contains(t))
            .map(forecast_mode);
        let (far, duration) = match (inputs.hoist_target, inputs.hoist_speed, target_mode) {
            // An announced hoist the rope does not follow yet is not forecast (the PLC may
            // give the target seconds before the hoist starts).
            (Some(t), Some(v), Some(tm))
                if v.is_finite()
                    && v > 1e-3
                    && (t - lo).abs() > 0.01
                    && rate.abs() > HOIST_RATE_DEADBAND =>
            {
                (Some(tm), (t - lo).abs() / v)
            }
            _ if rate.abs() > HOIST_RATE_DEADBAND => {
                (Some(forecast_mode(lo + rate * mode.period)), mode.period)
            }
            _ => (None, 0.0),
        };
        let forecast = match far {
            Some(f) => SwayForecast::ramp(&mode, &f, duration),
            None => SwayForecast::constant(&mode),
        };
        let slowest_omega = match (target_mode, far) {
            (Some(tm), _) => tm.omega.min(mode.omega),
            (None, Some(f)) => f.omega.min(mode.omega),
            (None, None) => mode.omega,
        };
        // The planner's forecast: the hoist's whole motion when the caller commands it,
        // else the PLC's hoist target at its speed.
        let scheduled = c
            .scheduled_hoist
            .filter(|f| f.target.is_finite() && f.speed.is_finite() && f.speed >= 0.0);
        let clamp = |l: f64| l.clamp(lo_min, lo_max);
        let hoist = match (scheduled, inputs.hoist_target, inputs.hoist_speed) {
            // The mode function clamps the profile's lengths to the rope range.
            (Some(f), _, _) => Some(f),
            (None, Some(t), Some(v)) if t.is_finite() && v.is_finite() && v >= 0.0 => {
                Some(HoistForecast::ramp(clamp(t), v))
            }
            _ => None,
        };
        // The payload-rotation frequency where the observer's innovation notch sits; NaN
        // with the notch off (not computed then).
        let tone = self.tone_notch.enabled();
        let rotation_omega = if self.notch_q > 0.0 || tone {
            rotation_omega_sq(&params, lo, model_mass).sqrt()
        } else {
            f64::NAN
        };
        // The bounce frequency, where the tone notch needs it (the difference tone).
        let bounce_omega = if tone {
            stretch_omega_sq(&params, model_mass).sqrt()
        } else {
            f64::NAN
        };
        let law = self.step(&LawInputs {
            slowest_omega,
            forecast,
            positioning: inputs.positioning,
            target: inputs.target_position.filter(|t| t.is_finite()),
            rope_length: lo,
            hoist,
            hoist_scheduled: scheduled.is_some(),
            scheduled_plan: c.scheduled_plan,
            hoist_rate: rate,
            mode_at: &forecast_mode,
            x: inputs.trolley_position,
            v: inputs.trolley_velocity,
            demand: c.demand,
            operator_speed: c.operator_speed,
            operator_moves: c.operator_moves,
            dt: c.dt,
            mode,
            effective_length: c.effective_length,
            measurement: c.measurement,
            rotation_omega,
            bounce_omega,
            engaged: c.engaged,
            restart: c.restart,
        });
        LawCommand {
            acceleration: law.acceleration,
            sway_angle: law.sway_angle,
            sway_rate: law.sway_rate,
            delay: law.delay,
            correction: law.correction,
            correction_clamped: false,
            positioning: law.positioning,
            target_refused: law.target_refused,
            deviation: law.deviation,
            envelope: Some(law.acceleration - law.feedback),
            reference_speed: Some(self.reference().0.v),
        }
    }
}
