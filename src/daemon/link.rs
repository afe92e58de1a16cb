//! The daemon's view of the PLC connection: read the input block, write the output block.
//! Implemented by `plc::session::Session`; the loop is generic so it owns no Modbus details.

use std::fmt;
use std::future::Future;

use super::fault::DaemonFault;
use super::wire::{PlcInputs, PlcOutputs};
use crate::telemetry::ModbusErrorKind;

/// Why one read or write failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkErrorKind {
    /// Not connected / connect refused / connection broke.
    Unreachable,
    /// No answer within the request timeout.
    Timeout,
    /// The PLC answered with a Modbus exception.
    Exception,
    /// Malformed or mismatched frame.
    Protocol,
    /// Registers arrived but do not decode into the configured types.
    Decode,
}

/// A failed PLC transaction, with a message for the log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkError {
    pub kind: LinkErrorKind,
    pub message: String,
}

impl fmt::Display for LinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl LinkError {
    pub fn new(kind: LinkErrorKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
        }
    }

    /// The supervisor's reason for this failure.
    pub fn fault(&self) -> DaemonFault {
        match self.kind {
            LinkErrorKind::Unreachable => DaemonFault::PlcUnreachable,
            LinkErrorKind::Timeout => DaemonFault::PlcTimeout,
            LinkErrorKind::Exception => DaemonFault::PlcException,
            LinkErrorKind::Protocol | LinkErrorKind::Decode => DaemonFault::PlcProtocol,
        }
    }

    /// The `antisway_modbus_errors_total{kind}` label.
    pub fn metric(&self) -> ModbusErrorKind {
        match self.kind {
            LinkErrorKind::Unreachable => ModbusErrorKind::Transport,
            LinkErrorKind::Timeout => ModbusErrorKind::Timeout,
            LinkErrorKind::Exception => ModbusErrorKind::Exception,
            LinkErrorKind::Protocol => ModbusErrorKind::Protocol,
            LinkErrorKind::Decode => ModbusErrorKind::Decode,
        }
    }
}

/// One PLC, as the control loop uses it. Every call must return within the configured
/// timeouts (the implementation owns them and the reconnect policy).
pub trait PlcLink {
    /// Reads and decodes the PLC -> daemon signals (coalesced requests).
    fn read(&mut self) -> impl Future<Output = Result<PlcInputs, LinkError>> + Send;
    /// Encodes and writes the daemon -> PLC signals (one write-multiple per block).
    fn write(&mut self, out: &PlcOutputs) -> impl Future<Output = Result<(), LinkError>> + Send;
    /// Whether a connection is currently established.
    fn is_connected(&self) -> bool;
    /// Successful reconnections since start (the first connect is not counted).
    fn reconnects(&self) -> u64;
}
