//! Gain-scheduled LQR on the model error: the feedback half of the two-degree-of-freedom
//! controller. The feedforward does the move; this law only acts on what the model did not
//! foresee.
//!
//! State and input (everything is an *error* against the reference, the feedforward run
//! through the nominal drive lag and the sway model):
//!
//! ```text
//! xi   = [x - x_ref, v - v_ref, e / b, e' / b]      e = phi_obs - f phi_ref [rad], b = coupling
//! a_fb = -K(w) xi                                  (added to the feedforward command)
//! ```
//!
//! Dividing the sway error by the coupling b turns phi'' + w^2 phi = -b a into
//! (e/b)'' = -w^2 (e/b) - a: the model then depends on w alone, so one table over w covers
//! every rope length and mass. With
//!
//! ```text
//! A = [[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, -w^2, 0]],   B = [0, 1, 0, -1]^T
//! Q = diag(q_position, q_velocity, q_sway w^2, q_sway_rate),          R = r_acceleration
//! ```
//!
//! (the w^2 on the sway weight makes q_sway and q_sway_rate weigh the potential and the
//! kinetic part of the sway energy alike), K = R^-1 B^T P where P solves the continuous
//! algebraic Riccati equation (CARE)
//!
//! ```text
//! A^T P + P A - P B R^-1 B^T P + Q = 0.
//! ```
//!
//! Solved by the matrix-sign iteration on the Hamiltonian H = [[A, -B R^-1 B^T], [-Q, -A^T]]
//! (its stable invariant subspace is spanned by [I; P]), then polished by Newton-Kleinman
//! steps (each a Lyapunov equation solved as a Kronecker-product linear system). Everything
//! is bounded: a failure is an [`LqrError`], never a panic.
//!
//! The gains are tabulated at start-up over [omega_min, omega_max] ([`GainTable`]) and
//! interpolated linearly each cycle, clamped at the ends.

use nalgebra::{SMatrix, SVector};
use thiserror::Error;

pub use crate::control::settings::LqrWeights;
use crate::control::settings::SettingError;

/// State dimension of the error model.
const N: usize = 4;
type Mat4 = SMatrix<f64, 4, 4>;
type Mat8 = SMatrix<f64, 8, 8>;

/// Points of the gain table. Over the default 0.35..1.2 rad/s, linear interpolation is
/// within 0.23 % of the exact gain (relative to the gain's largest entry) with 12 points,
/// 0.13 % with 16 and 0.03 % with 32 (tested:
/// `interpolation_is_within_half_a_percent_of_the_exact_gain`); 32 leaves room for a wider
/// configured range.
pub const TABLE_POINTS: usize = 32;

