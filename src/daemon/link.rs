//! The daemon's view of the PLC connection: read the input block, write the output block.
//! Implemented by `plc::session::Session`; the loop is generic so it owns no Modbus details.

use std::fmt;
use std::future::Future;

use std::time::Duration;

use super::fault::DaemonFault;
use crate::plc::error::{ErrorKind, PlcError};
use crate::plc::session::{Session, SessionSettings};
use crate::plc::{PlcInputs, PlcOutputs, ProfileBlock};
use crate::telemetry::ModbusErrorKind;

/// Why one read or write failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkErrorKind {
    /// Not connected and the reconnect backoff has not expired: no request was sent.
    NotConnected,
    /// Connect refused / connection broke.
    Unreachable,
    /// No answer within the request timeout.
    Timeout,
    /// The PLC answered with a Modbus exception.
    Exception,
    /// Malformed or mismatched frame.
    Protocol,
    /// Registers arrived but do not fit the read plan (or an output does not fit its type).
    Decode,
    /// The PLC at the address is not the configured crane (identity check).
    WrongPlc,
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
            LinkErrorKind::NotConnected | LinkErrorKind::Unreachable => DaemonFault::PlcUnreachable,
            LinkErrorKind::Timeout => DaemonFault::PlcTimeout,
            LinkErrorKind::Exception => DaemonFault::PlcException,
            LinkErrorKind::Protocol | LinkErrorKind::Decode => DaemonFault::PlcProtocol,
            LinkErrorKind::WrongPlc => DaemonFault::WrongPlc,
        }
    }

    /// The supervisor's reason for a failed WRITE: a refusal (Modbus exception) is
    /// `write_rejected`; anything else is the same as on a read.
    pub fn write_fault(&self) -> DaemonFault {
        match self.kind {
            LinkErrorKind::Exception => DaemonFault::WriteRejected,
            _ => self.fault(),
        }
    }

    /// Whether a request went on the wire (a fast-fail while disconnected sent nothing).
    pub fn sent(&self) -> bool {
        self.kind != LinkErrorKind::NotConnected
    }

    /// The `antisway_modbus_errors_total{kind}` label; `None` when nothing was sent.
    pub fn metric(&self) -> Option<ModbusErrorKind> {
        Some(match self.kind {
            LinkErrorKind::NotConnected => return None,
            LinkErrorKind::Unreachable => ModbusErrorKind::Transport,
            LinkErrorKind::Timeout => ModbusErrorKind::Timeout,
            LinkErrorKind::Exception => ModbusErrorKind::Exception,
            LinkErrorKind::Protocol => ModbusErrorKind::Protocol,
            LinkErrorKind::Decode => ModbusErrorKind::Decode,
            LinkErrorKind::WrongPlc => ModbusErrorKind::Protocol,
        })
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
    /// Reads the obstacle profile block into `out` (path mode). A link without one says so.
    fn read_profile(
        &mut self,
        block: &ProfileBlock,
        out: &mut Vec<f64>,
    ) -> impl Future<Output = Result<(), LinkError>> + Send {
        let _ = (block, out);
        async {
            Err(LinkError::new(
                LinkErrorKind::Decode,
                "this link carries no obstacle profile",
            ))
        }
    }
    /// Closes the connection cleanly (at shutdown, after the bypass write).
    fn close(&mut self) -> impl Future<Output = ()> + Send {
        async {}
    }
}

impl From<PlcError> for LinkError {
    fn from(e: PlcError) -> Self {
        if matches!(e, PlcError::WrongPlc { .. }) {
            return LinkError::new(LinkErrorKind::WrongPlc, e.to_string());
        }
        let kind = match e.kind() {
            ErrorKind::NotConnected => LinkErrorKind::NotConnected,
            ErrorKind::Transport => LinkErrorKind::Unreachable,
            ErrorKind::Timeout => LinkErrorKind::Timeout,
            ErrorKind::Exception => LinkErrorKind::Exception,
            ErrorKind::Protocol => LinkErrorKind::Protocol,
            ErrorKind::Decode | ErrorKind::Encode => LinkErrorKind::Decode,
        };
        LinkError::new(kind, e.to_string())
    }
}

/// The `[plc]` settings as the session wants them.
pub fn session_settings(plc: &crate::settings::PlcSettings) -> SessionSettings {
    let ms = |v: f64| Duration::from_secs_f64(v.max(0.0) / 1000.0);
    SessionSettings {
        address: plc.address.clone(),
        connect_timeout: ms(plc.connect_timeout_ms),
        request_timeout: ms(plc.request_timeout_ms),
        backoff_min: ms(plc.backoff_min_ms),
        backoff_max: ms(plc.backoff_max_ms),
        // A link is stable again after one backoff cap of service, at least 1 s.
        stable_after: ms(plc.backoff_max_ms.max(1000.0)),
        max_connects_per_minute: plc.max_reconnects_per_minute,
        identity: (plc.expected_crane_id != 0).then(|| {
            (
                plc.map.unit_id,
                plc.crane_id_address,
                u16::try_from(plc.expected_crane_id).unwrap_or(u16::MAX),
            )
        }),
        ..SessionSettings::default()
    }
}

/// While the session waits to retry a wrong PLC, its fast failures keep that reason.
fn keep_wrong_plc(session: &Session, e: PlcError) -> LinkError {
    let mut l = LinkError::from(e);
    if l.kind == LinkErrorKind::NotConnected && session.wrong_plc().is_some() {
        l.kind = LinkErrorKind::WrongPlc;
    }
    l
}

impl PlcLink for Session {
    async fn read(&mut self) -> Result<PlcInputs, LinkError> {
        match self.read_inputs().await {
            Ok(i) => Ok(i),
            Err(e) => Err(keep_wrong_plc(self, e)),
        }
    }

    async fn write(&mut self, out: &PlcOutputs) -> Result<(), LinkError> {
        match self.write_outputs(out).await {
            Ok(()) => Ok(()),
            Err(e) => Err(keep_wrong_plc(self, e)),
        }
    }

    async fn read_profile(
        &mut self,
        block: &ProfileBlock,
        out: &mut Vec<f64>,
    ) -> Result<(), LinkError> {
        match Session::read_profile(self, block, out).await {
            Ok(()) => Ok(()),
            Err(e) => Err(keep_wrong_plc(self, e)),
        }
    }

    fn is_connected(&self) -> bool {
        Session::is_connected(self)
    }

    fn reconnects(&self) -> u64 {
        self.counters().reconnects
    }

    async fn close(&mut self) {
        self.disconnect().await;
    }
}
