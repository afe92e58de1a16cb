//! The linearised elastic model, Eq. 28-45: mass and stiffness matrices of the coordinates
//! q = [delta, phi, theta] (centre-line stretch, centre-line angle, payload rotation) and the
//! generalised symmetric eigenproblem |K - lambda M| = 0 (Eq. 45).
//!
//! The closed forms in [`super::frequency`] are what runs every cycle; this module is the
//! independent check: the full 3x3 eigen solve (nalgebra) and the paper's expanded Eq. 47
//! as printed, both used by the tests and the benchmarks.

use nalgebra::{Matrix3, SymmetricEigen};

use super::error::ModelError;
use super::params::CraneParams;

/// M and K of Eq. 44 at cable length `lo` [m] and mass `m` [kg], in the order
/// q = [delta, phi, theta].
pub fn mass_stiffness(p: &CraneParams, lo: f64, m: f64) -> (Matrix3<f64>, Matrix3<f64>) {
    let a = p.a();
    let w2 = p.w * p.w;
    let j = p.inertia(m);
    let mass = Matrix3::new(
        m,
        0.0,
        0.0,
        0.0,
        m * lo * lo,
        m * p.r * lo,
        0.0,
        m * p.r * lo,
        m * p.r * p.r + j,
    );
    let kc = p.k * w2 * a / 2.0;
    let stiffness = Matrix3::new(
        2.0 * p.k,
        0.0,
        0.0,
        0.0,
        m * p.g * lo + p.k * w2 * a * a / 2.0,
        kc,
        0.0,
        kc,
        m * p.g * p.r + p.k * w2 / 2.0,
    );
    (mass, stiffness)
}

/// The three eigenvalues lambda = omega^2 [rad^2/s^2] of |K - lambda M| = 0, ascending.
///
/// Solved by reduction to a standard symmetric problem: M = L L^T (Cholesky), then the
/// eigenvalues of L^-1 K L^-T. For the paper's crane the smallest is the sway mode
/// (Eq. 47), then the stretch mode (Eq. 46, exactly 2k/m: delta decouples), then the
/// payload-rotation mode.
pub fn eigenvalues(p: &CraneParams, lo: f64, m: f64) -> Result<[f64; 3], ModelError> {
    p.check_operating_point(lo, m)?;
    let (mass, stiffness) = mass_stiffness(p, lo, m);
    let chol = mass.cholesky().ok_or(ModelError::NotPositive {
        name: "mass matrix determinant",
        value: mass.determinant(),
    })?;
    let l_inv = chol.l().try_inverse().ok_or(ModelError::NotPositive {
        name: "mass matrix determinant",
        value: mass.determinant(),
    })?;
    let reduced = l_inv * stiffness * l_inv.transpose();
    // Symmetrise away rounding before the symmetric solver.
    let reduced = (reduced + reduced.transpose()) * 0.5;
    let eig = SymmetricEigen::new(reduced).eigenvalues;
    let mut out = [eig[0], eig[1], eig[2]];
    out.sort_by(f64::total_cmp);
    Ok(out)
}

