//! Why the daemon is in FAULT (bypass). One label per reason for logs and metrics; the
//! metric pre-declares every label of [`DaemonFault::ALL`], so the two cannot drift.

use std::fmt;

use serde::Serialize;

use crate::control::FaultReason;
use crate::plc::Signal;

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
    /// The PLC refused the command write (a Modbus exception on the write): it is not
    /// taking the command, so the daemon must not claim ACTIVE.
    WriteRejected,
    /// The PLC at `plc.address` is not the configured crane (`plc.expected_crane_id`
    /// against its crane id register): nothing is written to it.
    WrongPlc,
    /// The PLC heartbeat register stayed unchanged longer than `cycle.heartbeat_timeout_ms`.
    HeartbeatFrozen,
    /// The read is older than `cycle.max_input_age_ms` (its time to live expired).
    StaleInput,
    /// An input was NaN/infinite or physically impossible; the signal is named.
    InvalidInput(#[serde(serialize_with = "signal_name")] Signal),
    /// An input disagrees with the others or with what the drive can do (analytical
    /// redundancy, `daemon::consistency`); the signal is named.
    InconsistentInput(#[serde(serialize_with = "signal_name")] Signal),
    /// The PLC control word changed more than `cycle.max_mode_changes_per_s` times within
    /// a second; bypass until it has been steady for `cycle.mode_steady_ms`.
    ModeFlapping,
    /// The controller refused the operating point (see `control::FaultReason`).
    Controller(FaultReason),
    /// Path mode: the rope left the hoist's authority envelope (`path.hoist_envelope_length`,
    /// `hoist_envelope_speed`; `control::path::hoist_authority`). The same `reason` label as
    /// the trolley's envelope, `authority_exceeded` (one alert, one runbook entry, status
    /// bit 13); the log line names the hoist.
    HoistAuthority,
}

fn signal_name<S: serde::Serializer>(s: &Signal, ser: S) -> Result<S::Ok, S::Error> {
    ser.serialize_str(s.name())
}

/// Every reason the controller can give, for [`DaemonFault::ALL`].
const CONTROLLER_REASONS: [FaultReason; 3] = [
    FaultReason::NonFiniteInput,
    FaultReason::MassOutOfRange,
    FaultReason::AuthorityExceeded,
];

impl DaemonFault {
    /// One fault per `reason` label (the signal of `InvalidInput` is not part of the label;
    /// `HoistAuthority` shares the controller's `authority_exceeded`, listed once).
    /// A new variant with a label of its own must be listed here: [`DaemonFault::label`] is the exhaustive match to
    /// extend, and the metric pre-declares exactly these labels.
    pub const ALL: [DaemonFault; 14] = [
        Self::PlcUnreachable,
        Self::PlcTimeout,
        Self::PlcException,
        Self::PlcProtocol,
        Self::WriteRejected,
        Self::WrongPlc,
        Self::HeartbeatFrozen,
        Self::StaleInput,
        Self::InvalidInput(Signal::Mass),
        Self::InconsistentInput(Signal::TrolleyPosition),
        Self::ModeFlapping,
        Self::Controller(CONTROLLER_REASONS[0]),
        Self::Controller(CONTROLLER_REASONS[1]),
        Self::Controller(CONTROLLER_REASONS[2]),
    ];

    /// Every `reason` label, in [`DaemonFault::ALL`] order.
    pub fn labels() -> impl Iterator<Item = &'static str> {
        Self::ALL.into_iter().map(|f| f.label())
    }

    /// The daemon's name for a controller fault. The daemon judges every input against the
    /// one range table before the controller sees it (and hands it only time steps it can
    /// integrate), so the only non-finite input the controller can still refuse is the
    /// load-cell mass whose hold ran out: that is reported as the signal, like every other
    /// value fault.
    pub fn from_controller(r: FaultReason) -> Self {
        match r {
            FaultReason::NonFiniteInput => Self::InvalidInput(Signal::Mass),
            r => Self::Controller(r),
        }
    }

    /// Stable label for the `reason` metric label and log fields.
    pub fn label(&self) -> &'static str {
        match self {
            Self::PlcUnreachable => "plc_unreachable",
            Self::PlcTimeout => "modbus_timeout",
            Self::PlcException => "modbus_exception",
            Self::PlcProtocol => "modbus_protocol",
            Self::WriteRejected => "write_rejected",
            Self::WrongPlc => "wrong_plc",
            Self::HeartbeatFrozen => "plc_heartbeat_frozen",
            Self::StaleInput => "stale_input",
            Self::InvalidInput(_) => "invalid_input",
            Self::InconsistentInput(_) => "inconsistent_input",
            Self::ModeFlapping => "mode_flapping",
            Self::Controller(r) => controller_label(*r),
            Self::HoistAuthority => controller_label(FaultReason::AuthorityExceeded),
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

    /// Status word bit 13: inputs that disagree with each other, or a command refused at
    /// the authority envelope.
    pub fn is_inconsistent(&self) -> bool {
        matches!(
            self,
            Self::InconsistentInput(_)
                | Self::Controller(FaultReason::AuthorityExceeded)
                | Self::HoistAuthority
        )
    }

    /// The input signal this fault names, if any (counted on
    /// `antisway_invalid_inputs_total{signal}`).
    pub fn signal(&self) -> Option<Signal> {
        match self {
            Self::InvalidInput(s) | Self::InconsistentInput(s) => Some(*s),
            Self::ModeFlapping => Some(Signal::ControlWord),
            Self::HeartbeatFrozen => Some(Signal::PlcHeartbeat),
            _ => None,
        }
    }
}

/// The `reason` label of a controller fault. Adding a reason to `control::FaultReason`
/// breaks this match: add it to `CONTROLLER_REASONS` (and so to the metric) as well.
fn controller_label(r: FaultReason) -> &'static str {
    use FaultReason as R;
    match r {
        R::NonFiniteInput => "non_finite_input",
        R::MassOutOfRange => "mass_out_of_range",
        R::AuthorityExceeded => "authority_exceeded",
    }
}

