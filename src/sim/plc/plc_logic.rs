//! The PLC contract as the simulated PLC implements it: which acceleration the trolley
//! drive gets on each PLC scan, the daemon's command or the PLC's own fallback demand.
//!
//! The PLC forwards the daemon's command only while ALL of these hold:
//! - the daemon heartbeat (register 106 in the default map) has changed within the
//!   watchdog time (measured on the crane clock, see [`PlcLogic::new`]);
//! - the daemon's status word (107) has ACTIVE (bit 0) set and FAULT (bit 2) clear;
//! - the PLC's own control word requests anti-sway (bit 0 set) and not shadow-only
//!   (bit 1 clear): the PLC never hands the drive to a daemon it did not ask;
//! - the command is a finite number within the drive's acceleration limit.
//!
//! Otherwise the drive follows the PLC's fallback demand: the operator's joystick demand,
//! or in positioning mode the PLC's own trapezoidal move to the target (while the joystick
//! demand register reads 0). The decision is re-taken every scan, so a daemon that dies
//! loses the drive within the watchdog plus one scan.
//!
//! The bits are the contract's ([`ControlWord`], [`StatusWord`]); nothing here keeps a
//! copy of them.
//!
//! Pure: no clocks, no I/O. Time is the crane time passed in by the caller.

use crate::plc::{ControlWord, PlcOutputs, StatusWord};

/// Why the PLC is not forwarding the daemon's command (bit field; 0 = forwarding).
pub mod fallback {
    /// No heartbeat change seen since the PLC started.
    pub const NO_HEARTBEAT: u16 = 1 << 0;
    /// The heartbeat has not changed for longer than the watchdog.
    pub const HEARTBEAT_STALE: u16 = 1 << 1;
    /// The status word does not have ACTIVE set.
    pub const NOT_ACTIVE: u16 = 1 << 2;
    /// The status word has FAULT set.
    pub const FAULT: u16 = 1 << 3;
    /// The command is NaN or infinite.
    pub const COMMAND_NOT_FINITE: u16 = 1 << 4;
    /// The command is beyond the drive's acceleration limit.
    pub const COMMAND_OUT_OF_RANGE: u16 = 1 << 5;
    /// The PLC's control word does not request anti-sway (bit 0 clear or bit 1 set).
    pub const NOT_REQUESTED: u16 = 1 << 6;
}

/// Who drives the trolley.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DriveSource {
    /// The operator's demand (bypass).
    #[default]
    Operator,
    /// The daemon's anti-sway command.
    Daemon,
}

impl DriveSource {
    /// Register value: 0 operator, 1 daemon.
    pub fn code(self) -> u16 {
        match self {
            DriveSource::Operator => 0,
            DriveSource::Daemon => 1,
        }
    }
}

/// One scan's decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub source: DriveSource,
    /// The acceleration command given to the trolley drive until the next scan [m/s^2]:
    /// the daemon's command, or the fallback demand.
    pub command: f64,
    /// [`fallback`] bits (0 when the daemon drives).
    pub reasons: u16,
}

/// The PLC's forwarding logic, with its heartbeat watchdog.
#[derive(Debug, Clone, PartialEq)]
pub struct PlcLogic {
    watchdog: f64,
    command_limit: f64,
    last_heartbeat: Option<u16>,
    last_change: Option<f64>,
    source: DriveSource,
    since: f64,
    watchdog_trips: u64,
    handovers: u64,
}

impl PlcLogic {
    /// `watchdog` [s of crane time]: the longest the daemon heartbeat may stay unchanged.
    /// (The simulator passes `watchdog_ms * speed / 1000`: the watchdog is set in wall-clock
    /// time, the daemon's own time base, and the crane clock runs `speed` times faster.)
    /// `command_limit` [m/s^2]: commands beyond +-limit are refused.
    pub fn new(watchdog: f64, command_limit: f64) -> Self {
        Self {
            watchdog,
            command_limit,
            last_heartbeat: None,
            last_change: None,
            source: DriveSource::Operator,
            since: 0.0,
            watchdog_trips: 0,
            handovers: 0,
        }
    }

    /// The watchdog time [s of crane time].
    pub fn watchdog(&self) -> f64 {
        self.watchdog
    }

    /// How often the daemon lost the drive because its heartbeat stopped.
    pub fn watchdog_trips(&self) -> u64 {
        self.watchdog_trips
    }

    /// How often the drive passed from the operator to the daemon.
    pub fn handovers(&self) -> u64 {
        self.handovers
    }

