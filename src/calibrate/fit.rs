//! Least-squares fit of the crane's rope stiffness k, payload radius of gyration (J = m
//! rg^2) and rope-length encoder offset to measured free sways, against the two modes of
//! the (phi, theta) block of Eq. 44 on the statically stretched ropes (docs/model.md): the
//! sway (its smaller root, Eq. 47) and, where the sensor shows it, the payload's rotation
//! (its larger root).
//!
//! Why both: over a commissioning's rope lengths and loads k, rg and the offset move the
//! sway period in nearly the same way (k and rg both through the rope-elasticity terms, the
//! offset through the length), so the sway periods alone leave one direction of the three
//! undetermined. The rotation mode's frequency depends on J directly (its inertia is
//! m R^2 + J) and hardly on the length, which separates J from the other two.
//!
//! A large swing swings slower, and stretched Eq. 47 is itself a little short of the
//! nonlinear model: each point carries factors `T_nonlinear / T_linear` for both modes at
//! its amplitude ([`super::reference`]), and the model periods are the linear ones times
//! those.
//!
//! Unknowns `x = [ln k, ln rg, delta]` (logs keep k and rg positive and the steps
//! scale-free; delta [m] is what the encoder reads above the true unstretched length, so
//! the model sees `lo = reading - delta`); any of them may be held at the configured value.
//! Residuals are period errors in units of each period's standard error, itself the timing
//! error and the model's own error ([`SWAY_MODEL_ERROR`], [`ROTATION_MODEL_ERROR`]) in
//! quadrature. Levenberg-Marquardt with a central-difference Jacobian; uncertainties
//! `(J^T J)^-1`, scaled by chi^2 / dof when the residuals are larger than their standard
//! errors say (never scaled down).

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::model::{rotation_omega_sq, CraneParams, FrequencyModel};

/// Relative error of the sway model (linear period times the nonlinear model's factor)
/// against a crane, as one standard error per point: what the factor does not capture (a
/// damped swing's changing amplitude, the factor's dependence on k and J).
pub const SWAY_MODEL_ERROR: f64 = 2e-4;
/// The same for the rotation mode.
pub const ROTATION_MODEL_ERROR: f64 = 1e-3;

/// One measured operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodPoint {
    /// Cable length as the encoder reads it [m].
    pub cable_length: f64,
    /// Suspended mass [kg].
    pub mass: f64,
    /// Measured free-sway period [s].
    pub period: f64,
    /// Its standard error from the timing [s] (NaN: the model's error only).
    pub period_std: f64,
    /// Nonlinear / linear period of the sway at this point's amplitude (1: linear).
    pub sway_factor: f64,
    /// The same for the rotation mode.
    pub rotation_factor: f64,
    /// Measured rotation-mode period [s] (NaN: not seen) and its timing standard error.
    pub rotation_period: f64,
    pub rotation_period_std: f64,
}

impl PeriodPoint {
    /// A small-swing sway period alone (no amplitude, no rotation mode).
    pub fn sway(cable_length: f64, mass: f64, period: f64, period_std: f64) -> Self {
        Self {
            cable_length,
            mass,
            period,
            period_std,
            sway_factor: 1.0,
            rotation_factor: 1.0,
            rotation_period: f64::NAN,
            rotation_period_std: f64::NAN,
        }
    }

    fn has_rotation(&self) -> bool {
        self.rotation_period.is_finite() && self.rotation_period > 0.0
    }
}

/// Which unknowns are fitted (the others held at the configured value, offset 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Free {
    pub k: bool,
    pub gyration_radius: bool,
    pub offset: bool,
}

impl Free {
    pub const ALL: Free = Free {
        k: true,
        gyration_radius: true,
        offset: true,
    };

    fn mask(&self) -> [bool; 3] {
        [self.k, self.gyration_radius, self.offset]
    }

    pub fn count(&self) -> usize {
        self.mask().iter().filter(|b| **b).count()
    }
}

/// The fitted crane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// The crane with the fitted k and rg (the rest as given).
    pub crane: CraneParams,
    /// Fitted encoder offset [m] (reading - true length).
    pub offset: f64,
    /// One-sigma uncertainties of k [N/m], rg [m], offset [m] (NaN when held).
    pub k_std: f64,
    pub gyration_radius_std: f64,
    pub offset_std: f64,
    /// What was fitted.
    pub free: Free,
    /// Singular values of the weighted Jacobian in the unknowns [ln k, ln rg, delta / 1 m]
    /// (largest first, of the free unknowns only): a small one is a direction the
    /// recordings do not determine.
    pub singular_values: [f64; 3],
    /// chi^2 / dof of the residuals in their standard errors (NaN with no dof).
    pub reduced_chi2: f64,
    /// RMS relative sway-period error after the fit.
    pub rms_error: f64,
    /// Rotation-mode periods used.
    pub rotation_points: usize,
    /// Covariance of the unknowns [ln k, ln rg, delta] (zero rows and columns for held).
    pub covariance: [[f64; 3]; 3],
    pub iterations: usize,
}

