//! The status word the daemon writes to the PLC every cycle (register 107 in the default
//! map). The PLC forwards the acceleration command to the drive only while bit 0 (ACTIVE) is
//! set and the daemon heartbeat keeps changing.

use crate::control::{ControllerOutputs, Mode};

use super::fault::DaemonFault;
use super::supervisor::Health;

/// bit 0: the command register carries anti-sway; the PLC may forward it.
pub const ACTIVE: u16 = 1 << 0;
/// bit 1: SHADOW: everything computed and published, command = operator demand.
pub const SHADOW: u16 = 1 << 1;
/// bit 2: FAULT: bypass because of a fault (reason in logs and metrics).
pub const FAULT: u16 = 1 << 2;
/// bit 3: this cycle's inputs are not fresh (read failed/timed out, expired, PLC frozen).
pub const STALE_INPUT: u16 = 1 << 3;
/// bit 4: this cycle's inputs were rejected (NaN/infinite/out of physical range).
pub const INVALID_INPUT: u16 = 1 << 4;
/// bit 5: no sway source (no valid sensor and no estimate available).
pub const NO_SWAY_SOURCE: u16 = 1 << 5;
/// bit 6: the command was limited (acceleration, jerk, speed or correction clamp).
pub const COMMAND_LIMITED: u16 = 1 << 6;
/// bit 7: the sway angle in use is the sensorless estimate.
pub const SENSORLESS: u16 = 1 << 7;
/// bit 8: the sway sensor sent an implausible value this cycle; it was ignored.
pub const SWAY_SENSOR_REJECTED: u16 = 1 << 8;

/// Everything the status word is made of, for one cycle.
#[derive(Debug, Clone, Copy)]
pub struct StatusParts<'a> {
    /// The supervisor's state after this cycle's observation.
    pub health: Health,
    /// This cycle's own fault, if any (drives bits 3 and 4).
    pub fault: Option<DaemonFault>,
    /// The controller's outputs, when it ran this cycle.
    pub controller: Option<&'a ControllerOutputs>,
    /// The sway sensor value was dropped as implausible.
    pub sway_rejected: bool,
}

/// Composes the status word. ACTIVE is only ever set when the supervisor trusts the inputs
/// and the controller itself is active.
pub fn compose(p: &StatusParts<'_>) -> u16 {
    let mut w = 0u16;
    let ok = p.health.is_ok();
    if let Some(c) = p.controller {
        if ok && c.mode == Mode::Active && c.status.active {
            w |= ACTIVE;
        }
        if ok && c.mode == Mode::Shadow {
            w |= SHADOW;
        }
        if c.mode == Mode::Fault || c.status.fault {
            w |= FAULT | INVALID_INPUT;
        }
        if c.status.no_sway_source {
            w |= NO_SWAY_SOURCE;
        }
        if c.status.limited {
            w |= COMMAND_LIMITED;
        }
        if c.status.sensorless {
            w |= SENSORLESS;
        }
    }
    if matches!(p.health, Health::Fault { .. }) {
        w |= FAULT;
    }
    if let Some(f) = p.fault {
        w |= FAULT;
        if f.is_stale() {
            w |= STALE_INPUT;
        }
        if f.is_invalid() {
            w |= INVALID_INPUT;
        }
    }
    if p.sway_rejected {
        w |= SWAY_SENSOR_REJECTED;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Status;
    use crate::daemon::fault::Signal;

    fn out(mode: Mode) -> ControllerOutputs {
        ControllerOutputs {
            acceleration: 0.1,
            frequency_hz: 0.1,
            rigid_frequency_hz: 0.1,
            sway_angle: 0.0,
            mode,
            status: Status {
                active: mode == Mode::Active,
                shadow: mode == Mode::Shadow,
                ..Status::default()
            },
            fault: None,
            anti_sway_acceleration: 0.1,
            delay: 2.5,
            correction: 0.0,
            filtered_mass: 30_000.0,
        }
    }

    #[test]
    fn active_only_when_healthy_and_controller_active() {
        let a = out(Mode::Active);
        let p = StatusParts {
            health: Health::Ok,
            fault: None,
            controller: Some(&a),
            sway_rejected: false,
        };
        assert_eq!(compose(&p), ACTIVE);
        let recovering = StatusParts {
            health: Health::Fault {
                reason: DaemonFault::PlcTimeout,
                good: 3,
            },
            ..p
        };
        assert_eq!(compose(&recovering), FAULT, "no ACTIVE while recovering");
        let s = out(Mode::Shadow);
        assert_eq!(
            compose(&StatusParts {
                controller: Some(&s),
                ..p
            }),
            SHADOW
        );
    }

    #[test]
    fn fault_bits_say_stale_or_invalid() {
        let p = StatusParts {
            health: Health::Fault {
                reason: DaemonFault::PlcUnreachable,
                good: 0,
            },
            fault: Some(DaemonFault::PlcUnreachable),
            controller: None,
            sway_rejected: false,
        };
        assert_eq!(compose(&p), FAULT | STALE_INPUT);
        let p = StatusParts {
            fault: Some(DaemonFault::InvalidInput(Signal::Mass)),
            ..p
        };
        assert_eq!(compose(&p), FAULT | INVALID_INPUT);
        let p = StatusParts {
            fault: Some(DaemonFault::HeartbeatFrozen),
            sway_rejected: true,
            ..p
        };
        assert_eq!(compose(&p), FAULT | STALE_INPUT | SWAY_SENSOR_REJECTED);
    }

    #[test]
    fn controller_flags_pass_through() {
        let mut a = out(Mode::Active);
        a.status.limited = true;
        a.status.sensorless = true;
        let p = StatusParts {
            health: Health::Ok,
            fault: None,
            controller: Some(&a),
            sway_rejected: false,
        };
        assert_eq!(compose(&p), ACTIVE | COMMAND_LIMITED | SENSORLESS);
    }
}
