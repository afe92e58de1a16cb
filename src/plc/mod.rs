//! PLC I/O: the configurable register map ([`map`]), the pure register codec and
//! per-cycle read/write plans ([`codec`]), and their typed errors ([`error`]).
//!
//! Everything here except the client session is pure: the same codec encodes what the
//! daemon writes and what the simulated PLC serves.

pub mod codec;
pub mod error;
pub mod map;

pub use codec::{Block, Codec, PlcInputs, PlcOutputs, ReadRequest, RegisterImage, WriteBlock};
pub use error::{DecodeError, EncodeError, MapError};
pub use map::{RegisterKind, RegisterMap, Signal, SignalSpec, ValueType, WordOrder};