/// The fit could not be done.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    #[error("{got} usable measurements; the fit needs at least {need}")]
    TooFewPoints { got: usize, need: usize },
    #[error("the model cannot be evaluated at the starting parameters (rope {cable_length} m, {mass} kg): check [crane] and the recordings")]
    BadStart { cable_length: f64, mass: f64 },
    #[error("the recordings do not determine {direction} (singular values of the weighted Jacobian {singular}): {advice}")]
    Singular {
        direction: String,
        singular: String,
        advice: String,
    },
}

fn unpack(x: &[f64; 3]) -> (f64, f64, f64) {
    (x[0].exp(), x[1].exp(), x[2])
}

fn crane_at(base: &CraneParams, x: &[f64; 3]) -> CraneParams {
    let (k, rg, _) = unpack(x);
    CraneParams {
        k,
        gyration_radius: rg,
        ..*base
    }
}

/// The small-swing sway period [s] `crane` predicts at an encoder reading `cable_length`
/// with the encoder offset `offset`.
pub fn predicted_period(crane: &CraneParams, offset: f64, cable_length: f64, mass: f64) -> f64 {
    let w2 = FrequencyModel::Elastic.omega_sq(crane, cable_length - offset, mass);
    2.0 * std::f64::consts::PI / w2.sqrt()
}

/// The rotation-mode period [s] `crane` predicts (larger root of the (phi, theta) block).
pub fn predicted_rotation_period(
    crane: &CraneParams,
    offset: f64,
    cable_length: f64,
    mass: f64,
) -> f64 {
    2.0 * std::f64::consts::PI / rotation_omega_sq(crane, cable_length - offset, mass).sqrt()
}

fn sigma(period: f64, timing: f64, model: f64) -> f64 {
    let t = if timing.is_finite() && timing > 0.0 {
        timing
    } else {
        0.0
    };
    (t * t + (model * period).powi(2)).sqrt()
}

/// Residuals (model - measured) / standard error: the sway periods, then the rotation
/// periods of the points that have one.
fn residuals(base: &CraneParams, x: &[f64; 3], pts: &[PeriodPoint]) -> DVector<f64> {
    let crane = crane_at(base, x);
    let mut out: Vec<f64> = pts
        .iter()
        .map(|p| {
            let model = predicted_period(&crane, x[2], p.cable_length, p.mass) * p.sway_factor;
            (model - p.period) / sigma(p.period, p.period_std, SWAY_MODEL_ERROR)
        })
        .collect();
    out.extend(pts.iter().filter(|p| p.has_rotation()).map(|p| {
        let model =
            predicted_rotation_period(&crane, x[2], p.cable_length, p.mass) * p.rotation_factor;
        (model - p.rotation_period)
            / sigma(
                p.rotation_period,
                p.rotation_period_std,
                ROTATION_MODEL_ERROR,
            )
    }));
    DVector::from_vec(out)
}

/// Jacobian of the residuals in the free unknowns (columns in the order of `free`).
fn jacobian(base: &CraneParams, x: &[f64; 3], free: &[usize], pts: &[PeriodPoint]) -> DMatrix<f64> {
    let rows = residuals(base, x, pts).len();
    let mut jac = DMatrix::zeros(rows, free.len());
    for (col, &j) in free.iter().enumerate() {
        let h = 1e-6 * x[j].abs().max(1e-3);
        let mut xp = *x;
        let mut xm = *x;
        xp[j] += h;
        xm[j] -= h;
        let rp = residuals(base, &xp, pts);
        let rm = residuals(base, &xm, pts);
        jac.set_column(col, &((rp - rm) / (2.0 * h)));
    }
    jac
}

const NAMES: [&str; 3] = ["k", "the gyration radius", "the encoder offset"];