    /// Crane time of the last daemon-heartbeat change seen [s].
    pub fn last_heartbeat_change(&self) -> Option<f64> {
        self.last_change
    }

    /// Crane time of the scan at which the current source took the drive [s].
    pub fn source_since(&self) -> f64 {
        self.since
    }

    /// Who drove the trolley after the last scan.
    pub fn source(&self) -> DriveSource {
        self.source
    }

    /// One PLC scan at crane time `now` [s]: `daemon` is what the daemon last wrote,
    /// `control_word` the PLC's own request word, `fallback` the PLC's own drive demand
    /// (the operator's, or its own positioning move).
    pub fn scan(
        &mut self,
        now: f64,
        daemon: &PlcOutputs,
        control_word: ControlWord,
        fallback: f64,
    ) -> Decision {
        // The first value seen is the baseline: only a change proves the daemon is alive.
        match self.last_heartbeat {
            Some(hb) if hb != daemon.daemon_heartbeat => self.last_change = Some(now),
            _ => {}
        }
        self.last_heartbeat = Some(daemon.daemon_heartbeat);

        let mut reasons = 0;
        match self.last_change {
            None => reasons |= fallback::NO_HEARTBEAT,
            // The tolerance keeps scans on a grid from tripping a step early on rounding.
            Some(t) if now - t > self.watchdog + 1e-9 => reasons |= fallback::HEARTBEAT_STALE,
            Some(_) => {}
        }
        if !daemon.status_word.has(StatusWord::ACTIVE) {
            reasons |= fallback::NOT_ACTIVE;
        }
        if daemon.status_word.has(StatusWord::FAULT) {
            reasons |= fallback::FAULT;
        }
        if !control_word.requests_drive() {
            reasons |= fallback::NOT_REQUESTED;
        }
        let cmd = daemon.acceleration_command;
        if !cmd.is_finite() {
            reasons |= fallback::COMMAND_NOT_FINITE;
        } else if cmd.abs() > self.command_limit {
            reasons |= fallback::COMMAND_OUT_OF_RANGE;
        }

        let source = if reasons == 0 {
            DriveSource::Daemon
        } else {
            DriveSource::Operator
        };
        if self.source == DriveSource::Daemon && source == DriveSource::Operator {
            if reasons & fallback::HEARTBEAT_STALE != 0 {
                self.watchdog_trips += 1;
            }
        } else if self.source == DriveSource::Operator && source == DriveSource::Daemon {
            self.handovers += 1;
        }
        if source != self.source {
            self.since = now;
        }
        self.source = source;
        let fallback = if fallback.is_finite() { fallback } else { 0.0 };
        Decision {
            source,
            command: match source {
                DriveSource::Daemon => cmd,
                DriveSource::Operator => fallback,
            },
            reasons,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use StatusWord as W;

    const ENABLE: ControlWord = ControlWord(ControlWord::ENABLE);

    fn out(cmd: f64, hb: u16, status: u16) -> PlcOutputs {
        PlcOutputs {
            acceleration_command: cmd,
            daemon_heartbeat: hb,
            status_word: StatusWord(status),
            ..PlcOutputs::default()
        }
    }

    /// A daemon that beats every 10 ms gets the drive from its second beat on.
    #[test]
    fn live_active_daemon_drives() {
        let mut l = PlcLogic::new(0.1, 1.0);
        let d = l.scan(0.0, &out(0.3, 7, W::ACTIVE), ENABLE, -0.5);
        assert_eq!(d.source, DriveSource::Operator);
        assert_eq!(d.reasons, fallback::NO_HEARTBEAT);
        assert_eq!(d.command, -0.5);
        let d = l.scan(0.01, &out(0.3, 8, W::ACTIVE), ENABLE, -0.5);
        assert_eq!(
            (d.source, d.command, d.reasons),
            (DriveSource::Daemon, 0.3, 0)
        );
        assert_eq!(l.handovers(), 1);
    }

    /// Heartbeat stops at t = 0.05: the daemon keeps the drive for the watchdog (0.1 s)
    /// and loses it on the first scan after that.
    #[test]
    fn stopped_heartbeat_hands_back_after_the_watchdog() {
        let mut l = PlcLogic::new(0.1, 1.0);
        let mut hb = 0u16;
        let mut lost_at = None;
        for k in 0..40 {
            let t = f64::from(k) * 0.01;
            if t < 0.05 {
                hb = hb.wrapping_add(1);
            }
            let d = l.scan(t, &out(0.2, hb, W::ACTIVE), ENABLE, 0.0);
            if t > 0.005 && t < 0.15 {
                assert_eq!(d.source, DriveSource::Daemon, "t = {t}");
            }
            if d.source == DriveSource::Operator && t > 0.005 && lost_at.is_none() {
                lost_at = Some(t);
                assert_eq!(d.reasons, fallback::HEARTBEAT_STALE);
                assert_eq!(d.command, 0.0);
            }
        }
        // Last change at 0.04; stale once now - 0.04 > 0.1, i.e. at the 0.15 scan.
        let lost = lost_at.unwrap();
        assert!((lost - 0.15).abs() < 1e-9, "{lost}");
        assert_eq!(l.watchdog_trips(), 1);
        assert!((l.source_since() - 0.15).abs() < 1e-9);
        assert_eq!(l.last_heartbeat_change(), Some(0.04));
        // A new beat takes the drive back.
        let d = l.scan(0.41, &out(0.2, hb.wrapping_add(1), W::ACTIVE), ENABLE, 0.0);
        assert_eq!(d.source, DriveSource::Daemon);
        assert_eq!(l.handovers(), 2);
    }

    #[test]
    fn heartbeat_wraps_around() {
        let mut l = PlcLogic::new(0.1, 1.0);
        l.scan(0.0, &out(0.1, u16::MAX, W::ACTIVE), ENABLE, 0.0);
        let d = l.scan(0.01, &out(0.1, 0, W::ACTIVE), ENABLE, 0.0);
        assert_eq!(d.source, DriveSource::Daemon);
    }

    #[test]
    fn status_control_word_and_bad_commands_refuse() {
        const E: u16 = ControlWord::ENABLE;
        let cases: [(f64, u16, u16, u16); 8] = [
            (0.2, 0, E, fallback::NOT_ACTIVE),
            (0.2, W::SHADOW, E, fallback::NOT_ACTIVE),
            (0.2, W::ACTIVE | W::FAULT, E, fallback::FAULT),
            (0.2, W::ACTIVE, 0, fallback::NOT_REQUESTED),
            (
                0.2,
                W::ACTIVE,
                E | ControlWord::SHADOW,
                fallback::NOT_REQUESTED,
            ),
            (f64::NAN, W::ACTIVE, E, fallback::COMMAND_NOT_FINITE),
            (f64::INFINITY, W::ACTIVE, E, fallback::COMMAND_NOT_FINITE),
            (1.5, W::ACTIVE, E, fallback::COMMAND_OUT_OF_RANGE),
        ];
        for (cmd, status, cw, reason) in cases {
            let cw = ControlWord(cw);
            let mut l = PlcLogic::new(0.1, 1.0);
            l.scan(0.0, &out(cmd, 1, status), cw, 0.25);
            let d = l.scan(0.01, &out(cmd, 2, status), cw, 0.25);
            assert_eq!(d.source, DriveSource::Operator, "{cmd} {status} {cw:?}");
            assert_eq!(d.reasons, reason, "{cmd} {status} {cw:?}");
            assert_eq!(d.command, 0.25);
        }
        // Exactly at the limit is accepted.
        let mut l = PlcLogic::new(0.1, 1.0);
        l.scan(0.0, &out(-1.0, 1, W::ACTIVE), ENABLE, 0.0);
        assert_eq!(
            l.scan(0.01, &out(-1.0, 2, W::ACTIVE), ENABLE, 0.0).command,
            -1.0
        );
    }

    /// Positioning mode: the daemon is not ACTIVE, so the drive gets the PLC's own move
    /// (the fallback), not the joystick register (0 in positioning mode).
    #[test]
    fn positioning_without_the_daemon_drives_the_plc_move() {
        let mut l = PlcLogic::new(0.1, 1.0);
        let cw = ControlWord(ControlWord::ENABLE | ControlWord::POSITIONING);
        l.scan(0.0, &out(0.4, 1, 0), cw, 0.15);
        let d = l.scan(0.01, &out(0.4, 2, 0), cw, 0.15);
        assert_eq!((d.source, d.command), (DriveSource::Operator, 0.15));
        let d = l.scan(0.02, &out(0.4, 3, W::ACTIVE), cw, 0.15);
        assert_eq!((d.source, d.command), (DriveSource::Daemon, 0.4));
    }

    #[test]
    fn non_finite_operator_demand_becomes_zero() {
        let mut l = PlcLogic::new(0.1, 1.0);
        let d = l.scan(0.0, &out(0.0, 0, 0), ENABLE, f64::NAN);
        assert_eq!(d.command, 0.0);
    }
}
