//! Why the daemon is in FAULT (bypass). One label per reason for logs and metrics.

use std::fmt;

use serde::Serialize;

/// A reason for FAULT/bypass found by the daemon shell (communication, input trust) or
/// reported by the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DaemonFault {
    /// No TCP connection to the PLC (refused, reset, reconnecting).
    PlcUnreachable,
    /// A Modbus request did not complete within `plc.request_timeout_ms`.
    PlcTimeout,
    /// The PLC answered with a Modbus exception (illegal address, device busy, ...).
    PlcException,
    /// The reply could not be decoded (wrong length, protocol error).
    PlcProtocol,
    /// The PLC heartbeat register stayed unchanged longer than `cycle.heartbeat_timeout_ms`.
    HeartbeatFrozen,
    /// The read is older than `cycle.max_input_age_ms` (its time to live expired).
    StaleInput,
    /// An input was NaN/infinite or physically impossible; the signal is named.
    InvalidInput(Signal),
    /// The controller refused the operating point (see `control::FaultReason`).
    Controller(crate::control::FaultReason),
}

impl DaemonFault {
    /// Stable label for the `reason` metric label and log fields.
    pub fn label(&self) -> &'static str {
        match self {
            Self::PlcUnreachable => "plc_unreachable",
            Self::PlcTimeout => "plc_timeout",
            Self::PlcException => "plc_exception",
            Self::PlcProtocol => "plc_protocol",
            Self::HeartbeatFrozen => "heartbeat_frozen",
            Self::StaleInput => "stale_input",
            Self::InvalidInput(_) => "invalid_input",
            Self::Controller(_) => "controller",
        }
    }

    /// Every label, for pre-registering metric series at zero.
    pub const LABELS: [&'static str; 8] = [
        "plc_unreachable",
        "plc_timeout",
        "plc_exception",
        "plc_protocol",
        "heartbeat_frozen",
        "stale_input",
        "invalid_input",
        "controller",
    ];

    /// Status word bit 3: the inputs are not fresh (no read, timed out, expired, frozen PLC).
    pub fn is_stale(&self) -> bool {
        matches!(
            self,
            Self::PlcUnreachable
                | Self::PlcTimeout
                | Self::PlcException
                | Self::PlcProtocol
                | Self::HeartbeatFrozen
                | Self::StaleInput
        )
    }

    /// Status word bit 4: an input value was rejected.
    pub fn is_invalid(&self) -> bool {
        matches!(self, Self::InvalidInput(_) | Self::Controller(_))
    }
}

impl fmt::Display for DaemonFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::PlcUnreachable => write!(f, "PLC unreachable"),
            Self::PlcTimeout => write!(f, "PLC request timed out"),
            Self::PlcException => write!(f, "PLC answered with a Modbus exception"),
            Self::PlcProtocol => write!(f, "PLC reply could not be decoded"),
            Self::HeartbeatFrozen => write!(f, "PLC heartbeat frozen"),
            Self::StaleInput => write!(f, "PLC data older than its time to live"),
            Self::InvalidInput(s) => write!(f, "invalid input: {s}"),
            Self::Controller(r) => write!(f, "controller fault: {r:?}"),
        }
    }
}

/// A PLC input signal, for naming what was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Signal {
    TrolleyPosition,
    TrolleyVelocity,
    CableLength,
    Mass,
    OperatorAcceleration,
}

impl fmt::Display for Signal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::TrolleyPosition => "trolley_position",
            Self::TrolleyVelocity => "trolley_velocity",
            Self::CableLength => "cable_length",
            Self::Mass => "mass",
            Self::OperatorAcceleration => "operator_acceleration",
        })
    }
}
