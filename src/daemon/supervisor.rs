//! The fault supervisor: a pure state machine fed one observation per cycle.
//!
//! Any fault puts the daemon in FAULT (bypass) at once; leaving FAULT needs the inputs good
//! for `cycle.recovery_ms` since the last bad cycle (time, not cycles: the same hysteresis
//! at 100 Hz and 1 kHz), so a flickering link or a value hovering at a limit does not toggle
//! the crane between anti-sway and bypass. Only transitions are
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
    /// Good time needed after the last bad cycle [s].
    recovery_s: f64,
    health: Health,
    /// Time of the last bad cycle [s].
    last_bad: f64,
}

/// Rounding slack on the recovery time [s] (cycle times are sums of float periods).
const TIME_SLACK: f64 = 1e-6;

impl Supervisor {
    /// `recovery_s`: how long the inputs must stay good after the last bad cycle [s]; at
    /// least one good cycle is always needed.
    pub fn new(recovery_s: f64) -> Self {
        Self {
            recovery_s: if recovery_s.is_finite() {
                recovery_s.max(0.0)
            } else {
                0.0
            },
            health: Health::Starting,
            last_bad: f64::NEG_INFINITY,
        }
    }

    pub fn health(&self) -> Health {
        self.health
    }

    /// Feeds one cycle's outcome at time `t` [s] (`None` = everything good) and returns
    /// the transition, if any.
    pub fn observe(&mut self, fault: Option<DaemonFault>, t: f64) -> Option<Transition> {
        if fault.is_some() {
            self.last_bad = t;
        }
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
                if t - self.last_bad + TIME_SLACK >= self.recovery_s || !t.is_finite() {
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

    /// Feeds observations 10 ms apart.
    struct Clocked(Supervisor, f64);

    impl Clocked {
        fn new(cycles: u32) -> Self {
            Self(Supervisor::new(f64::from(cycles) * 0.01), 0.0)
        }
        fn observe(&mut self, f: Option<DaemonFault>) -> Option<Transition> {
            self.1 += 0.01;
            self.0.observe(f, self.1)
        }
        fn health(&self) -> Health {
            self.0.health()
        }
    }

    #[test]
    fn recovery_is_time_not_cycles() {
        // 200 ms of good inputs: 20 cycles at 100 Hz, 200 at 1 kHz.
        for (period, cycles) in [(0.01, 20), (0.001, 200)] {
            let mut s = Supervisor::new(0.2);
            s.observe(Some(DaemonFault::PlcTimeout), 0.0);
            let mut n = 0;
            let t = loop {
                n += 1;
                let t = f64::from(n) * period;
                if let Some(Transition::Recovered { cycles, .. }) = s.observe(None, t) {
                    break (t, cycles);
                }
                assert!(n < 10_000);
            };
            assert_eq!(t.1, cycles, "period {period}");
            assert!((t.0 - 0.2).abs() < 1e-9, "recovered at {}", t.0);
        }
    }

    #[test]
    fn first_good_cycle_starts_and_steady_state_is_silent() {
        let mut s = Clocked::new(3);
        assert_eq!(s.health(), Health::Starting);
        assert_eq!(s.observe(None), Some(Transition::Started));
        for _ in 0..100 {
            assert_eq!(s.observe(None), None);
        }
        assert!(s.health().is_ok());
    }

    #[test]
    fn fault_is_immediate_and_logged_once() {
        let mut s = Clocked::new(3);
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
        let mut s = Clocked::new(3);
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
        let mut s = Clocked::new(2);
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
