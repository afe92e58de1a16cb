//! The status word the daemon writes to the PLC every cycle (register 107 in the default
//! map): which bits are set when. The bits themselves are the contract's
//! ([`StatusWord`]). The PLC forwards the acceleration command to the drive only while
//! ACTIVE is set, FAULT clear and the daemon heartbeat keeps changing.

use crate::control::{ControllerOutputs, Mode};
use crate::plc::StatusWord;

use super::fault::DaemonFault;
use super::supervisor::Health;

/// Everything the status word is made of, for one cycle.
#[derive(Debug, Clone, Copy)]
pub struct StatusParts<'a> {
    /// The supervisor's state after this cycle's observation.
    pub health: Health,
    /// This cycle's own fault, if any (drives bits 3 and 4).
    pub fault: Option<DaemonFault>,
    /// The controller's outputs, when it ran this cycle.
    pub controller: Option<&'a ControllerOutputs>,
    /// The mapped sway sensor had no usable value (bit 8).
    pub sway_rejected: bool,
    /// The load cell had no usable value and the last good mass is held (bit 12).
    pub mass_held: bool,
}

/// Composes the status word. ACTIVE is only ever set when the supervisor trusts the inputs
/// and the controller itself is active.
pub fn compose(p: &StatusParts<'_>) -> StatusWord {
    let ok = p.health.is_ok();
    let mut w = StatusWord::default();
    if let Some(c) = p.controller {
        let st = &c.status;
        w = w
            .with(
                StatusWord::ACTIVE,
                ok && c.mode == Mode::Active && st.active,
            )
            .with(StatusWord::SHADOW, ok && c.mode == Mode::Shadow)
            .with(
                StatusWord::FAULT | StatusWord::INVALID_INPUT,
                c.mode == Mode::Fault || st.fault,
            )
            .with(StatusWord::NO_SWAY_SOURCE, st.no_sway_source)
            .with(StatusWord::COMMAND_LIMITED, st.limited)
            .with(StatusWord::SENSORLESS, st.sensorless)
            .with(StatusWord::POSITIONING, st.positioning)
            .with(StatusWord::TARGET_REFUSED, st.target_refused);
    }
    w = w.with(StatusWord::FAULT, matches!(p.health, Health::Fault { .. }));
    if let Some(f) = p.fault {
        w = w
            .with(StatusWord::FAULT, true)
            .with(StatusWord::STALE_INPUT, f.is_stale())
            .with(StatusWord::INVALID_INPUT, f.is_invalid())
            .with(StatusWord::INCONSISTENT, f.is_inconsistent());
    }
    let model_rejected = p.controller.is_some_and(|c| c.status.sensor_rejected);
    w.with(
        StatusWord::SWAY_SENSOR_REJECTED,
        p.sway_rejected || model_rejected,
    )
    .with(StatusWord::MASS_HELD, p.mass_held)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Status;
    use crate::plc::Signal;
    use StatusWord as W;

    /// A healthy cycle in which the controller ran with `c`, nothing rejected.
    fn healthy(c: &ControllerOutputs) -> StatusParts<'_> {
        StatusParts {
            health: Health::Ok,
            fault: None,
            controller: Some(c),
            sway_rejected: false,
            mass_held: false,
        }
    }

    fn bits(p: &StatusParts<'_>) -> u16 {
        compose(p).bits()
    }

    fn out(mode: Mode) -> ControllerOutputs {
        ControllerOutputs {
            acceleration: 0.1,
            frequency_hz: 0.1,
            rigid_frequency_hz: 0.1,
            sway_angle: 0.0,
            sway_rate: 0.0,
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
            deviation: Default::default(),
        }
    }

    #[test]
    fn active_only_when_healthy_and_controller_active() {
        let a = out(Mode::Active);
        let p = healthy(&a);
        assert_eq!(bits(&p), W::ACTIVE);
        let recovering = StatusParts {
            health: Health::Fault {
                reason: DaemonFault::PlcTimeout,
                good: 3,
            },
            ..p
        };
        assert_eq!(bits(&recovering), W::FAULT, "no ACTIVE while recovering");
        let s = out(Mode::Shadow);
        assert_eq!(
            bits(&StatusParts {
                controller: Some(&s),
                ..p
            }),
            W::SHADOW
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
            mass_held: false,
        };
        assert_eq!(bits(&p), W::FAULT | W::STALE_INPUT);
        let p = StatusParts {
            fault: Some(DaemonFault::InvalidInput(Signal::Mass)),
            ..p
        };
        assert_eq!(bits(&p), W::FAULT | W::INVALID_INPUT);
        let p = StatusParts {
            fault: Some(DaemonFault::HeartbeatFrozen),
            sway_rejected: true,
            ..p
        };
        assert_eq!(
            bits(&p),
            W::FAULT | W::STALE_INPUT | W::SWAY_SENSOR_REJECTED
        );
    }

    #[test]
    fn controller_flags_pass_through() {
        let mut a = out(Mode::Active);
        a.status.limited = true;
        a.status.sensorless = true;
        a.status.positioning = true;
        let p = healthy(&a);
        assert_eq!(
            bits(&p),
            W::ACTIVE | W::COMMAND_LIMITED | W::SENSORLESS | W::POSITIONING
        );
        let mut b = a;
        b.status.positioning = false;
        b.status.target_refused = true;
        let p = StatusParts {
            controller: Some(&b),
            mass_held: true,
            ..p
        };
        assert_eq!(
            bits(&p),
            W::ACTIVE | W::COMMAND_LIMITED | W::SENSORLESS | W::TARGET_REFUSED | W::MASS_HELD
        );
    }
}
