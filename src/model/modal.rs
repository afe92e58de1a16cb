//! The single sway mode as a one-degree-of-freedom oscillator driven by the trolley:
//!
//! ```text
//! phi'' + w^2 phi = -b a        (a = trolley acceleration, phi = centre-line angle)
//! ```
//!
//! with its modal mass mu, so that a user can keep the modal momentum mu phi' continuous while
//! hoisting changes w, b and mu (docs/control.md, "The default: two degrees of freedom"). The observer, the feedforward
//! reference and the planner all use this one model, and [`SwayMode`] is its one record:
//! the controller's cycle, its observers, the planner's forecast and the calibration's
//! reference all take the mode as [`sway_mode`] gives it, so that a change to what the mode
//! is (a new field, another frequency model) is made here once.
//!
//! Derivation (elastic models), on the (phi, theta) block of Eq. 44 at the length used L:
//! the mode shape v = [1, v_theta] solves (K - w^2 M) v = 0; a trolley acceleration a acts on
//! the payload as the inertial force -m a, whose generalised components on (phi, theta) are
//! -m a [L, R] (the centre of mass moves L phi + R theta sideways). Projecting on v:
//! mu eta'' + mu w^2 eta = -m a (L + R v_theta) with mu = v' M v and phi = eta (v_phi = 1),
//! hence b = m (L + R v_theta) / mu. For a point mass on one rope (R = J = 0, d = w) this is
//! the pendulum's b = 1/L, mu = m L^2.

use serde::Serialize;

use super::frequency::{elastic_omega_sq, rigid_omega_sq, sway_blocks, FrequencyModel};
use super::params::CraneParams;

/// The sway mode at one operating point: its frequency, the oscillator's coupling and modal
/// mass, and where it was evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SwayMode {
    /// w^2 [rad^2/s^2] of the model in use.
    pub omega_sq: f64,
    /// w [rad/s].
    pub omega: f64,
    /// T = 2 pi / w [s].
    pub period: f64,
    /// b [1/m] of phi'' + w^2 phi = -b a.
    pub coupling: f64,
    /// mu = v' M v [kg m^2] with v_phi = 1 (see [`sway_mode`] for the rigid model): while
    /// hoisting, mu phi' is the quantity to keep continuous.
    pub modal_mass: f64,
    /// The rope length the model evaluates [m]: the stretched l_s for
    /// [`FrequencyModel::Elastic`], the unstretched lo otherwise.
    pub length: f64,
    /// Payload rotation per unit centre-line angle in the mode shape [rad/rad].
    pub v_theta: f64,
}

impl SwayMode {
    /// A mode given by its oscillator alone, w [rad/s], b [1/m] and mu [kg m^2], not
    /// evaluated at an operating point (a test's mode, a placeholder): w^2 = w w,
    /// T = 2 pi / w, and `length` and `v_theta` NaN (unknown).
    pub const fn from_oscillator(omega: f64, coupling: f64, modal_mass: f64) -> Self {
        Self {
            omega_sq: omega * omega,
            omega,
            period: std::f64::consts::TAU / omega,
            coupling,
            modal_mass,
            length: f64::NAN,
            v_theta: f64::NAN,
        }
    }

    /// sqrt(mu / w): while the mode changes slowly against its period, a free sway keeps
    /// its action (energy / w, the energy mu (phi'^2 + w^2 phi^2) / 2), so its complex
    /// amplitude phi' + i w phi goes as 1 / this.
    pub fn action_scale(&self) -> f64 {
        (self.modal_mass / self.omega).sqrt()
    }

    /// Whether the oscillator's w, b and mu are finite and positive (a usable mode).
    pub fn is_valid(&self) -> bool {
        [self.omega, self.coupling, self.modal_mass]
            .iter()
            .all(|v| v.is_finite() && *v > 0.0)
    }
}

