//! The daemon (`antisway run`): each cycle read -> validate -> `Controller::step` -> write,
//! under a fault supervisor. The pure parts (validation, supervision, status word) are
//! separate from the tokio loop so they can be tested without a PLC.

pub mod fault;
pub mod status;
pub mod supervisor;
pub mod validate;
pub mod wire;

pub use fault::{DaemonFault, Signal};
pub use supervisor::{Health, Supervisor, Transition};
pub use validate::{InputValidator, PhysicalLimits, Validated};
pub mod core;
pub mod cycle;
pub mod link;
pub mod service;
pub mod shutdown;
pub mod stats;