impl fmt::Display for DaemonFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::PlcUnreachable => write!(f, "PLC unreachable"),
            Self::PlcTimeout => write!(f, "PLC request timed out"),
            Self::PlcException => write!(f, "PLC answered with a Modbus exception"),
            Self::PlcProtocol => write!(f, "PLC reply could not be decoded"),
            Self::WriteRejected => write!(f, "PLC refused the command write"),
            Self::WrongPlc => write!(
                f,
                "wrong PLC (crane id does not match plc.expected_crane_id)"
            ),
            Self::HeartbeatFrozen => write!(f, "PLC heartbeat frozen"),
            Self::StaleInput => write!(f, "PLC data older than its time to live"),
            Self::InvalidInput(s) => write!(f, "invalid input: {s}"),
            Self::InconsistentInput(s) => write!(
                f,
                "inconsistent input: {s} disagrees with the other signals"
            ),
            Self::ModeFlapping => write!(f, "mode flapping: the PLC control word keeps changing"),
            Self::Controller(r) => write!(f, "controller fault: {r:?}"),
            Self::HoistAuthority => write!(
                f,
                "hoist authority exceeded: the rope left the path plan's envelope"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_unique_and_cover_every_controller_reason() {
        let labels: Vec<&str> = DaemonFault::labels().collect();
        let mut sorted = labels.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), labels.len(), "{labels:?}");
        for r in CONTROLLER_REASONS {
            assert!(
                labels.contains(&DaemonFault::Controller(r).label()),
                "{r:?}"
            );
        }
        assert!(labels.contains(&"authority_exceeded"));
        // Every fault maps to a listed label, whatever signal it names.
        for s in Signal::ALL {
            assert!(labels.contains(&DaemonFault::InvalidInput(s).label()));
            assert!(labels.contains(&DaemonFault::InconsistentInput(s).label()));
        }
        assert!(labels.contains(&"inconsistent_input") && labels.contains(&"mode_flapping"));
        assert!(labels.contains(&DaemonFault::HoistAuthority.label()));
        assert!(DaemonFault::HoistAuthority.is_inconsistent());
    }

    #[test]
    fn a_non_finite_controller_input_is_the_mass() {
        assert_eq!(
            DaemonFault::from_controller(FaultReason::NonFiniteInput),
            DaemonFault::InvalidInput(Signal::Mass)
        );
        assert_eq!(
            DaemonFault::from_controller(FaultReason::AuthorityExceeded),
            DaemonFault::Controller(FaultReason::AuthorityExceeded)
        );
    }
}
