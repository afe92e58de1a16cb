//! One calibration: recordings -> free-sway segments -> measured periods -> fit, with the
//! checks that refuse recordings that cannot determine the model.

use thiserror::Error;

use super::fit::{fit, predicted_period, Fit, FitError, PeriodPoint};
use super::period::{measure, FreeSway, PeriodOptions};
use super::segments::{free_sway_segments, SegmentRules};
use crate::model::CraneParams;
use crate::recorder::Record;

/// Fewest distinct rope lengths (more than [`LENGTH_SEPARATION`] apart).
pub const MIN_LENGTHS: usize = 3;
/// Rope lengths closer than this are one length [m].
pub const LENGTH_SEPARATION: f64 = 2.0;
/// Below this ratio of the heaviest to the lightest load, k cannot be told from the
/// encoder offset (both shift the effective length; only the stretch depends on the load)
/// and is held at the configured value.
pub const MIN_MASS_RATIO: f64 = 1.25;

/// One timed free sway.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredSegment {
    /// Which recording it came from.
    pub source: String,
    pub start: f64,
    pub end: f64,
    pub cable_length: f64,
    pub mass: f64,
    pub sway: FreeSway,
}

/// A segment that was found but could not be timed.
#[derive(Debug, Clone, PartialEq)]
pub struct RejectedSegment {
    pub source: String,
    pub start: f64,
    pub end: f64,
    pub reason: String,
}

/// The outcome of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub before: CraneParams,
    pub segments: Vec<MeasuredSegment>,
    pub rejected: Vec<RejectedSegment>,
    pub fit: Fit,
}

impl Calibration {
    /// Relative period error of the model before (offset 0) and after the fit at `seg`.
    pub fn errors(&self, seg: &MeasuredSegment) -> (f64, f64, f64, f64) {
        let before = predicted_period(&self.before, 0.0, seg.cable_length, seg.mass);
        let after = predicted_period(&self.fit.crane, self.fit.offset, seg.cable_length, seg.mass);
        let p = seg.sway.period;
        (before, (before - p) / p, after, (after - p) / p)
    }
}

/// Why the recordings cannot calibrate the crane.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CalibrationError {
    #[error("no sway sensor reading in the recordings: calibration needs a sway sensor (a sensorless crane cannot measure its own period)")]
    NoSensor,
    #[error("{found} free-sway segment(s) could be timed, at least {need} are needed. Record free sway (trolley stopped, no command, hoist still, >= 20 s, sway >= 5 mrad, best in SHADOW mode) at {MIN_LENGTHS} or more rope lengths and two loads.{details}")]
    TooFewSegments {
        found: usize,
        need: usize,
        details: String,
    },
    #[error("free sway at only {found} distinct rope length(s) ({lengths}); need {MIN_LENGTHS} at least {LENGTH_SEPARATION} m apart to separate the encoder offset from the stiffness and inertia")]
    TooFewLengths { found: usize, lengths: String },
    #[error("fit: {0}")]
    Fit(#[from] FitError),
}

/// Calibrates from `recordings` (name, records) starting from the configured crane.
pub fn calibrate(
    before: &CraneParams,
    recordings: &[(String, Vec<Record>)],
    rules: &SegmentRules,
    min_amplitude: f64,
) -> Result<Calibration, CalibrationError> {
    let any_sensor = recordings
        .iter()
        .any(|(_, rs)| rs.iter().any(|r| r.sway_measured.is_finite()));
    if !any_sensor {
        return Err(CalibrationError::NoSensor);
    }
    let mut segments = Vec::new();
    let mut rejected = Vec::new();
    for (source, records) in recordings {
        for seg in free_sway_segments(records, rules) {
            let expected = predicted_period(before, 0.0, seg.cable_length, seg.mass);
            let opts = PeriodOptions {
                expected_period: if expected.is_finite() { expected } else { 10.0 },
                min_amplitude,
                ..PeriodOptions::default()
            };
            match measure(&seg.times, &seg.angles, &opts) {
                Ok(sway) => segments.push(MeasuredSegment {
                    source: source.clone(),
                    start: seg.start,
                    end: seg.end,
                    cable_length: seg.cable_length,
                    mass: seg.mass,
                    sway,
                }),
                Err(e) => rejected.push(RejectedSegment {
                    source: source.clone(),
                    start: seg.start,
                    end: seg.end,
                    reason: e.to_string(),
                }),
            }
        }
    }
    let masses: Vec<f64> = segments.iter().map(|s| s.mass).collect();
    let (mmin, mmax) = masses
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), &m| (a.min(m), b.max(m)));
    let fit_k = mmax / mmin >= MIN_MASS_RATIO;
    let need = if fit_k { 4 } else { 3 };
    if segments.len() < need {
        let details: String = rejected
            .iter()
            .map(|r| {
                format!(
                    "\n  {} {:.1}-{:.1} s: {}",
                    r.source, r.start, r.end, r.reason
                )
            })
            .collect();
        return Err(CalibrationError::TooFewSegments {
            found: segments.len(),
            need,
            details,
        });
    }
    let mut lengths: Vec<f64> = segments.iter().map(|s| s.cable_length).collect();
    lengths.sort_by(f64::total_cmp);
    let mut distinct: Vec<f64> = Vec::new();
    for l in lengths {
        if distinct.last().is_none_or(|&d| l - d >= LENGTH_SEPARATION) {
            distinct.push(l);
        }
    }
    if distinct.len() < MIN_LENGTHS {
        return Err(CalibrationError::TooFewLengths {
            found: distinct.len(),
            lengths: distinct
                .iter()
                .map(|l| format!("{l:.1} m"))
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let points: Vec<PeriodPoint> = segments
        .iter()
        .map(|s| PeriodPoint {
            cable_length: s.cable_length,
            mass: s.mass,
            period: s.sway.period,
            period_std: s.sway.period_std,
        })
        .collect();
    let fit = fit(before, &points, fit_k)?;
    Ok(Calibration {
        before: *before,
        segments,
        rejected,
        fit,
    })
}