/// The sway mode of `model` at unstretched cable length `lo` [m] and mass `m` [kg].
///
/// - `Elastic` / `ElasticUnstretched`: Eq. 47 and the mode shape of Eq. 44 at l_s / lo, mu and
///   b as in the module comment. The mode shape comes from whichever row of (K - w^2 M) has the
///   larger norm: the theta row never cancels (the sway root lies far below the rotation
///   mode), the phi row nearly does.
/// - `Rigid` (Eq. 1, the k -> infinity, J = 0 limit): inextensible ropes force
///   delta1 = delta2, i.e. theta = -a phi (Eq. 36/37), so v_theta = -a. The coupling is the
///   equivalent pendulum's b = w^2 / g, the value the controller has always used with Eq. 1,
///   and mu = m (lo - a R) / b is the modal mass consistent with it, i.e. the one that keeps
///   b mu = m (L + R v_theta). (The rigid linkage's own v' M v would be m (lo - a R)^2, with
///   b = 1 / (lo - a R); that b is 13 % below w^2/g at 25 m. Both choices tend to
///   1/lo and m lo^2 for a point mass.)
///
/// No validation (runs every control cycle); an operating point accepted by
/// [`CraneParams::check_operating_point`] gives finite values, an invalid one non-finite
/// values, never a panic.
#[inline]
pub fn sway_mode(p: &CraneParams, model: FrequencyModel, lo: f64, m: f64) -> SwayMode {
    let length = model.length(p, lo, m);
    let (omega_sq, coupling, modal_mass, v_theta) = match model {
        FrequencyModel::Elastic | FrequencyModel::ElasticUnstretched => {
            let omega_sq = elastic_omega_sq(p, length, m);
            let (mu, b, v_theta) = elastic_mode(p, length, m, omega_sq);
            (omega_sq, b, mu, v_theta)
        }
        FrequencyModel::Rigid => {
            let omega_sq = rigid_omega_sq(p, lo);
            let v_theta = -p.a();
            let b = omega_sq / p.g;
            (omega_sq, b, m * (lo + p.r * v_theta) / b, v_theta)
        }
    };
    let omega = omega_sq.sqrt();
    SwayMode {
        omega_sq,
        omega,
        period: std::f64::consts::TAU / omega,
        coupling,
        modal_mass,
        length,
        v_theta,
    }
}

