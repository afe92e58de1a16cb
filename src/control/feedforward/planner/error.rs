//! Why no plan was made ([`PlanError`]).

use thiserror::Error;

/// Why no plan was made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// An input (start state, target, hoist forecast) was NaN, infinite or out of its
    /// domain.
    #[error("planner input {name} is unusable: {value}")]
    InvalidInput { name: &'static str, value: f64 },
    /// The target is outside the configured travel limits (the caller refuses it).
    #[error("target {target} m is outside the travel limits [{min}, {max}] m")]
    TargetOutOfRange { target: f64, min: f64, max: f64 },
    /// The mode function returned a mode that is not finite and positive.
    #[error("no usable sway mode at rope length {rope_length} m")]
    InvalidMode { rope_length: f64 },
    /// No two-pulse profile satisfies the limits.
    #[error("no feasible plan: {reason}")]
    Infeasible { reason: &'static str },
    /// Newton did not reach the tolerance within its iteration bound.
    #[error(
        "{phase} did not converge in {iterations} iterations (sway residual {sway:e} rad, \
         position residual {position:e} m)"
    )]
    NotConverged {
        phase: &'static str,
        iterations: u32,
        sway: f64,
        position: f64,
    },
}
