//! The rows of a recording that calibration may use: those the daemon's input validator
//! would have accepted (the one range table, `plc::plausible::PhysicalLimits::plausible`,
//! the same rules, not a copy). A row with an impossible value (a 1e298 rad sway, a negative cable length)
//! is dropped and counted, never fitted. A missing value (NaN: the cycle had no read, or
//! no sensor) is not a violation; such a row simply is not free sway.

use crate::plc::{PhysicalLimits, Signal};
use crate::recorder::Record;

/// The recorded values the validator judges, with the signal whose rule applies.
const JUDGED: [Signal; 6] = [
    Signal::TrolleyPosition,
    Signal::TrolleyVelocity,
    Signal::CableLength,
    Signal::Mass,
    Signal::SwayAngle,
    Signal::OperatorAcceleration,
];

fn judged(r: &Record) -> [(Signal, f64); 6] {
    [
        (Signal::TrolleyPosition, r.trolley_position),
        (Signal::TrolleyVelocity, r.trolley_velocity),
        (Signal::CableLength, r.cable_length),
        (Signal::Mass, r.mass),
        (Signal::SwayAngle, r.sway_measured),
        (Signal::OperatorAcceleration, r.operator_acceleration),
    ]
}

/// Why a row was dropped: the first value outside its rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropReason {
    /// A signal's value is outside the validator's rule for it.
    Signal(Signal),
    /// The row's time is not a finite number.
    Time,
}

impl DropReason {
    /// The recording column (settings name of the signal, or `time`).
    pub fn name(self) -> &'static str {
        match self {
            DropReason::Signal(s) => s.name(),
            DropReason::Time => "time",
        }
    }
}

/// Rows dropped from one recording, by the first value that failed its rule.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Dropped {
    /// Rows kept.
    pub kept: usize,
    /// (reason, rows dropped for it), in column order, only reasons with drops.
    pub by_signal: Vec<(DropReason, usize)>,
}

impl Dropped {
    /// Rows dropped in all.
    pub fn total(&self) -> usize {
        self.by_signal.iter().map(|(_, n)| n).sum()
    }
}

/// The first judged value of `r` outside the validator's rules (NaN = no value, allowed).
pub fn implausible(limits: &PhysicalLimits, r: &Record) -> Option<DropReason> {
    if !r.time.is_finite() {
        return Some(DropReason::Time);
    }
    judged(r)
        .into_iter()
        .find(|&(s, v)| !v.is_nan() && !limits.plausible(s, v))
        .map(|(s, _)| DropReason::Signal(s))
}

/// Removes the implausible rows of `records` (in place, order kept) and counts them.
pub fn drop_implausible(limits: &PhysicalLimits, records: &mut Vec<Record>) -> Dropped {
    let mut by_signal: Vec<(DropReason, usize)> = Vec::new();
    records.retain(|r| match implausible(limits, r) {
        None => true,
        Some(s) => {
            match by_signal.iter_mut().find(|(t, _)| *t == s) {
                Some((_, n)) => *n += 1,
                None => by_signal.push((s, 1)),
            }
            false
        }
    });
    by_signal.sort_by_key(|(r, _)| match r {
        DropReason::Signal(s) => JUDGED.iter().position(|j| j == s).unwrap_or(JUDGED.len()),
        DropReason::Time => JUDGED.len() + 1,
    });
    Dropped {
        kept: records.len(),
        by_signal,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::Settings;

    fn row(sway: f64) -> Record {
        Record {
            time: 1.0,
            trolley_position: 10.0,
            trolley_velocity: 0.0,
            cable_length: 25.0,
            mass: 30_000.0,
            sway_measured: sway,
            operator_acceleration: 0.0,
            command: 0.0,
            ..Record::default()
        }
    }

    #[test]
    fn rows_outside_the_validators_rules_are_dropped_and_counted() {
        let limits = PhysicalLimits::for_settings(&Settings::default());
        let mut rows = vec![
            row(0.01),
            row(1e298),
            row(f64::NAN), // no sensor value: kept
            row(f64::INFINITY),
            Record {
                cable_length: -3.0,
                ..row(0.01)
            },
            Record {
                mass: 1e38,
                ..row(0.01)
            },
            Record {
                time: f64::NAN,
                ..row(0.01)
            },
        ];
        let d = drop_implausible(&limits, &mut rows);
        assert_eq!(d.kept, 2);
        assert_eq!(d.total(), 5);
        assert_eq!(
            d.by_signal,
            vec![
                (DropReason::Signal(Signal::CableLength), 1),
                (DropReason::Signal(Signal::Mass), 1),
                (DropReason::Signal(Signal::SwayAngle), 2),
                (DropReason::Time, 1)
            ]
        );
        assert!(rows
            .iter()
            .all(|r| r.sway_measured.is_nan() || r.sway_measured == 0.01));
    }
}
