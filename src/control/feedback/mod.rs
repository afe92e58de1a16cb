//! Feedback: the correction computed from what was measured, and the bounds on it.
//!
//! The SSC delayed position feedback (`ssc`), with the root analysis of its loop that gives
//! the delay and the gain (`tuning`) and the delay line it reads the sway through
//! (`delay_line`, also the shaper's impulse history); the gain-scheduled LQR on the model
//! error (`lqr`); the authority envelope, which saturates the feedback and faults when a
//! command would leave the band around the operator's own path (`authority`). They belong
//! together because this is the part of the command that acts on measurements, so the part
//! a lying or broken input can drive: its gains and its bounds are reviewed in one place.

pub mod authority;
pub mod delay_line;
pub mod lqr;
pub mod ssc;
pub mod tuning;
