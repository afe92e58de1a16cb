//! The daemon (`antisway run`): each cycle tick -> read -> [`core::CycleCore::step`]
//! (validate -> supervisor -> `Controller::step`) -> write -> [`publish::Publisher`].
//! The pure parts (validation, supervision, status word, the cycle core) are separate from
//! the tokio loop so they run without a PLC, in the deterministic harness
//! (`sim::offline::harness`) as in the tests.

pub mod coast;
pub mod consistency;
pub mod core;
pub mod cycle;
pub mod cycle_log;
pub mod deadlines;
pub mod fault;
pub mod link;
pub mod path_mode;
pub mod path_planner;
pub mod publish;
pub mod realtime;
pub mod recorder_writer;
pub mod refusal;
pub mod service;
pub mod shutdown;
pub mod stats;
pub mod status;
pub mod supervisor;
pub mod target_frame;
pub mod trust_window;
pub mod validate;

pub use fault::DaemonFault;
pub use supervisor::{Health, Supervisor, Transition};
pub use validate::{InputValidator, PhysicalLimits, Validated};
