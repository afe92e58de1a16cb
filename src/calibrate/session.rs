//! One calibration: recordings -> free-sway segments -> measured periods -> fit, with the
//! checks that refuse recordings that cannot determine the model, and the significance
//! test that keeps the configured value of every parameter the recordings do not show to
//! be different.

use thiserror::Error;

use super::fit::{
    fit, predicted_period, predicted_rotation_period, predicted_rotation_with_std, Fit, FitError,
    Free, PeriodPoint, ROTATION_MODEL_ERROR,
};
use super::period::{measure, FreeSway, PeriodOptions};
use super::reference::{factors, Factors};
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
/// A change is significant when it exceeds this many of its standard errors.
pub const SIGNIFICANCE: f64 = 2.0;
/// A parameter whose standard error exceeds this fraction of its value (k, rg) or
/// [`MAX_OFFSET_STD`] (offset) is not determined by the recordings.
pub const MAX_RELATIVE_STD: f64 = 0.25;
pub const MAX_OFFSET_STD: f64 = 0.25;
/// Largest sway amplitude [rad] at which a segment's rotation line is used: a larger swing
/// modulates the rope tensions, and with them the rotation mode, at twice the sway
/// frequency, and the strongest line in the band can then be a combination tone rather
/// than the mode (measured: up to 12 % off at 0.14 rad, docs/commissioning.md).
pub const MAX_ROTATION_SWAY: f64 = 0.05;
/// A rotation line further than this many standard errors from what the other
/// measurements predict is dropped.
pub const ROTATION_OUTLIER: f64 = 4.0;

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
    /// Nonlinear / linear period factors at the segment's amplitude, for the configured
    /// crane and for the crane the final fit was referenced to.
    pub factors_before: Factors,
    pub factors: Factors,
    /// The rotation line was dropped: this many standard errors from what the other
    /// measurements predict.
    pub rotation_rejected: Option<f64>,
}

/// A segment that was found but could not be timed.
#[derive(Debug, Clone, PartialEq)]
pub struct RejectedSegment {
    pub source: String,
    pub start: f64,
    pub end: f64,
    pub cable_length: f64,
    pub mass: f64,
    pub reason: String,
}

/// What the calibration concluded about one parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Changed by `z` standard errors (|z| >= [`SIGNIFICANCE`]): written.
    Changed { z: f64 },
    /// Fitted, but within [`SIGNIFICANCE`] standard errors of the configured value: the
    /// configured value is kept.
    NotSignificant { value: f64, std: f64, z: f64 },
    /// The recordings do not determine it (its standard error is too large): kept.
    NotDetermined { value: f64, std: f64 },
    /// Not fitted at all (k with loads too alike): kept.
    NotFitted,
}

impl Verdict {
    pub fn changed(&self) -> bool {
        matches!(self, Verdict::Changed { .. })
    }
}

/// The outcome of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub before: CraneParams,
    pub segments: Vec<MeasuredSegment>,
    pub rejected: Vec<RejectedSegment>,
    /// Every fittable parameter free.
    pub full: Fit,
    /// The final fit: the parameters not significantly changed held at the configured
    /// value (what is written).
    pub fit: Fit,
    /// k, gyration radius, encoder offset.
    pub verdicts: [Verdict; 3],
}

impl Calibration {
    /// Relative period error of the model before (offset 0) and after the fit at `seg`.
    pub fn errors(&self, seg: &MeasuredSegment) -> (f64, f64, f64, f64) {
        let before = predicted_period(&self.before, 0.0, seg.cable_length, seg.mass)
            * seg.factors_before.sway;
        let after = predicted_period(&self.fit.crane, self.fit.offset, seg.cable_length, seg.mass)
            * seg.factors.sway;
        let p = seg.sway.period;
        (before, (before - p) / p, after, (after - p) / p)
    }

    /// Nothing changed significantly: nothing to write.
    pub fn no_significant_change(&self) -> bool {
        !self.verdicts.iter().any(Verdict::changed)
    }

    /// The table of every free-sway segment found: what it gave, or why it was dropped.
    pub fn table(&self) -> String {
        table(&self.segments, &self.rejected, Some(self))
    }
}

