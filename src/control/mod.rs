//! The anti-sway controller: SSC delayed position feedback retuned every cycle from Eq. 47,
//! optional input shaping of the operator demand, limits and modes.
//!
//! Pure Rust: no tokio, no sockets, no clocks. `Controller::step(inputs, dt)` is the whole
//! per-cycle computation, the same in the offline simulator, the tests and the daemon.

pub mod io;

pub use io::{ControllerInputs, ControllerOutputs, FaultReason, Mode, Status};