/// Eq. 47 exactly as the paper prints it, expanded in m, J, k, lo, a, w, R, g:
///
/// ```text
/// lambda_phi = 1 / (4 m J lo^2) * { 2 lo R (lo + R) g m^2 + (2 lo g J + (lo - aR)^2 w^2 k) m
///              + k w^2 a^2 J - sqrt( (2 lo R (lo + R) g)^2 m^4
///              + 4 lo R ((lo + R)(lo - aR)^2 k w^2 - 2 lo (lo - R) g J) g m^3
///              + (4 lo (lo g J^2 - (lo^2 - 2 a^2 R^2 + 2 a R lo + a^2 R lo) k w^2 J) g
///                 + (lo - aR)^4 k^2 w^4) m^2
///              + 2 (2 lo J g + (lo - aR)^2 k w^2) k a^2 w^2 J m + k^2 a^4 w^4 J^2 ) }
/// ```
///
/// Reconstructed from the garbled text of the paper and re-derived from the (phi, theta)
/// block of Eq. 44 (the braces are 2B and the radicand is 4(B^2 - 4AC) in the notation of
/// docs/model.md). This textbook root form cancels as J -> 0 and costs more; it is kept only
/// as the reference the tests compare [`super::elastic_omega_sq`] against.
pub fn paper_eq47_omega_sq(p: &CraneParams, lo: f64, m: f64) -> f64 {
    let (a, w, r, k, g) = (p.a(), p.w, p.r, p.k, p.g);
    let j = p.inertia(m);
    let w2 = w * w;
    let la = lo - a * r;
    let la2 = la * la;
    let two_b = 2.0 * lo * r * (lo + r) * g * m * m
        + (2.0 * lo * g * j + la2 * w2 * k) * m
        + k * w2 * a * a * j;
    let c4 = 2.0 * lo * r * (lo + r) * g;
    let radicand = c4 * c4 * m.powi(4)
        + 4.0 * lo * r * ((lo + r) * la2 * k * w2 - 2.0 * lo * (lo - r) * g * j) * g * m.powi(3)
        + (4.0
            * lo
            * (lo * g * j * j
                - (lo * lo - 2.0 * a * a * r * r + 2.0 * a * r * lo + a * a * r * lo)
                    * k
                    * w2
                    * j)
            * g
            + la2 * la2 * k * k * w2 * w2)
            * m
            * m
        + 2.0 * (2.0 * lo * j * g + la2 * k * w2) * k * a * a * w2 * j * m
        + k * k * a.powi(4) * w2 * w2 * j * j;
    (two_b - radicand.max(0.0).sqrt()) / (4.0 * m * j * lo * lo)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{elastic_omega_sq, rigid_omega_sq, stretch_omega_sq};

    /// A grid over the paper's operating range and well beyond it (cable length, mass,
    /// stiffness, radius of gyration).
    fn grid() -> Vec<(CraneParams, f64, f64)> {
        let mut out = Vec::new();
        for &k in &[2.0e5, 1.0e6, 5.0e6] {
            for &rg in &[0.5, 1.027_2, 2.0] {
                let p = CraneParams {
                    k,
                    gyration_radius: rg,
                    ..CraneParams::default()
                };
                for lo in [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 50.0] {
                    for m in [5e3, 20e3, 30e3, 50e3, 80e3, 120e3] {
                        out.push((p, lo, m));
                    }
                }
            }
        }
        out
    }

    /// The paper's expanded form is the textbook root (2B - sqrt(4B^2 - 16AC)) / 4A, which
    /// cancels: its rounding error is about eps * (lambda_rot / lambda_sway), the ratio of the
    /// two roots. Over the paper's operating range (15..35 m, 20..80 t, k = 1e6, default J)
    /// the two forms must agree to 1e-12 relative; over the wider grid (down to 5 t, k up
    /// to 5e6, gyration radius down to 0.5 m) to that cancellation bound, which is still an
    /// identity check (a wrong coefficient shows up at 1e-3 or worse).
    #[test]
    fn paper_printed_eq47_agrees_with_stable_form_to_1e12() {
        let mut worst_paper_range = 0.0f64;
        let mut checked_paper_range = 0;
        for (p, lo, m) in grid() {
            let stable = elastic_omega_sq(&p, lo, m);
            let paper = paper_eq47_omega_sq(&p, lo, m);
            let rel = (stable - paper).abs() / stable;
            let eig = eigenvalues(&p, lo, m).unwrap();
            let cancellation = 16.0 * f64::EPSILON * eig[2] / eig[0];
            assert!(
                rel < 1e-12_f64.max(cancellation),
                "lo {lo} m {m} k {} rg {}: {stable} vs {paper} (rel {rel:e})",
                p.k,
                p.gyration_radius
            );
            let paper_range = p.k == 1e6
                && p.gyration_radius == 1.027_2
                && (15.0..=35.0).contains(&lo)
                && (20e3..=80e3).contains(&m);
            if paper_range {
                checked_paper_range += 1;
                worst_paper_range = worst_paper_range.max(rel);
            }
        }
        assert!(checked_paper_range >= 20);
        assert!(worst_paper_range < 1e-12, "{worst_paper_range:e}");
        assert!(
            worst_paper_range > 0.0,
            "the two forms are computed differently"
        );
    }

    #[test]
    fn eigen_solve_of_eq44_agrees_with_eq46_and_eq47() {
        for (p, lo, m) in grid() {
            let eig = eigenvalues(&p, lo, m).unwrap();
            let sway = elastic_omega_sq(&p, lo, m);
            let stretch = stretch_omega_sq(&p, m);
            assert!(
                (eig[0] - sway).abs() / sway < 1e-10,
                "sway lo {lo} m {m}: eig {eig:?} vs {sway}"
            );
            // delta decouples, so 2k/m is one of the three eigenvalues.
            let nearest = eig
                .iter()
                .map(|e| (e - stretch).abs() / stretch)
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 1e-10,
                "stretch lo {lo} m {m}: {eig:?} vs {stretch}"
            );
        }
    }

    #[test]
    fn stiff_cables_and_point_mass_recover_eq1() {
        let base = CraneParams::default();
        for lo in [15.0, 25.0, 35.0] {
            let rigid = rigid_omega_sq(&base, lo);
            let mut prev_err = f64::INFINITY;
            for (k, rg) in [(1e8, 1e-2), (1e10, 1e-3), (1e12, 1e-4), (1e14, 1e-5)] {
                let p = CraneParams {
                    k,
                    gyration_radius: rg,
                    ..base
                };
                let err = (elastic_omega_sq(&p, lo, 50e3) - rigid).abs() / rigid;
                assert!(err < prev_err, "lo {lo} k {k}: error {err} not shrinking");
                prev_err = err;
            }
            assert!(prev_err < 1e-8, "lo {lo}: limit error {prev_err}");
        }
        // The paper's crane is far from that limit: the two differ by several percent.
        let d = elastic_omega_sq(&base, 25.0, 50e3) / rigid_omega_sq(&base, 25.0);
        assert!(d < 0.95, "{d}");
    }

    #[test]
    fn bad_operating_point_is_an_error_not_a_panic() {
        let p = CraneParams::default();
        assert!(eigenvalues(&p, 0.5, 3e4).is_err());
        assert!(eigenvalues(&p, 25.0, -1.0).is_err());
    }
}