/// Why a gain could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LqrError {
    /// A weight or range setting is unusable.
    #[error(transparent)]
    Setting(#[from] SettingError),
    /// The sign iteration did not converge within its iteration bound.
    #[error("Riccati solve at w = {omega} rad/s did not converge in {iterations} iterations")]
    NotConverged { omega: f64, iterations: usize },
    /// A matrix that must be invertible was singular (or the result was not finite).
    #[error("Riccati solve at w = {omega} rad/s: singular matrix ({stage})")]
    Singular { omega: f64, stage: &'static str },
    /// The solution does not make A - B K stable, or its residual is not small.
    #[error("Riccati solve at w = {omega} rad/s: {reason}")]
    BadSolution { omega: f64, reason: &'static str },
}

/// The error model's A at frequency `omega`.
pub fn a_matrix(omega: f64) -> Mat4 {
    let mut a = Mat4::zeros();
    a[(0, 1)] = 1.0;
    a[(2, 3)] = 1.0;
    a[(3, 2)] = -omega * omega;
    a
}

/// The error model's B (the feedback acceleration moves the trolley and, with the opposite
/// sign, the normalised sway).
pub fn b_vector() -> SVector<f64, 4> {
    SVector::<f64, 4>::new(0.0, 1.0, 0.0, -1.0)
}

fn q_matrix(w: &LqrWeights, omega: f64) -> Mat4 {
    Mat4::from_diagonal(&SVector::<f64, 4>::new(
        w.q_position,
        w.q_velocity,
        w.q_sway * omega * omega,
        w.q_sway_rate,
    ))
}

/// The CARE solution P and the gain K at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrSolution {
    /// Riccati solution (symmetric, positive definite).
    pub p: Mat4,
    /// K = R^-1 B^T P, ordered like xi.
    pub gain: [f64; 4],
    /// Sign-iteration steps used.
    pub iterations: usize,
}

/// The CARE residual A^T P + P A - P B R^-1 B^T P + Q (for checks).
pub fn care_residual(weights: &LqrWeights, omega: f64, p: &Mat4) -> Mat4 {
    let a = a_matrix(omega);
    let b = b_vector();
    let q = q_matrix(weights, omega);
    let pb = p * b;
    a.transpose() * p + p * a - pb * pb.transpose() / weights.r_acceleration + q
}

/// Sign-iteration bound; with determinant scaling it needs about 10 for these sizes.
const SIGN_MAX_ITERATIONS: usize = 100;
/// Newton-Kleinman polishing steps after the sign iteration.
const KLEINMAN_STEPS: usize = 3;

/// Solves the CARE at `omega` [rad/s] and returns P and K. The weights are validated.
pub fn solve(weights: &LqrWeights, omega: f64) -> Result<LqrSolution, LqrError> {
    weights.validate()?;
    if !(omega.is_finite() && omega > 0.0) {
        return Err(SettingError {
            key: "omega",
            requirement: "a finite number > 0",
            value: omega.to_string(),
        }
        .into());
    }
    let a = a_matrix(omega);
    let b = b_vector();
    let q = q_matrix(weights, omega);
    let r = weights.r_acceleration;
    let g = b * b.transpose() / r;

    // Hamiltonian H = [[A, -G], [-Q, -A^T]].
    let mut h = Mat8::zeros();
    h.fixed_view_mut::<4, 4>(0, 0).copy_from(&a);
    h.fixed_view_mut::<4, 4>(0, 4).copy_from(&(-g));
    h.fixed_view_mut::<4, 4>(4, 0).copy_from(&(-q));
    h.fixed_view_mut::<4, 4>(4, 4).copy_from(&(-a.transpose()));

    // Z <- (Z / c + c Z^-1) / 2, c = |det Z|^(1/8): converges to sign(H).
    let mut z = h;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < SIGN_MAX_ITERATIONS {
        iterations += 1;
        let det = z.determinant();
        let inv = z.try_inverse().ok_or(LqrError::Singular {
            omega,
            stage: "sign iteration",
        })?;
        let c = if det.is_finite() && det != 0.0 {
            det.abs().powf(1.0 / 8.0)
        } else {
            1.0
        };
        let next = (z / c + inv * c) * 0.5;
        let change = (next - z).abs().sum();
        let size = next.abs().sum();
        z = next;
        if !size.is_finite() {
            return Err(LqrError::Singular {
                omega,
                stage: "sign iteration (not finite)",
            });
        }
        if change <= 1e-13 * size {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(LqrError::NotConverged { omega, iterations });
    }

    // (W + I) [I; P] = 0  =>  [W12; W22 + I] P = -[W11 + I; W21]: least squares through
    // the normal equations (the 8x4 matrix has full column rank), polished below.
    let mut lhs = SMatrix::<f64, 8, 4>::zeros();
    let mut rhs = SMatrix::<f64, 8, 4>::zeros();
    lhs.fixed_view_mut::<4, 4>(0, 0)
        .copy_from(&z.fixed_view::<4, 4>(0, 4));
    lhs.fixed_view_mut::<4, 4>(4, 0)
        .copy_from(&(z.fixed_view::<4, 4>(4, 4) + Mat4::identity()));
    rhs.fixed_view_mut::<4, 4>(0, 0)
        .copy_from(&(-(z.fixed_view::<4, 4>(0, 0) + Mat4::identity())));
    rhs.fixed_view_mut::<4, 4>(4, 0)
        .copy_from(&(-z.fixed_view::<4, 4>(4, 0)));
    let normal = lhs.transpose() * lhs;
    let p0 = normal.try_inverse().ok_or(LqrError::Singular {
        omega,
        stage: "stable subspace",
    })? * (lhs.transpose() * rhs);
    let mut p = (p0 + p0.transpose()) * 0.5;

    // Newton-Kleinman: with K = R^-1 B^T P and Ac = A - B K, solve
    // Ac^T P+ + P+ Ac + Q + K^T R K = 0 (vec form: (I (x) Ac^T + Ac^T (x) I) vec P+ = -vec(..)).
    for _ in 0..KLEINMAN_STEPS {
        let k = b.transpose() * p / r;
        let ac = a - b * k;
        let rhs_m = -(q + k.transpose() * k * r);
        let act = ac.transpose();
        let mut big = SMatrix::<f64, 16, 16>::zeros();
        let eye = Mat4::identity();
        for i in 0..N {
            for j in 0..N {
                // (I (x) Ac^T)[(i,j) block] = delta_ij Ac^T ; (Ac^T (x) I) = Ac^T[i,j] I
                let block = eye * act[(i, j)] + if i == j { act } else { Mat4::zeros() };
                big.fixed_view_mut::<4, 4>(4 * i, 4 * j).copy_from(&block);
            }
        }
        // vec stacks columns: vec(X)[4 j + i] = X[(i, j)]; the Kronecker layout above is
        // for that ordering (block row = column index of P+).
        let mut v = SVector::<f64, 16>::zeros();
        for j in 0..N {
            for i in 0..N {
                v[4 * j + i] = rhs_m[(i, j)];
            }
        }
        let Some(sol) = big.lu().solve(&v) else {
            break; // keep the sign-iteration P; the checks below judge it
        };
        let mut next = Mat4::zeros();
        for j in 0..N {
            for i in 0..N {
                next[(i, j)] = sol[4 * j + i];
            }
        }
        let next = (next + next.transpose()) * 0.5;
        if next.iter().all(|x| x.is_finite()) {
            p = next;
        }
    }

    if !p.iter().all(|x| x.is_finite()) {
        return Err(LqrError::Singular {
            omega,
            stage: "solution not finite",
        });
    }
    let res = care_residual(weights, omega, &p).abs().max();
    let scale = p.abs().max().max(q.abs().max());
    if res > 1e-8 * scale {
        return Err(LqrError::BadSolution {
            omega,
            reason: "Riccati residual not small",
        });
    }
    let k = b.transpose() * p / r;
    let gain = [k[0], k[1], k[2], k[3]];
    if !is_hurwitz(&(a - b * k)) {
        return Err(LqrError::BadSolution {
            omega,
            reason: "closed loop A - B K not stable",
        });
    }
    Ok(LqrSolution {
        p,
        gain,
        iterations,
    })
}

/// Whether every eigenvalue of `m` has a negative real part (Schur form via nalgebra).
pub fn is_hurwitz(m: &Mat4) -> bool {
    m.complex_eigenvalues().iter().all(|l| l.re < 0.0)
}

/// LQR gains tabulated over w, interpolated linearly, clamped at the ends. Built once at
/// start-up; [`GainTable::gain`] is a few multiplications per cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct GainTable {
    weights: LqrWeights,
    gains: [[f64; 4]; TABLE_POINTS],
}

impl GainTable {
    /// Solves the CARE at [`TABLE_POINTS`] equally spaced frequencies over
    /// [omega_min, omega_max].
    pub fn new(weights: LqrWeights) -> Result<Self, LqrError> {
        weights.validate()?;
        let mut gains = [[0.0; 4]; TABLE_POINTS];
        for (i, g) in gains.iter_mut().enumerate() {
            *g = solve(&weights, Self::node(&weights, i))?.gain;
        }
        Ok(Self { weights, gains })
    }

    fn node(w: &LqrWeights, i: usize) -> f64 {
        let f = i as f64 / (TABLE_POINTS - 1) as f64;
        w.omega_min + (w.omega_max - w.omega_min) * f
    }

    /// The weights the table was built with.
    pub fn weights(&self) -> &LqrWeights {
        &self.weights
    }

    /// The table's frequencies and gains (for checks and plots).
    pub fn entries(&self) -> impl Iterator<Item = (f64, [f64; 4])> + '_ {
        self.gains
            .iter()
            .enumerate()
            .map(|(i, g)| (Self::node(&self.weights, i), *g))
    }

    /// K(w) by linear interpolation, clamped to the table's range. A non-finite `omega`
    /// gives the gain at omega_min (the slowest, gentlest end).
    pub fn gain(&self, omega: f64) -> [f64; 4] {
        let w = &self.weights;
        let span = w.omega_max - w.omega_min;
        let f = if omega.is_finite() {
            ((omega - w.omega_min) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let pos = f * (TABLE_POINTS - 1) as f64;
        // pos is in [0, TABLE_POINTS - 1]: the cast cannot overflow.
        let i = (pos.floor() as usize).min(TABLE_POINTS - 2);
        let t = pos - i as f64;
        let (g0, g1) = (self.gains[i], self.gains[i + 1]);
        std::array::from_fn(|k| g0[k] + t * (g1[k] - g0[k]))
    }

    /// The feedback acceleration a_fb = -K(w) xi.
    pub fn feedback(&self, omega: f64, xi: &[f64; 4]) -> f64 {
        feedback_with(&self.gain(omega), xi)
    }
}

/// The feedback acceleration a_fb = -k xi for a gain already taken from the table.
pub fn feedback_with(k: &[f64; 4], xi: &[f64; 4]) -> f64 {
    -(k[0] * xi[0] + k[1] * xi[1] + k[2] * xi[2] + k[3] * xi[3])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(k: [f64; 4], want: [f64; 4]) -> bool {
        k.iter().zip(want).all(|(a, b)| (a - b).abs() <= 0.005)
    }

    #[test]
    fn gains_match_the_prototype_anchors() {
        let w = LqrWeights::default();
        let k53 = solve(&w, 0.53).unwrap().gain;
        let k82 = solve(&w, 0.82).unwrap().gain;
        assert!(close(k53, [0.71, 3.15, -1.68, 0.01]), "{k53:?}");
        assert!(close(k82, [0.71, 2.60, -2.51, -0.79]), "{k82:?}");
        // Interpolated from the table: the same to 2 decimals.
        let t = GainTable::new(w).unwrap();
        assert!(close(t.gain(0.53), [0.71, 3.15, -1.68, 0.01]));
        assert!(close(t.gain(0.82), [0.71, 2.60, -2.51, -0.79]));
    }

    #[test]
    fn care_residual_is_tiny_and_p_is_symmetric_positive() {
        let w = LqrWeights::default();
        for omega in [0.35, 0.53, 0.82, 1.2, 0.1, 5.0] {
            let s = solve(&w, omega).unwrap();
            let res = care_residual(&w, omega, &s.p).abs().max();
            assert!(res < 1e-10 * s.p.abs().max(), "w {omega}: residual {res:e}");
            assert!((s.p - s.p.transpose()).abs().max() < 1e-12 * s.p.abs().max());
            assert!(
                s.p.cholesky().is_some(),
                "w {omega}: P not positive definite"
            );
            assert!(s.iterations < 40, "{}", s.iterations);
        }
    }

    #[test]
    fn closed_loop_is_hurwitz_over_the_whole_table() {
        let t = GainTable::new(LqrWeights::default()).unwrap();
        let b = b_vector();
        for (omega, g) in t.entries() {
            let k = SMatrix::<f64, 1, 4>::new(g[0], g[1], g[2], g[3]);
            assert!(is_hurwitz(&(a_matrix(omega) - b * k)), "w {omega}");
            // ...and between the nodes, with the interpolated gain.
            let mid = omega + 0.5 * (1.2 - 0.35) / (TABLE_POINTS - 1) as f64;
            let g = t.gain(mid);
            let k = SMatrix::<f64, 1, 4>::new(g[0], g[1], g[2], g[3]);
            assert!(is_hurwitz(&(a_matrix(mid) - b * k)), "w {mid}");
        }
    }

    #[test]
    fn interpolation_is_within_half_a_percent_of_the_exact_gain() {
        let w = LqrWeights::default();
        let t = GainTable::new(w).unwrap();
        let mut worst: f64 = 0.0;
        // 7 points per table interval, the midpoints included (where linear interpolation
        // is worst).
        let n = (TABLE_POINTS - 1) * 8;
        for i in 0..=n {
            let omega = 0.35 + (1.2 - 0.35) * i as f64 / n as f64;
            let exact = solve(&w, omega).unwrap().gain;
            let interp = t.gain(omega);
            let norm = exact.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for k in 0..4 {
                worst = worst.max((interp[k] - exact[k]).abs() / norm);
            }
        }
        assert!(worst < 0.005, "worst relative interpolation error {worst}");
    }

    #[test]
    fn clamped_at_the_ends_and_safe_for_garbage() {
        let t = GainTable::new(LqrWeights::default()).unwrap();
        assert_eq!(t.gain(0.1), t.gain(0.35));
        assert_eq!(t.gain(3.0), t.gain(1.2));
        assert_eq!(t.gain(f64::NAN), t.gain(0.35));
        assert!(t.gain(f64::INFINITY).iter().all(|x| x.is_finite()));
        let xi = [0.1, -0.05, 0.2, 0.0];
        let k = t.gain(0.6);
        let want = -(k[0] * 0.1 - k[1] * 0.05 + k[2] * 0.2);
        assert!((t.feedback(0.6, &xi) - want).abs() < 1e-15);
    }

    type Spoil = fn(&mut LqrWeights);

    #[test]
    fn bad_weights_name_the_key() {
        let cases: [(Spoil, &str); 8] = [
            (|w| w.q_position = 0.0, "controller.lqr.q_position"),
            (
                |w| w.q_position_positioning = f64::NAN,
                "controller.lqr.q_position_positioning",
            ),
            (|w| w.q_velocity = f64::NAN, "controller.lqr.q_velocity"),
            (|w| w.q_sway = -1.0, "controller.lqr.q_sway"),
            (
                |w| w.q_sway_rate = f64::INFINITY,
                "controller.lqr.q_sway_rate",
            ),
            (|w| w.r_acceleration = 0.0, "controller.lqr.r_acceleration"),
            (|w| w.omega_min = -0.2, "controller.lqr.omega_min"),
            (|w| w.omega_max = 0.3, "controller.lqr.omega_max"),
        ];
        for (spoil, key) in cases {
            let mut w = LqrWeights::default();
            spoil(&mut w);
            match GainTable::new(w) {
                Err(LqrError::Setting(e)) => assert_eq!(e.key, key),
                other => panic!("{key}: {other:?}"),
            }
        }
        assert!(solve(&LqrWeights::default(), f64::NAN).is_err());
    }

    #[test]
    fn toml_round_trip_and_unknown_keys_rejected() {
        let w = LqrWeights::default();
        let text = toml::to_string(&w).unwrap();
        assert_eq!(toml::from_str::<LqrWeights>(&text).unwrap(), w);
        let part: LqrWeights = toml::from_str("q_sway = 30.0").unwrap();
        assert_eq!(part.q_sway, 30.0);
        assert_eq!(part.r_acceleration, 2.0);
        assert!(toml::from_str::<LqrWeights>("q_swey = 1.0").is_err());
    }
}