/// The segment table: one line per free-sway segment found (used or not).
pub fn table(
    segments: &[MeasuredSegment],
    rejected: &[RejectedSegment],
    cal: Option<&Calibration>,
) -> String {
    let mut s = String::from(
        "segment                              L_enc [m] mass [t]  amp [mrad]  T_sway [s]         T_rot [s]          T_before   err       T_after    err       used\n",
    );
    for seg in segments {
        let name = format!("{} {:.0}-{:.0} s", short(&seg.source), seg.start, seg.end);
        let rot = match seg.sway.rotation {
            Some(r) if !rotation_usable(seg) => format!(
                "{:>7.4} not used (sway above {:.0} mrad)",
                r.period,
                MAX_ROTATION_SWAY * 1e3
            ),
            Some(r) if seg.rotation_rejected.is_some() => format!(
                "{:>7.4} dropped ({:+.1} sigma off the rest)",
                r.period,
                seg.rotation_rejected.unwrap_or(f64::NAN)
            ),
            Some(r) => {
                let model = cal.map_or(String::new(), |c| {
                    let b = predicted_rotation_period(&c.before, 0.0, seg.cable_length, seg.mass)
                        * seg.factors_before.rotation;
                    let a = predicted_rotation_period(
                        &c.fit.crane,
                        c.fit.offset,
                        seg.cable_length,
                        seg.mass,
                    ) * seg.factors.rotation;
                    format!(
                        " model {:+.2} % before, {:+.2} % after",
                        (b / r.period - 1.0) * 100.0,
                        (a / r.period - 1.0) * 100.0
                    )
                });
                format!(
                    "{:>7.4} +- {:.4} ({:.2} mrad, x{:.0}{model})",
                    r.period,
                    r.period_std,
                    r.amplitude * 1e3,
                    r.prominence
                )
            }
            None => format!("{:<17}", "not seen"),
        };
        let (before, after) = match cal {
            Some(c) => {
                let (b, eb, a, ea) = c.errors(seg);
                (
                    format!("{b:>8.4}  {:>+7.3} %", eb * 100.0),
                    format!("{a:>8.4}  {:>+7.3} %", ea * 100.0),
                )
            }
            None => (format!("{:>18}", "-"), format!("{:>18}", "-")),
        };
        s.push_str(&format!(
            "{name:<36} {:>9.3} {:>8.2}  {:>10.1}  {:>7.4} +- {:.4}  {rot}  {before}  {after}  yes\n",
            seg.cable_length,
            seg.mass / 1000.0,
            seg.sway.mean_square_amplitude.max(0.0).sqrt() * 1e3,
            seg.sway.period,
            seg.sway.period_std,
        ));
    }
    for r in rejected {
        let name = format!("{} {:.0}-{:.0} s", short(&r.source), r.start, r.end);
        s.push_str(&format!(
            "{name:<36} {:>9.3} {:>8.2}  dropped: {}\n",
            r.cable_length,
            r.mass / 1000.0,
            r.reason
        ));
    }
    s
}

fn short(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}