/// Fits the `free` unknowns, starting from `start` and offset 0.
pub fn fit(start: &CraneParams, points: &[PeriodPoint], free: Free) -> Result<Fit, FitError> {
    let idx: Vec<usize> = free
        .mask()
        .iter()
        .enumerate()
        .filter_map(|(i, f)| f.then_some(i))
        .collect();
    let unknowns = idx.len();
    let rotation_points = points.iter().filter(|p| p.has_rotation()).count();
    let observations = points.len() + rotation_points;
    let need = unknowns + 1;
    if observations < need {
        return Err(FitError::TooFewPoints {
            got: observations,
            need,
        });
    }
    let mut x = [start.k.ln(), start.gyration_radius.ln(), 0.0];
    let mut r = residuals(start, &x, points);
    if let Some((i, _)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        let p = points
            .get(i)
            .or_else(|| {
                points
                    .iter()
                    .filter(|p| p.has_rotation())
                    .nth(i - points.len())
            })
            .copied()
            .unwrap_or(PeriodPoint::sway(f64::NAN, f64::NAN, f64::NAN, f64::NAN));
        return Err(FitError::BadStart {
            cable_length: p.cable_length,
            mass: p.mass,
        });
    }
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    if unknowns > 0 {
        for it in 0..200 {
            iterations = it + 1;
            let jac = jacobian(start, &x, &idx, points);
            let a = jac.transpose() * &jac;
            let g = jac.transpose() * &r;
            let mut improved = false;
            let mut step_norm = 0.0;
            while lambda < 1e12 {
                let mut damped = a.clone();
                for d in 0..unknowns {
                    damped[(d, d)] += lambda * a[(d, d)].max(1e-12);
                }
                let Some(chol) = damped.cholesky() else {
                    lambda *= 10.0;
                    continue;
                };
                let dx = chol.solve(&(-&g));
                let mut trial = x;
                for (c, &j) in idx.iter().enumerate() {
                    trial[j] += dx[c];
                }
                let rt = residuals(start, &trial, points);
                let ct = rt.norm_squared();
                if ct.is_finite() && ct < cost {
                    step_norm = dx.norm();
                    x = trial;
                    r = rt;
                    cost = ct;
                    lambda = (lambda / 10.0).max(1e-12);
                    improved = true;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved || step_norm < 1e-12 {
                break;
            }
        }
    }
    let dof = observations as f64 - unknowns as f64;
    let reduced_chi2 = if dof > 0.0 { cost / dof } else { f64::NAN };
    let scale = if reduced_chi2.is_finite() {
        reduced_chi2.max(1.0)
    } else {
        1.0
    };
    let mut singular_values = [f64::NAN; 3];
    let mut std = [f64::NAN; 3];
    let mut covariance = [[0.0; 3]; 3];
    if unknowns > 0 {
        let jac = jacobian(start, &x, &idx, points);
        let svd = jac.clone().svd(false, true);
        let mut sv: Vec<(f64, usize)> = svd
            .singular_values
            .iter()
            .copied()
            .enumerate()
            .map(|(i, s)| (s, i))
            .collect();
        sv.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (slot, (s, _)) in singular_values.iter_mut().zip(&sv) {
            *slot = *s;
        }
        let largest = sv.first().map_or(0.0, |s| s.0);
        let smallest = sv.last().map_or(0.0, |s| s.0);
        if smallest.partial_cmp(&(1e-9 * largest)) != Some(std::cmp::Ordering::Greater) {
            // The weakest direction, in words: the free unknowns that make it up.
            let direction = match (&svd.v_t, sv.last()) {
                (Some(vt), Some(&(_, row))) => {
                    let parts: Vec<&str> = idx
                        .iter()
                        .enumerate()
                        .filter(|(c, _)| vt[(row, *c)].abs() > 0.3)
                        .map(|(_, &j)| NAMES[j])
                        .collect();
                    if parts.len() > 1 {
                        format!("{} apart", parts.join(" and "))
                    } else {
                        parts.join("")
                    }
                }
                _ => "the unknowns".to_string(),
            };
            return Err(FitError::Singular {
                direction,
                singular: sv
                    .iter()
                    .map(|s| format!("{:.3e}", s.0))
                    .collect::<Vec<_>>()
                    .join(" : "),
                advice: "record at three or more rope lengths with two clearly different loads, with the sway sensor reading the payload's rotation mode (the 1-2 Hz ripple on the sway)".to_string(),
            });
        }
        let a = jac.transpose() * &jac;
        let inv = a.try_inverse().ok_or_else(|| FitError::Singular {
            direction: "the unknowns".into(),
            singular: String::new(),
            advice: "record at more rope lengths and loads".into(),
        })?;
        for (c, &j) in idx.iter().enumerate() {
            std[j] = (scale * inv[(c, c)]).sqrt();
            for (c2, &j2) in idx.iter().enumerate() {
                covariance[j][j2] = scale * inv[(c, c2)];
            }
        }
    }
    let (k, rg, offset) = unpack(&x);
    let crane = crane_at(start, &x);
    let rel: f64 = points
        .iter()
        .map(|p| {
            let m = predicted_period(&crane, offset, p.cable_length, p.mass) * p.sway_factor;
            ((m - p.period) / p.period).powi(2)
        })
        .sum::<f64>()
        / points.len().max(1) as f64;
    Ok(Fit {
        crane,
        offset,
        k_std: k * std[0],
        gyration_radius_std: rg * std[1],
        offset_std: std[2],
        free,
        singular_values,
        reduced_chi2,
        rms_error: rel.sqrt(),
        rotation_points,
        covariance,
        iterations,
    })
}

/// The rotation period `f` predicts at `p` (times its factor) and that prediction's
/// standard error from the fit's covariance [s].
pub fn predicted_rotation_with_std(base: &CraneParams, f: &Fit, p: &PeriodPoint) -> (f64, f64) {
    let x = [f.crane.k.ln(), f.crane.gyration_radius.ln(), f.offset];
    let at = |x: &[f64; 3]| {
        predicted_rotation_period(&crane_at(base, x), x[2], p.cable_length, p.mass)
            * p.rotation_factor
    };
    let value = at(&x);
    let mut grad = [0.0; 3];
    for (j, g) in grad.iter_mut().enumerate() {
        let h = 1e-6 * x[j].abs().max(1e-3);
        let (mut xp, mut xm) = (x, x);
        xp[j] += h;
        xm[j] -= h;
        *g = (at(&xp) - at(&xm)) / (2.0 * h);
    }
    let mut var = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            var += grad[i] * f.covariance[i][j] * grad[j];
        }
    }
    (value, var.max(0.0).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth() -> CraneParams {
        CraneParams {
            k: 0.6e6,
            gyration_radius: CraneParams::default().gyration_radius * 1.5_f64.sqrt(),
            ..CraneParams::default()
        }
    }

    fn points(with_rotation: bool) -> Vec<PeriodPoint> {
        let truth = truth();
        let offset = 0.8;
        let mut pts = Vec::new();
        for &l in &[15.0, 25.0, 35.0] {
            for &m in &[20_000.0, 65_000.0] {
                pts.push(PeriodPoint {
                    cable_length: l + offset,
                    mass: m,
                    period: predicted_period(&truth, 0.0, l, m) * 1.001,
                    period_std: 0.001,
                    sway_factor: 1.001,
                    rotation_factor: 1.0,
                    rotation_period: if with_rotation {
                        predicted_rotation_period(&truth, 0.0, l, m)
                    } else {
                        f64::NAN
                    },
                    rotation_period_std: 0.001,
                });
            }
        }
        pts
    }

    #[test]
    fn recovers_a_crane_from_its_own_periods() {
        for rot in [false, true] {
            let f = fit(&CraneParams::default(), &points(rot), Free::ALL).unwrap();
            assert!((f.crane.k / 0.6e6 - 1.0).abs() < 1e-3, "{f:?}");
            assert!((f.offset - 0.8).abs() < 1e-3, "{f:?}");
            assert!(
                (f.crane.gyration_radius / truth().gyration_radius - 1.0).abs() < 1e-3,
                "{f:?}"
            );
            assert!(f.rms_error < 1e-8, "{f:?}");
        }
    }

    #[test]
    fn the_rotation_mode_determines_the_inertia() {
        // Sway periods alone leave rg loose; the rotation periods pin it down.
        let a = fit(&CraneParams::default(), &points(false), Free::ALL).unwrap();
        let b = fit(&CraneParams::default(), &points(true), Free::ALL).unwrap();
        let rel = |f: &Fit| f.gyration_radius_std / f.crane.gyration_radius;
        assert!(rel(&b) * 5.0 <= rel(&a), "{} vs {}", rel(&a), rel(&b));
        assert!(rel(&b) <= 0.05, "{}", rel(&b));
    }

    #[test]
    fn names_what_the_recordings_do_not_determine() {
        // One rope length and one load, timed four times: only one combination of k, rg and
        // the offset is seen.
        let pts = [PeriodPoint::sway(25.0, 50_000.0, 10.0, 0.001); 4];
        match fit(&CraneParams::default(), &pts, Free::ALL) {
            Err(FitError::Singular {
                direction,
                singular,
                ..
            }) => {
                assert!(
                    !direction.is_empty() && singular.contains(" : "),
                    "{direction} {singular}"
                );
            }
            other => panic!("not refused as singular: {other:?}"),
        }
    }

    #[test]
    fn refuses_too_few_points() {
        let pts = [PeriodPoint::sway(20.0, 30_000.0, 9.0, 0.01); 3];
        assert!(matches!(
            fit(&CraneParams::default(), &pts, Free::ALL),
            Err(FitError::TooFewPoints { got: 3, need: 4 })
        ));
    }
}
