//! The paper's excitation: the trolley, at rest under a payload at static equilibrium, gets
//! one short square acceleration pulse and then runs on at constant speed; the nonlinear
//! model is integrated for a long time and the payload response is recorded.

use super::error::StudyError;
use crate::model::{CraneParams, Hoist, NonlinearModel, Trolley};

/// Excitation and integration settings of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PulseSpec {
    /// Trolley acceleration during the pulse [m/s^2].
    pub acceleration: f64,
    /// Pulse length [s] (rounded to whole integration steps).
    pub pulse_duration: f64,
    /// Crane time integrated [s].
    pub duration: f64,
    /// RK4 step [s].
    pub step: f64,
    /// Recording interval [s] (rounded to whole steps).
    pub sample_interval: f64,
}

impl Default for PulseSpec {
    /// 0.5 m/s^2 for 1 s (the trolley ends at 0.5 m/s, the sway is about 0.03 rad: small
    /// enough that the pendulum's amplitude-dependent period shift, ~phi^2/16, is 6e-5),
    /// 900 s of crane time, 5 ms RK4 steps (the 1 ms comparison is in tests/offline/physics/paper_validation.rs),
    /// recorded at 20 Hz (Nyquist 10 Hz, above every mode of the paper's crane).
    fn default() -> Self {
        Self {
            acceleration: 0.5,
            pulse_duration: 1.0,
            duration: 900.0,
            step: 0.005,
            sample_interval: 0.05,
        }
    }
}

impl PulseSpec {
    /// Checks the settings; names the bad one.
    pub fn validated(self) -> Result<Self, StudyError> {
        let bad = |name, value, why| Err(StudyError::Setting { name, value, why });
        if !(self.step > 0.0 && self.step <= 0.02) {
            return bad("step", self.step, "must be in (0, 0.02] s for RK4 accuracy");
        }
        if !(self.duration.is_finite() && self.duration >= 60.0 && self.duration <= 1.0e5) {
            return bad("duration", self.duration, "must be between 60 s and 1e5 s");
        }
        if !(self.sample_interval >= self.step && self.sample_interval <= 0.2) {
            return bad(
                "sample_interval",
                self.sample_interval,
                "must be between the step and 0.2 s",
            );
        }
        if !(self.pulse_duration >= 0.0 && self.pulse_duration < self.duration) {
            return bad(
                "pulse_duration",
                self.pulse_duration,
                "must be in [0, duration)",
            );
        }
        if !self.acceleration.is_finite() || self.acceleration.abs() > 5.0 {
            return bad(
                "acceleration",
                self.acceleration,
                "must be within +-5 m/s^2",
            );
        }
        Ok(self)
    }
}

/// The recorded payload response.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// Recording interval [s].
    pub dt: f64,
    /// Lateral offset from the trolley, x - u [m].
    pub lateral: Vec<f64>,
    /// Vertical offset from the static equilibrium [m].
    pub vertical: Vec<f64>,
}

/// Runs the pulse experiment at cable length `lo` [m] and mass `mass` [kg].
pub fn pulse_response(
    params: &CraneParams,
    lo: f64,
    mass: f64,
    spec: &PulseSpec,
) -> Result<Response, StudyError> {
    let spec = spec.validated()?;
    params.check_operating_point(lo, mass)?;
    let model = NonlinearModel::new(*params, mass)?;
    let h = spec.step;
    let steps = (spec.duration / h).round() as usize;
    let pulse_steps = (spec.pulse_duration / h).round() as usize;
    let every = ((spec.sample_interval / h).round() as usize).max(1);
    let eq = model.equilibrium(0.0, lo);
    let mut s = eq;
    let mut trolley = Trolley::at_rest(0.0);
    let hoist = Hoist::fixed(lo);
    let mut lateral = Vec::with_capacity(steps / every + 1);
    let mut vertical = Vec::with_capacity(steps / every + 1);
    for i in 0..steps {
        trolley.acceleration = if i < pulse_steps {
            spec.acceleration
        } else {
            0.0
        };
        model.step(&mut s, trolley, hoist, h);
        trolley = trolley.advanced(h);
        if (i + 1) % every == 0 {
            lateral.push(s.x - trolley.position);
            vertical.push(s.y - eq.y);
        }
    }
    if !(s.x.is_finite() && s.y.is_finite() && s.theta.is_finite()) {
        return Err(StudyError::Diverged { length: lo, mass });
    }
    Ok(Response {
        dt: every as f64 * h,
        lateral,
        vertical,
    })
}