/// Why the recordings cannot calibrate the crane.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CalibrationError {
    #[error("no sway sensor reading in the recordings: calibration needs a sway sensor (a sensorless crane cannot measure its own period)")]
    NoSensor,
    #[error("{found} free-sway segment(s) could be timed, at least {need} are needed. Record free sway (trolley stopped, no command, hoist still, load unchanged, >= 20 s, sway >= 5 mrad, best in SHADOW mode) at {MIN_LENGTHS} or more rope lengths and two loads.\n{table}")]
    TooFewSegments {
        found: usize,
        need: usize,
        table: String,
    },
    #[error("free sway at only {found} distinct rope length(s) ({lengths}); need {MIN_LENGTHS} at least {LENGTH_SEPARATION} m apart to separate the encoder offset from the stiffness and inertia.\n{table}")]
    TooFewLengths {
        found: usize,
        lengths: String,
        table: String,
    },
    #[error("fit: {source}\n{table}")]
    Fit { source: FitError, table: String },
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
            let rotation = predicted_rotation_period(before, 0.0, seg.cable_length, seg.mass);
            let opts = PeriodOptions {
                expected_period: if expected.is_finite() { expected } else { 10.0 },
                min_amplitude,
                expected_rotation_period: rotation,
                ..PeriodOptions::default()
            };
            let timed = measure(&seg.times, &seg.angles, &opts).map_err(|e| e.to_string());
            let with_factors = timed.and_then(|sway| {
                factors(
                    before,
                    0.0,
                    seg.cable_length,
                    seg.mass,
                    sway.mean_square_amplitude.max(0.0).sqrt(),
                    seg.end - seg.start,
                )
                .map(|f| (sway, f))
                .ok_or_else(|| {
                    "the nonlinear model cannot be run at this rope length and load with the configured [crane]".to_string()
                })
            });
            match with_factors {
                Ok((sway, f)) => segments.push(MeasuredSegment {
                    source: source.clone(),
                    start: seg.start,
                    end: seg.end,
                    cable_length: seg.cable_length,
                    mass: seg.mass,
                    sway,
                    factors_before: f,
                    factors: f,
                    rotation_rejected: None,
                }),
                Err(e) => rejected.push(RejectedSegment {
                    source: source.clone(),
                    start: seg.start,
                    end: seg.end,
                    cable_length: seg.cable_length,
                    mass: seg.mass,
                    reason: e,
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
        return Err(CalibrationError::TooFewSegments {
            found: segments.len(),
            need,
            table: table(&segments, &rejected, None),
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
            table: table(&segments, &rejected, None),
        });
    }
    let fail = |source: FitError, segments: &[MeasuredSegment]| CalibrationError::Fit {
        source,
        table: table(segments, &rejected, None),
    };
    let mut free = Free {
        k: fit_k,
        gyration_radius: true,
        offset: true,
    };
    // First with the nonlinear factors of the configured crane, then with those of the
    // fitted one.
    reject_rotation_outliers(before, &mut segments, free);
    let first = match fit(before, &points_of(&segments), free) {
        Err(FitError::Singular { .. }) if free.gyration_radius => fit(
            before,
            &points_of(&segments),
            Free {
                gyration_radius: false,
                ..free
            },
        ),
        other => other,
    }
    .map_err(|e| fail(e, &segments))?;
    for seg in &mut segments {
        if let Some(f) = factors(
            &first.crane,
            first.offset,
            seg.cable_length,
            seg.mass,
            seg.sway.mean_square_amplitude.max(0.0).sqrt(),
            seg.end - seg.start,
        ) {
            seg.factors = f;
        }
    }
    reject_rotation_outliers(before, &mut segments, free);
    let points = points_of(&segments);
    let mut rg_undetermined = false;
    let full = match fit(before, &points, free) {
        // Without a usable rotation line the sway periods may leave the inertia entirely
        // free (the fit runs to where the period no longer depends on it): not determined,
        // held at the configured value, the rest fitted.
        Err(FitError::Singular { .. }) if free.gyration_radius => {
            free.gyration_radius = false;
            rg_undetermined = true;
            fit(before, &points, free).map_err(|e| fail(e, &segments))?
        }
        other => other.map_err(|e| fail(e, &segments))?,
    };
    let mut verdicts = [
        if fit_k {
            Verdict::Changed { z: f64::NAN }
        } else {
            Verdict::NotFitted
        },
        Verdict::Changed { z: f64::NAN },
        Verdict::Changed { z: f64::NAN },
    ];
    if rg_undetermined {
        verdicts[1] = Verdict::NotDetermined {
            value: before.gyration_radius,
            std: f64::INFINITY,
        };
    }
    let mut current = full;
    // Hold, one at a time, the weakest parameter not shown to differ from its configured
    // value, and refit the rest: undetermined ones first (largest relative error), then
    // the least significant.
    loop {
        let candidates = judge(before, &current);
        let worst = candidates
            .iter()
            .enumerate()
            .filter(|(_, v)| matches!(v, Some(v) if !v.changed()))
            .max_by(|a, b| rank(a.1).total_cmp(&rank(b.1)));
        let Some((i, Some(v))) = worst else {
            for (i, v) in candidates.iter().enumerate() {
                if let Some(v) = v {
                    verdicts[i] = *v;
                }
            }
            break;
        };
        verdicts[i] = *v;
        match i {
            0 => free.k = false,
            1 => free.gyration_radius = false,
            _ => free.offset = false,
        }
        current = fit(before, &points, free).map_err(|e| fail(e, &segments))?;
    }
    Ok(Calibration {
        before: *before,
        segments,
        rejected,
        full,
        fit: current,
        verdicts,
    })
}

/// A rotation line that the other measurements contradict is not the rotation mode (a
/// combination tone of the sway and the rotation, or noise): left out one at a time, the
/// one furthest from what the rest predict is dropped while that exceeds
/// ROTATION_OUTLIER standard errors (its own and the prediction's).
fn reject_rotation_outliers(before: &CraneParams, segments: &mut [MeasuredSegment], free: Free) {
    loop {
        let points = points_of(segments);
        let mut worst: Option<(usize, f64)> = None;
        for (i, p) in points.iter().enumerate() {
            if !p.rotation_period.is_finite() {
                continue;
            }
            let mut rest = points.clone();
            rest[i].rotation_period = f64::NAN;
            let Ok(f) = fit(before, &rest, free) else {
                continue;
            };
            let (pred, pred_std) = predicted_rotation_with_std(before, &f, p);
            let own = (p.rotation_period_std.max(0.0).powi(2)
                + (ROTATION_MODEL_ERROR * p.rotation_period).powi(2))
            .sqrt();
            let z = (pred - p.rotation_period) / (own * own + pred_std * pred_std).sqrt();
            if z.is_finite() && worst.is_none_or(|(_, w)| z.abs() > w.abs()) {
                worst = Some((i, z));
            }
        }
        match worst {
            Some((i, z)) if z.abs() > ROTATION_OUTLIER => {
                segments[i].rotation_rejected = Some(z);
            }
            _ => break,
        }
    }
}

/// Whether `s`'s sway is small enough for its rotation line to be the mode.
fn rotation_usable(s: &MeasuredSegment) -> bool {
    s.sway.mean_square_amplitude.max(0.0).sqrt() <= MAX_ROTATION_SWAY
}

/// The fit's points: each segment's sway period and, where seen and modelled, its
/// rotation period, with the nonlinear factors of `seg.factors`.
fn points_of(segments: &[MeasuredSegment]) -> Vec<PeriodPoint> {
    segments
        .iter()
        .map(|s| {
            let rotation = s.sway.rotation.filter(|_| {
                s.factors.rotation.is_finite()
                    && s.rotation_rejected.is_none()
                    && rotation_usable(s)
            });
            PeriodPoint {
                cable_length: s.cable_length,
                mass: s.mass,
                period: s.sway.period,
                period_std: s.sway.period_std,
                sway_factor: s.factors.sway,
                rotation_factor: s.factors.rotation,
                rotation_period: rotation.map_or(f64::NAN, |r| r.period),
                rotation_period_std: rotation.map_or(f64::NAN, |r| r.period_std),
            }
        })
        .collect()
}

/// Holding order: not determined first (by relative error), then the least significant.
fn rank(v: &Option<Verdict>) -> f64 {
    match v {
        Some(Verdict::NotDetermined { value, std }) => 1e6 + (std / value.abs().max(1e-9)).min(1e6),
        Some(Verdict::NotSignificant { z, .. }) => SIGNIFICANCE - z.abs(),
        _ => f64::NEG_INFINITY,
    }
}

/// `std` is NaN or above `limit`.
fn not_within(std: f64, limit: f64) -> bool {
    std.is_nan() || std > limit
}

/// The verdict on each free parameter of `f` (None: held).
fn judge(before: &CraneParams, f: &Fit) -> [Option<Verdict>; 3] {
    let one = |free: bool, value: f64, configured: f64, std: f64, undetermined: bool| {
        free.then(|| {
            let z = (value - configured) / std;
            if undetermined || !std.is_finite() {
                Verdict::NotDetermined { value, std }
            } else if z.is_nan() || z.abs() < SIGNIFICANCE {
                Verdict::NotSignificant { value, std, z }
            } else {
                Verdict::Changed { z }
            }
        })
    };
    [
        one(
            f.free.k,
            f.crane.k,
            before.k,
            f.k_std,
            not_within(f.k_std, MAX_RELATIVE_STD * f.crane.k),
        ),
        one(
            f.free.gyration_radius,
            f.crane.gyration_radius,
            before.gyration_radius,
            f.gyration_radius_std,
            not_within(
                f.gyration_radius_std,
                MAX_RELATIVE_STD * f.crane.gyration_radius,
            ),
        ),
        one(
            f.free.offset,
            f.offset,
            0.0,
            f.offset_std,
            not_within(f.offset_std, MAX_OFFSET_STD),
        ),
    ]
}
