//! The fault supervisor: a pure state machine fed one observation per cycle.
//!
//! Any fault puts the daemon in FAULT (bypass) at once; leaving FAULT needs
//! `cycle.recovery_cycles` consecutive good cycles, so a flickering link or a value hovering
//! at a limit does not toggle the crane between anti-sway and bypass. Only transitions are
//! returned (for one log line each), never per-cycle repeats.

use serde::Serialize;

use super::fault::DaemonFault;

/// The supervisor's view of the daemon.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Health {
    /// No good cycle yet since start.
    Starting,
    /// Inputs trusted: the controller's mode (OFF/SHADOW/ACTIVE) applies.
    Ok,
    /// Bypass because of the reason; `good` consecutive good cycles seen so far.
    Fault { reason: DaemonFault, good: u32 },
}

impl Health {
    pub fn is_ok(&self) -> bool {
        matches!(self, Health::Ok)
    }
}

/// A change worth one log line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// The first good cycle after start.
    Started,
    /// Ok (or Starting) -> Fault, or a fault whose reason changed.
    Faulted {
        reason: DaemonFault,
        previous: Option<DaemonFault>,
    },
    /// Fault -> Ok after the hysteresis; `reason` is the fault that cleared.
    Recovered { reason: DaemonFault, cycles: u32 },
}

/// See the module docs.
#[derive(Debug, Clone)]
pub struct Supervisor {
    recovery_cycles: u32,
    health: Health,
}

impl Supervisor {
    pub fn new(recovery_cycles: u32) -> Self {
        Self {
            recovery_cycles: recovery_cycles.max(1),
            health: Health::Starting,
        }
    }

    pub fn health(&self) -> Health {
        self.health
    }

    /// Feeds one cycle's outcome (`None` = everything good) and returns the transition, if
    /// any.
    pub fn observe(&mut self, fault: Option<DaemonFault>) -> Option<Transition> {
        match (self.health, fault) {
            (Health::Starting, None) => {
                self.health = Health::Ok;
                Some(Transition::Started)
            }
            (Health::Ok, None) => None,
            (Health::Starting | Health::Ok, Some(reason)) => {
                self.health = Health::Fault { reason, good: 0 };
                Some(Transition::Faulted {
                    reason,
                    previous: None,
                })
            }
            (Health::Fault { reason: old, .. }, Some(reason)) => {
                self.health = Health::Fault { reason, good: 0 };
                (old != reason).then_some(Transition::Faulted {
                    reason,
                    previous: Some(old),
                })
            }
            (Health::Fault { reason, good }, None) => {
                let good = good.saturating_add(1);
                if good >= self.recovery_cycles {
                    self.health = Health::Ok;
                    Some(Transition::Recovered {
                        reason,
                        cycles: good,
                    })
                } else {
                    self.health = Health::Fault { reason, good };
                    None
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plc::Signal;

    #[test]
    fn first_good_cycle_starts_and_steady_state_is_silent() {
        let mut s = Supervisor::new(3);
        assert_eq!(s.health(), Health::Starting);
        assert_eq!(s.observe(None), Some(Transition::Started));
        for _ in 0..100 {
            assert_eq!(s.observe(None), None);
        }
        assert!(s.health().is_ok());
    }

    #[test]
    fn fault_is_immediate_and_logged_once() {
        let mut s = Supervisor::new(3);
        s.observe(None);
        let t = s.observe(Some(DaemonFault::PlcTimeout));
        assert_eq!(
            t,
            Some(Transition::Faulted {
                reason: DaemonFault::PlcTimeout,
                previous: None
            })
        );
        for _ in 0..50 {
            assert_eq!(s.observe(Some(DaemonFault::PlcTimeout)), None);
        }
        // a new reason is a new line
        let t = s.observe(Some(DaemonFault::PlcUnreachable));
        assert!(matches!(
            t,
            Some(Transition::Faulted {
                reason: DaemonFault::PlcUnreachable,
                previous: Some(DaemonFault::PlcTimeout)
            })
        ));
    }

    #[test]
    fn recovery_needs_n_consecutive_good_cycles() {
        let mut s = Supervisor::new(3);
        let bad = Some(DaemonFault::InvalidInput(Signal::Mass));
        s.observe(bad);
        assert_eq!(s.observe(None), None);
        assert_eq!(s.observe(None), None);
        // one bad cycle restarts the count, silently (same reason)
        assert_eq!(s.observe(bad), None);
        assert_eq!(s.observe(None), None);
        assert_eq!(s.observe(None), None);
        assert!(!s.health().is_ok());
        assert_eq!(
            s.observe(None),
            Some(Transition::Recovered {
                reason: DaemonFault::InvalidInput(Signal::Mass),
                cycles: 3
            })
        );
        assert!(s.health().is_ok());
    }

    #[test]
    fn a_fault_before_the_first_good_cycle_still_needs_hysteresis() {
        let mut s = Supervisor::new(2);
        assert!(matches!(
            s.observe(Some(DaemonFault::PlcUnreachable)),
            Some(Transition::Faulted { .. })
        ));
        assert_eq!(s.observe(None), None);
        assert!(matches!(
            s.observe(None),
            Some(Transition::Recovered { .. })
        ));
    }
}
