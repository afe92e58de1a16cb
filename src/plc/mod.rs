//! PLC I/O, split by job around one table of signals:
//! - [`contract`]: the records one cycle reads and writes, the control and status words;
//! - [`signal`]: every signal and its facts (the one table);
//! - [`modbus`]: register kinds, value types, word orders, request limits, spans;
//! - [`value`]: a signal's raw registers <-> its engineering value;
//! - [`map`]: the configurable register map and its validation;
//! - [`io_plan`]: the per-cycle read and write plan built from a map ([`IoPlan`], named
//!   apart from the controller's motion plan);
//! - [`profile_block`]: the obstacle profile of path mode (many values, read apart);
//! - [`image`]: the register image a server holds;
//! - [`plausible`]: the one range table, which value of each input signal is plausible;
//! - [`error`]: typed errors; [`session`]: the Modbus TCP client (its reconnect and log
//!   policy apart, pure, in [`link_policy`] over [`backoff`]), over
//!   [`frame`]: the allocation-free MBAP/PDU codec it sends and checks frames with.
//!
//! Everything except the session is pure: the same plan encodes what the daemon writes and
//! what the simulated PLC serves. Nothing here knows the controller.

pub mod backoff;
pub mod contract;
pub mod error;
pub mod frame;
pub mod image;
pub mod io_plan;
pub mod link_policy;
pub mod log_limit;
pub mod map;
pub mod modbus;
pub mod plausible;
pub mod profile_block;
pub mod session;
pub mod signal;
pub mod value;

pub use contract::{ControlWord, PlcInputs, PlcOutputs, StatusWord, Value};
pub use error::{DecodeError, EncodeError, ErrorKind, MapError, Operation, PlcError};
pub use image::RegisterImage;
pub use io_plan::IoPlan;
pub use map::{RegisterMap, SignalSpec};
pub use modbus::{Block, RegisterKind, Span, ValueType, WordOrder, WriteBlock};
pub use plausible::PhysicalLimits;
pub use profile_block::{ProfileBlock, ProfileBlockError, ProfileBlockSpec};
pub use session::{ErrorCounts, Session, SessionCounters, SessionSettings};
pub use signal::{Direction, Signal, SignalSet};
