use thiserror::Error;

/// Why a crane parameter or an operating point was rejected.
///
/// Every variant names the offending quantity so the message can be shown to an operator
/// or an integrator as is.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    #[error("{name} must be a finite number, got {value}")]
    NotFinite { name: &'static str, value: f64 },
    #[error("{name} must be greater than zero, got {value}")]
    NotPositive { name: &'static str, value: f64 },
    #[error(
        "the trolley sheave spacing d ({d} m) must be larger than the spreader sheave spacing w ({w} m)"
    )]
    SheavesNotTrapezoid { d: f64, w: f64 },
    #[error(
        "cable length {lo} m is too short for this reeving: it must exceed a*R = {min} m \
         (the rigid-link formula Eq. 1 is singular there)"
    )]
    CableTooShort { lo: f64, min: f64 },
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, ModelError> {
    if !value.is_finite() {
        return Err(ModelError::NotFinite { name, value });
    }
    if value <= 0.0 {
        return Err(ModelError::NotPositive { name, value });
    }
    Ok(value)
}
