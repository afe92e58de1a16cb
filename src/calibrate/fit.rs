//! Least-squares fit of the crane's rope stiffness k, payload radius of gyration (J = m
//! rg^2) and rope-length encoder offset to measured free-sway periods, against Eq. 47 on the
//! statically stretched ropes (`FrequencyModel::Elastic`, docs/model.md).
//!
//! Unknowns `x = [ln k, ln rg, delta]` (logs keep k and rg positive and the steps
//! scale-free; delta [m] is what the encoder reads above the true unstretched length, so
//! the model sees `lo = reading - delta`). Residuals are relative period errors. Solved by
//! Levenberg-Marquardt with a central-difference Jacobian (three unknowns, a handful of
//! points: cost is nothing next to reading the files). Uncertainties are the usual
//! `s^2 (J^T J)^-1` with `s^2` the residual variance.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::model::{CraneParams, FrequencyModel};

/// One measured operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodPoint {
    /// Cable length as the encoder reads it [m].
    pub cable_length: f64,
    /// Suspended mass [kg].
    pub mass: f64,
    /// Measured free-sway period [s].
    pub period: f64,
    /// Its standard error [s] (weights the point; NaN or 0 = weight of the median).
    pub period_std: f64,
}

/// The fitted crane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// The crane with the fitted k and rg (the rest as given).
    pub crane: CraneParams,
    /// Fitted encoder offset [m] (reading - true length).
    pub offset: f64,
    /// One-sigma uncertainties of k [N/m], rg [m], offset [m] (NaN when not estimable;
    /// k's is NaN when k was held).
    pub k_std: f64,
    pub gyration_radius_std: f64,
    pub offset_std: f64,
    /// Whether k was fitted (false: held at the given value).
    pub k_fitted: bool,
    /// RMS (weighted) relative period error after the fit.
    pub rms_error: f64,
    pub iterations: usize,
}

/// The fit could not be done.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    #[error("{got} usable free-sway segments; the fit needs at least {need}")]
    TooFewPoints { got: usize, need: usize },
    #[error("the model cannot be evaluated at the starting parameters (rope {cable_length} m, {mass} kg): check [crane] and the recordings")]
    BadStart { cable_length: f64, mass: f64 },
    #[error("the recordings do not separate the unknowns (singular normal equations): record at more rope lengths and with two clearly different loads")]
    Singular,
}

/// Modelled period [s] at `point` for the unknowns `x`.
fn model_period(base: &CraneParams, x: &[f64], fit_k: bool, point: &PeriodPoint) -> f64 {
    let (k, rg, delta) = unpack(base, x, fit_k);
    let p = CraneParams {
        k,
        gyration_radius: rg,
        ..*base
    };
    let w2 = FrequencyModel::Elastic.omega_sq(&p, point.cable_length - delta, point.mass);
    2.0 * std::f64::consts::PI / w2.sqrt()
}

fn unpack(base: &CraneParams, x: &[f64], fit_k: bool) -> (f64, f64, f64) {
    let get = |i: usize| x.get(i).copied().unwrap_or(f64::NAN);
    if fit_k {
        (get(0).exp(), get(1).exp(), get(2))
    } else {
        (base.k, get(0).exp(), get(1))
    }
}

/// Residuals in units of each point's standard error (relative errors scaled by the median
/// relative uncertainty, so that a badly timed point counts less).
fn residuals(base: &CraneParams, x: &[f64], fit_k: bool, pts: &[PeriodPoint]) -> DVector<f64> {
    let mut rel: Vec<f64> = pts
        .iter()
        .map(|p| p.period_std / p.period)
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    rel.sort_by(f64::total_cmp);
    let median = rel.get(rel.len() / 2).copied().unwrap_or(1.0);
    DVector::from_iterator(
        pts.len(),
        pts.iter().map(|p| {
            let u = p.period_std / p.period;
            // Floor at a quarter of the median: one lucky point must not dominate.
            let w = if u.is_finite() && u > 0.0 {
                median / u.max(0.25 * median)
            } else {
                1.0
            };
            w * (model_period(base, x, fit_k, p) - p.period) / p.period
        }),
    )
}

fn jacobian(base: &CraneParams, x: &[f64], fit_k: bool, pts: &[PeriodPoint]) -> DMatrix<f64> {
    let n = x.len();
    let mut jac = DMatrix::zeros(pts.len(), n);
    for j in 0..n {
        let h = 1e-6 * x[j].abs().max(1e-3);
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[j] += h;
        xm[j] -= h;
        let rp = residuals(base, &xp, fit_k, pts);
        let rm = residuals(base, &xm, fit_k, pts);
        jac.set_column(j, &((rp - rm) / (2.0 * h)));
    }
    jac
}

