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
            Self::PlcTimeout => "modbus_timeout",
            Self::PlcException => "modbus_exception",
            Self::PlcProtocol => "modbus_protocol",
            Self::HeartbeatFrozen => "plc_heartbeat_frozen",
            Self::StaleInput => "stale_input",
            Self::InvalidInput(_) => "invalid_input",
            Self::Controller(r) => controller_label(*r),
        }
    }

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

/// The `reason` label of a controller fault (matches `telemetry::metrics::DEFAULT_FAULT_REASONS`).
fn controller_label(r: crate::control::FaultReason) -> &'static str {
    use crate::control::FaultReason as R;
    match r {
        R::NonFiniteInput => "non_finite_input",
        R::CableLengthOutOfRange => "cable_length_out_of_range",
        R::MassOutOfRange => "mass_out_of_range",
        R::VelocityOutOfRange => "velocity_out_of_range",
        R::DemandOutOfRange => "demand_out_of_range",
        R::InvalidTimeStep => "invalid_time_step",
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

impl Signal {
    /// The matching `antisway_invalid_inputs_total{signal}` label.
    pub fn metric(&self) -> crate::telemetry::InputSignal {
        use crate::telemetry::InputSignal as I;
        match self {
            Self::TrolleyPosition => I::TrolleyPosition,
            Self::TrolleyVelocity => I::TrolleyVelocity,
            Self::CableLength => I::HoistLength,
            Self::Mass => I::Mass,
            Self::OperatorAcceleration => I::OperatorDemand,
        }
    }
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