/// (mu, b, v_theta) of the Eq. 44 mode with eigenvalue `omega_sq` at length `len`.
#[inline]
fn elastic_mode(p: &CraneParams, len: f64, m: f64, omega_sq: f64) -> (f64, f64, f64) {
    let [m_pp, m_pt, m_tt, k_pp, k_pt, k_tt] = sway_blocks(p, len, m);
    let r11 = k_pp - omega_sq * m_pp;
    let r12 = k_pt - omega_sq * m_pt;
    let r22 = k_tt - omega_sq * m_tt;
    // Row i: r_i1 v_phi + r_i2 v_theta = 0.
    let v_theta = if r11 * r11 + r12 * r12 >= r12 * r12 + r22 * r22 {
        -r11 / r12
    } else {
        -r12 / r22
    };
    let mu = m_pp + 2.0 * m_pt * v_theta + m_tt * v_theta * v_theta;
    (mu, m * (len + p.r * v_theta) / mu, v_theta)
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix2, SymmetricEigen};

    use super::*;
    use crate::model::frequency::stretched_length;
    use crate::model::linear::{eigenvalues, mass_stiffness};

    const ELASTIC: [FrequencyModel; 2] =
        [FrequencyModel::Elastic, FrequencyModel::ElasticUnstretched];

    fn paper_range() -> impl Iterator<Item = (f64, f64)> {
        [15.0, 20.0, 25.0, 30.0, 35.0]
            .into_iter()
            .flat_map(|lo| [20e3, 50e3, 80e3].into_iter().map(move |m| (lo, m)))
    }

    /// A point mass (R, J -> 0) on a single stiff rope (d -> w, k -> infinity) is a simple
    /// pendulum: w^2 -> g/lo, b -> 1/lo, mu -> m lo^2, for every model.
    #[test]
    fn point_mass_on_a_stiff_rope_is_a_simple_pendulum() {
        let q = CraneParams {
            r: 1e-4,
            gyration_radius: 1e-4,
            d: 1.0001,
            w: 1.0,
            k: 1e12,
            ..CraneParams::default()
        };
        for model in FrequencyModel::ALL {
            for (lo, m) in [(15.0, 20e3), (20.0, 30e3), (35.0, 80e3)] {
                let s = sway_mode(&q, model, lo, m);
                let rel = |x: f64, want: f64| (x - want).abs() / want;
                assert!(rel(s.omega_sq, q.g / lo) < 1e-4, "{model:?} {lo}: {s:?}");
                assert!(rel(s.coupling, 1.0 / lo) < 1e-4, "{model:?} {lo}: {s:?}");
                assert!(
                    rel(s.modal_mass, m * lo * lo) < 1e-4,
                    "{model:?} {lo}: {s:?}"
                );
                assert!(rel(s.length, lo) < 1e-7, "{model:?} {lo}: {s:?}");
            }
        }
    }

    /// b mu = m (L + R v_theta) by construction for all three models; with v_phi = 1 the
    /// elastic mu is v' M v of Eq. 44 at the length used, and the period matches omega.
    #[test]
    fn coupling_times_modal_mass_is_the_inertial_force_projection() {
        let p = CraneParams::default();
        for model in FrequencyModel::ALL {
            for (lo, m) in paper_range() {
                let s = sway_mode(&p, model, lo, m);
                let force = m * (s.length + p.r * s.v_theta);
                assert!(
                    (s.coupling * s.modal_mass - force).abs() <= 1e-12 * force,
                    "{model:?} {lo} m {m} kg: {s:?}"
                );
                assert!((s.period * s.omega - std::f64::consts::TAU).abs() < 1e-12);
                assert!((s.omega * s.omega - s.omega_sq).abs() <= 1e-14 * s.omega_sq);
                if model != FrequencyModel::Rigid {
                    let (mass, _) = mass_stiffness(&p, s.length, m);
                    let v = nalgebra::Vector3::new(0.0, 1.0, s.v_theta);
                    let vmv = (v.transpose() * mass * v)[0];
                    assert!((s.modal_mass - vmv).abs() <= 1e-12 * vmv, "{vmv} {s:?}");
                }
            }
        }
    }

    /// The closed-form omega^2 at l_s is the nalgebra 3x3 eigen solve of Eq. 44 at l_s, and
    /// the mode shape is the solver's eigenvector (reduced problem, back-transformed).
    #[test]
    fn stretched_mode_agrees_with_the_eigen_solve_at_the_stretched_length() {
        let p = CraneParams::default();
        for (lo, m) in paper_range() {
            let s = sway_mode(&p, FrequencyModel::Elastic, lo, m);
            assert_eq!(s.length, stretched_length(&p, lo, m));
            let eig = eigenvalues(&p, s.length, m).unwrap();
            assert!(
                (eig[0] - s.omega_sq).abs() / s.omega_sq < 1e-10,
                "{lo} m {m} kg: eig {eig:?} vs {}",
                s.omega_sq
            );
            // Mode shape: the (phi, theta) block (delta decouples), M = L L^T.
            let (mass, stiff) = mass_stiffness(&p, s.length, m);
            let m2 = Matrix2::new(mass[(1, 1)], mass[(1, 2)], mass[(2, 1)], mass[(2, 2)]);
            let k2 = Matrix2::new(stiff[(1, 1)], stiff[(1, 2)], stiff[(2, 1)], stiff[(2, 2)]);
            let l = m2.cholesky().unwrap().l();
            let l_inv = l.try_inverse().unwrap();
            let red = l_inv * k2 * l_inv.transpose();
            let e = SymmetricEigen::new((red + red.transpose()) * 0.5);
            let i = if e.eigenvalues[0] < e.eigenvalues[1] {
                0
            } else {
                1
            };
            let v = l_inv.transpose() * e.eigenvectors.column(i);
            let v_theta = v[1] / v[0];
            assert!(
                (v_theta - s.v_theta).abs() < 1e-9 * (1.0 + v_theta.abs()),
                "{lo} m {m} kg: {v_theta} vs {}",
                s.v_theta
            );
        }
    }

    /// On the paper's crane (15..35 m, 20..80 t) the elastic coupling is 0.86..0.97 of the
    /// pendulum value w^2/g and mu is 0.97..1.23 m L^2 (heavy payloads: the differential rope
    /// stretch turns the payload WITH the sway, v_theta up to +0.47, where rigid ropes would
    /// give -a = -0.56). The stretched and unstretched forms differ by less than the relative
    /// stretch (at most 2.6 %, 80 t on 15 m).
    #[test]
    fn paper_crane_values_are_near_the_pendulum_and_the_two_elastic_forms_close() {
        let p = CraneParams::default();
        for (lo, m) in paper_range() {
            let [st, un] = ELASTIC.map(|model| sway_mode(&p, model, lo, m));
            for s in [st, un] {
                let ratio = s.coupling / (s.omega_sq / p.g);
                assert!((0.86..0.97).contains(&ratio), "{lo} {m}: b ratio {ratio}");
                let ratio = s.modal_mass / (m * s.length * s.length);
                assert!((0.97..1.235).contains(&ratio), "{lo} {m}: mu ratio {ratio}");
                assert!((-0.09..0.47).contains(&s.v_theta), "{lo} {m}: {s:?}");
            }
            assert!(st.length > un.length && st.period > un.period);
            let stretch = (st.length - lo) / lo;
            assert!((st.period / un.period - 1.0) < stretch, "{lo} {m}");
            assert!((st.coupling / un.coupling - 1.0).abs() < 2.0 * stretch);
        }
    }

    #[test]
    fn rigid_mode_is_eq1_with_the_linkage_shape() {
        let p = CraneParams::default();
        let s = sway_mode(&p, FrequencyModel::Rigid, 25.0, 50e3);
        assert_eq!(s.omega_sq, rigid_omega_sq(&p, 25.0));
        assert_eq!(s.length, 25.0);
        assert_eq!(s.v_theta, -p.a());
        assert!((s.coupling - s.omega_sq / p.g).abs() < 1e-15);
        // Independent of the mass apart from mu's factor m.
        let h = sway_mode(&p, FrequencyModel::Rigid, 25.0, 80e3);
        assert_eq!(h.period, s.period);
        assert!((h.modal_mass / s.modal_mass - 1.6).abs() < 1e-12);
    }

    /// A mode given by its oscillator has the period and w^2 the evaluated one would
    /// have for the same w, and is valid exactly when w, b and mu are positive.
    #[test]
    fn a_mode_given_by_its_oscillator_is_the_same_oscillator() {
        let p = CraneParams::default();
        let s = sway_mode(&p, FrequencyModel::Elastic, 25.0, 50e3);
        let given = SwayMode::from_oscillator(s.omega, s.coupling, s.modal_mass);
        assert_eq!(given.period, s.period);
        assert_eq!(given.action_scale(), s.action_scale());
        assert!(given.is_valid() && s.is_valid());
        assert!(given.length.is_nan() && given.v_theta.is_nan());
        assert!(!SwayMode::from_oscillator(-0.6, 0.04, 3e7).is_valid());
        assert!(!SwayMode::from_oscillator(f64::NAN, 1.0, 1.0).is_valid());
    }

    #[test]
    fn invalid_inputs_give_non_finite_values_not_a_panic() {
        let p = CraneParams::default();
        for model in FrequencyModel::ALL {
            for (lo, m) in [(f64::NAN, 3e4), (25.0, f64::NAN), (f64::INFINITY, 3e4)] {
                let s = sway_mode(&p, model, lo, m);
                let all_finite =
                    s.period.is_finite() && s.coupling.is_finite() && s.modal_mass.is_finite();
                assert!(!all_finite, "{model:?} {lo} {m}: {s:?}");
            }
        }
        let broken = CraneParams {
            k: 0.0,
            ..CraneParams::default()
        };
        let s = sway_mode(&broken, FrequencyModel::Elastic, 25.0, 3e4);
        assert!(!s.length.is_finite(), "{s:?}");
    }
}