/// Fits k (when `fit_k`), rg and the encoder offset, starting from `start` and offset 0.
pub fn fit(start: &CraneParams, points: &[PeriodPoint], fit_k: bool) -> Result<Fit, FitError> {
    let unknowns = if fit_k { 3 } else { 2 };
    let need = unknowns + 1;
    if points.len() < need {
        return Err(FitError::TooFewPoints {
            got: points.len(),
            need,
        });
    }
    let mut x: Vec<f64> = if fit_k {
        vec![start.k.ln(), start.gyration_radius.ln(), 0.0]
    } else {
        vec![start.gyration_radius.ln(), 0.0]
    };
    let mut r = residuals(start, &x, fit_k, points);
    if let Some((i, _)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        let p = points[i];
        return Err(FitError::BadStart {
            cable_length: p.cable_length,
            mass: p.mass,
        });
    }
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for it in 0..200 {
        iterations = it + 1;
        let jac = jacobian(start, &x, fit_k, points);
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
            let trial: Vec<f64> = x.iter().zip(dx.iter()).map(|(a, b)| a + b).collect();
            let rt = residuals(start, &trial, fit_k, points);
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
    let jac = jacobian(start, &x, fit_k, points);
    let a = jac.transpose() * &jac;
    let inv = a.clone().try_inverse().ok_or(FitError::Singular)?;
    // A near-singular matrix inverts numerically but with absurd entries.
    if inv.iter().any(|v| !v.is_finite()) || a.determinant().abs() < 1e-30 {
        return Err(FitError::Singular);
    }
    let dof = points.len() as f64 - unknowns as f64;
    let s2 = cost / dof;
    let sd = |i: usize| (s2 * inv[(i, i)]).sqrt();
    let (k, rg, offset) = unpack(start, &x, fit_k);
    let (k_std, rg_std, off_std) = if fit_k {
        (k * sd(0), rg * sd(1), sd(2))
    } else {
        (f64::NAN, rg * sd(0), sd(1))
    };
    Ok(Fit {
        crane: CraneParams {
            k,
            gyration_radius: rg,
            ..*start
        },
        offset,
        k_std,
        gyration_radius_std: rg_std,
        offset_std: off_std,
        k_fitted: fit_k,
        rms_error: (cost / points.len() as f64).sqrt(),
        iterations,
    })
}

/// The period [s] `crane` predicts at an encoder reading `cable_length` with the encoder
/// offset `offset`.
pub fn predicted_period(crane: &CraneParams, offset: f64, cable_length: f64, mass: f64) -> f64 {
    let w2 = FrequencyModel::Elastic.omega_sq(crane, cable_length - offset, mass);
    2.0 * std::f64::consts::PI / w2.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_crane_from_its_own_periods() {
        let truth = CraneParams {
            k: 0.6e6,
            gyration_radius: CraneParams::default().gyration_radius * 1.5_f64.sqrt(),
            ..CraneParams::default()
        };
        let offset = 0.8;
        let mut pts = Vec::new();
        for &l in &[15.0, 25.0, 35.0] {
            for &m in &[20_000.0, 65_000.0] {
                pts.push(PeriodPoint {
                    cable_length: l + offset,
                    mass: m,
                    period: predicted_period(&truth, 0.0, l, m),
                    period_std: 0.001,
                });
            }
        }
        let f = fit(&CraneParams::default(), &pts, true).unwrap();
        assert!((f.crane.k / 0.6e6 - 1.0).abs() < 1e-3, "{f:?}");
        assert!((f.offset - 0.8).abs() < 1e-3, "{f:?}");
        assert!(
            (f.crane.gyration_radius / truth.gyration_radius - 1.0).abs() < 1e-3,
            "{f:?}"
        );
        assert!(f.rms_error < 1e-8, "{f:?}");
    }

    #[test]
    fn refuses_too_few_points() {
        let pts = [PeriodPoint {
            cable_length: 20.0,
            mass: 30_000.0,
            period: 9.0,
            period_std: 0.01,
        }; 3];
        assert!(matches!(
            fit(&CraneParams::default(), &pts, true),
            Err(FitError::TooFewPoints { got: 3, need: 4 })
        ));
    }
}
