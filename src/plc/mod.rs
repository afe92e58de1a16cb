//! PLC I/O: the configurable register map ([`map`]), the pure register codec and
//! per-cycle read/write plans ([`codec`]), their typed errors ([`error`]), and the
//! resilient Modbus TCP client session ([`session`], with [`backoff`]).
//!
//! Everything except the session is pure: the same codec encodes what the daemon writes
//! and what the simulated PLC serves.

pub mod backoff;
pub mod codec;
pub mod error;
pub mod map;
pub mod session;

pub use codec::{Block, Codec, PlcInputs, PlcOutputs, ReadRequest, RegisterImage, WriteBlock};
pub use error::{DecodeError, EncodeError, ErrorKind, MapError, Operation, PlcError};
pub use map::{RegisterKind, RegisterMap, Signal, SignalSpec, ValueType, WordOrder};
pub use session::{ErrorCounts, Session, SessionCounters, SessionSettings};
