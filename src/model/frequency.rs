//! Closed-form frequencies: Eq. 1 (rigid-link sway), Eq. 46 (cable stretch) and Eq. 47
//! (sway with elastic cables), the latter both as published (at the unstretched length lo)
//! and on the statically stretched ropes. All return omega^2 [rad^2/s^2]; [`Frequencies`]
//! converts.
//!
//! These functions do no validation (they run every control cycle); callers check the
//! operating point once with [`CraneParams::check_operating_point`]. Outside the valid
//! range they return a non-finite or non-positive number, never panic.

use serde::{Deserialize, Serialize};

use super::params::CraneParams;

/// Which formula gives the sway frequency.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FrequencyModel {
    /// Eq. 47 evaluated on the statically stretched ropes ([`stretched_elastic_omega_sq`]):
    /// depends on cable length AND suspended mass. The default: against the nonlinear model
    /// it is several times closer than the paper's literal Eq. 47 (docs/model.md).
    #[default]
    Elastic,
    /// Eq. 47 exactly as published, at the unstretched length lo ([`elastic_omega_sq`]).
    ElasticUnstretched,
    /// Eq. 1: inextensible cables, depends on cable length only.
    Rigid,
}

impl FrequencyModel {
    /// Every model, in the order the comparison outputs list them.
    pub const ALL: [FrequencyModel; 3] = [
        FrequencyModel::ElasticUnstretched,
        FrequencyModel::Elastic,
        FrequencyModel::Rigid,
    ];

    /// omega^2 of the sway mode under this model.
    #[inline]
    pub fn omega_sq(self, p: &CraneParams, lo: f64, m: f64) -> f64 {
        match self {
            FrequencyModel::Elastic => stretched_elastic_omega_sq(p, lo, m),
            FrequencyModel::ElasticUnstretched => elastic_omega_sq(p, lo, m),
            FrequencyModel::Rigid => rigid_omega_sq(p, lo),
        }
    }

    /// The rope length this model puts into its formula [m]: the statically stretched
    /// length l_s for [`FrequencyModel::Elastic`], the unstretched `lo` otherwise.
    #[inline]
    pub fn length(self, p: &CraneParams, lo: f64, m: f64) -> f64 {
        match self {
            FrequencyModel::Elastic => stretched_length(p, lo, m),
            FrequencyModel::ElasticUnstretched | FrequencyModel::Rigid => lo,
        }
    }

    /// The settings/serde name (`"elastic"`, `"elastic_unstretched"`, `"rigid"`).
    pub fn name(self) -> &'static str {
        match self {
            FrequencyModel::Elastic => "elastic",
            FrequencyModel::ElasticUnstretched => "elastic_unstretched",
            FrequencyModel::Rigid => "rigid",
        }
    }
}

/// Eq. 1: omega^2 = g (lo + a^2 R) / (lo - a R)^2.
#[inline]
pub fn rigid_omega_sq(p: &CraneParams, lo: f64) -> f64 {
    let a = p.a();
    let den = lo - a * p.r;
    p.g * (lo + a * a * p.r) / (den * den)
}

/// Eq. 46: omega^2 of the stretch (bounce) mode, 2k / m.
#[inline]
pub fn stretch_omega_sq(p: &CraneParams, m: f64) -> f64 {
    2.0 * p.k / m
}

/// The (phi, theta) blocks of the linear model's mass and stiffness matrices (Eq. 44):
/// returns (M_pp, M_pt, M_tt, K_pp, K_pt, K_tt).
#[inline]
pub fn sway_blocks(p: &CraneParams, lo: f64, m: f64) -> [f64; 6] {
    let a = p.a();
    let w2 = p.w * p.w;
    let j = p.inertia(m);
    [
        m * lo * lo,
        m * p.r * lo,
        m * p.r * p.r + j,
        m * p.g * lo + p.k * w2 * a * a / 2.0,
        p.k * w2 * a / 2.0,
        m * p.g * p.r + p.k * w2 / 2.0,
    ]
}

/// Eq. 47 as published: omega^2 of the sway mode with elastic cables at the UNSTRETCHED
/// length `lo`, the smaller root of det(K2 - lambda M2) = 0, in the form
/// 2C / (B + sqrt(B^2 - 4AC)) that stays accurate as J -> 0 (where A -> 0 and the textbook
/// form cancels catastrophically). Pass another length to evaluate Eq. 47 there (this is how
/// [`stretched_elastic_omega_sq`] uses it).
#[inline]
pub fn elastic_omega_sq(p: &CraneParams, lo: f64, m: f64) -> f64 {
    let (b, c, root) = sway_quadratic(p, lo, m);
    2.0 * c / (b + root)
}

/// B, C and sqrt(B^2 - 4AC) of A lambda^2 - B lambda + C = 0 on the (phi, theta) block at
/// rope length `l` (docs/model.md); A = m J l^2 = M_pp M_tt - M_pt^2, computed without
/// cancellation. Both roots come from here: the sway mode (Eq. 47) and the rotation mode.
#[inline]
fn sway_quadratic(p: &CraneParams, l: f64, m: f64) -> (f64, f64, f64) {
    let [m_pp, m_pt, m_tt, k_pp, k_pt, k_tt] = sway_blocks(p, l, m);
    let a = m * p.inertia(m) * l * l;
    let b = k_pp * m_tt + k_tt * m_pp - 2.0 * k_pt * m_pt;
    let c = k_pp * k_tt - k_pt * k_pt;
    (b, c, (b * b - 4.0 * a * c).max(0.0).sqrt())
}

/// omega^2 of the payload's rotation mode with elastic cables on the statically stretched
/// ropes: the LARGER root of the same det(K2 - lambda M2) = 0 whose smaller root is Eq. 47,
/// from lambda_phi lambda_theta = C / A. Not used for the sway; the observer notches it out
/// of the sensor's innovation (the sensor sees it, the single-mode model does not). Non-finite
/// for invalid inputs, like the other closed forms.
#[inline]
pub fn rotation_omega_sq(p: &CraneParams, lo: f64, m: f64) -> f64 {
    let l = stretched_length(p, lo, m);
    let (b, _, root) = sway_quadratic(p, l, m);
    (b + root) / (2.0 * m * p.inertia(m) * l * l)
}

/// Newton steps of [`stretched_length`] at most. From z = lo the iteration converges
/// monotonically after its first step (the rope force is convex and increasing in z, see
/// [`stretched_length`]); over 1e5..1e8 N/m, 1..150 t, 3..80 m it is at the root to 1e-12
/// relative after 3 steps (test below), so the bound never truncates a valid case.
pub const STRETCH_MAX_ITERATIONS: usize = 5;

/// Length [m] of one hoist rope stretched by its share of the static load.
///
/// In the static equilibrium the payload hangs straight below the trolley and each rope spans
/// a horizontal offset c = (d - w)/2 between its trolley and spreader sheaves and some vertical
/// extent z. A rope of unstretched length `lo` stretched to l = sqrt(c^2 + z^2) pulls with
/// k (l - lo); its vertical component carries half the weight:
///
/// ```text
/// f(z)  = k (l - lo) z / l - m g / 2 = 0
/// f'(z) = k (z^2 / l^2 + (l - lo) c^2 / l^3)
/// ```
///
/// Solved by Newton from z = lo. k (l - lo) z / l = k (z - lo z / l) is increasing and convex
/// in z wherever the rope is taut (z / l is concave), so the first step lands at or beyond the
/// root and the following steps descend onto it monotonically: a small bound on the steps is
/// enough and nothing can oscillate. The step is written with one division,
/// dz = (e z - s l) l^2 / (z^2 l + e c^2) with e = l - lo and s = m g / (2k). It stops once a
/// step is below 1e-9 z: Newton's error after such a step is of order its square (relative
/// 1e-18 here; the curvature of f is tiny since c << z), far below rounding.
///
/// Runs every control cycle, hence no validation: for invalid inputs (k <= 0, non-finite
/// values) the result is non-finite, never a panic, like the other closed forms.
#[inline]
pub fn stretched_length(p: &CraneParams, lo: f64, m: f64) -> f64 {
    let c = 0.5 * (p.d - p.w);
    let c2 = c * c;
    let s = 0.5 * m * p.g / p.k;
    let mut z = lo;
    for _ in 0..STRETCH_MAX_ITERATIONS {
        let l = (c2 + z * z).sqrt();
        let e = l - lo;
        let dz = (e * z - s * l) * l * l / (z * z * l + e * c2);
        z -= dz;
        // Converged, or the inputs were invalid (NaN): stop either way.
        if dz.abs() <= 1e-9 * z.abs() || dz.is_nan() {
            break;
        }
    }
    (c2 + z * z).sqrt()
}

/// Eq. 47 on the statically stretched ropes: [`elastic_omega_sq`] at
/// l_s = [`stretched_length`] instead of lo.
///
/// Eq. 44 linearises about a geometry whose rope length is lo; under the load the ropes are
/// longer by about m g / (2k) (0.25 m at 50 t), and the pendulum with them. Using l_s for the
/// geometry removes most of the remaining gap to the nonlinear model (measured by `antisway
/// study`, table in docs/model.md).
#[inline]
pub fn stretched_elastic_omega_sq(p: &CraneParams, lo: f64, m: f64) -> f64 {
    elastic_omega_sq(p, stretched_length(p, lo, m), m)
}

/// A frequency in the three units people ask for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Frequencies {
    /// Angular frequency [rad/s].
    pub omega: f64,
    /// Frequency [Hz].
    pub hz: f64,
    /// Period [s].
    pub period: f64,
}

impl Frequencies {
    /// From omega^2 [rad^2/s^2].
    pub fn from_omega_sq(omega_sq: f64) -> Self {
        let omega = omega_sq.sqrt();
        Self {
            omega,
            hz: omega / std::f64::consts::TAU,
            period: std::f64::consts::TAU / omega,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_fig4_frequencies_at_25m() {
        let p = CraneParams::default();
        let f30 = Frequencies::from_omega_sq(elastic_omega_sq(&p, 25.0, 30e3)).hz;
        let f80 = Frequencies::from_omega_sq(elastic_omega_sq(&p, 25.0, 80e3)).hz;
        assert!((f30 - 0.102).abs() / 0.102 < 0.02, "30 t: {f30}");
        assert!((f80 - 0.100).abs() / 0.100 < 0.02, "80 t: {f80}");
        assert!(
            f80 < f30,
            "heavier payload sways slower with elastic cables"
        );
    }

    /// The rotation mode is the largest eigenvalue of the linear model at the stretched
    /// length (the stretch mode decouples), about 1.28 Hz at 50 t whatever the rope length.
    #[test]
    fn rotation_mode_is_the_linear_models_top_eigenvalue() {
        let p = CraneParams::default();
        for (lo, m) in [(15.0, 20e3), (25.0, 50e3), (35.0, 80e3), (12.0, 80e3)] {
            let ours = rotation_omega_sq(&p, lo, m);
            let eig = crate::model::linear::eigenvalues(&p, stretched_length(&p, lo, m), m)
                .map(|e| e[2])
                .unwrap_or(f64::NAN);
            assert!(
                (ours - eig).abs() <= 1e-9 * eig,
                "{lo} m {m} kg: {ours} vs {eig}"
            );
            assert!(ours > 10.0 * stretched_elastic_omega_sq(&p, lo, m));
        }
        for lo in [15.0, 25.0, 35.0] {
            let hz = rotation_omega_sq(&p, lo, 50e3).sqrt() / std::f64::consts::TAU;
            assert!((1.26..1.30).contains(&hz), "{lo} m: {hz} Hz");
        }
    }

    /// The Newton solution satisfies the static balance of one rope to rounding, matches
    /// the nonlinear model's own equilibrium (solved there independently, to 1e-14), and
    /// the stretch is close to the straight-rope estimate m g / (2k).
    #[test]
    fn stretched_length_is_the_static_equilibrium_of_one_rope() {
        use crate::model::NonlinearModel;
        let p = CraneParams::default();
        let c = 0.5 * (p.d - p.w);
        for lo in [5.0, 15.0, 25.0, 35.0, 60.0] {
            for m in [1e3, 20e3, 50e3, 80e3, 150e3] {
                let l = stretched_length(&p, lo, m);
                let z = (l * l - c * c).sqrt();
                let balance = p.k * (l - lo) * z / l;
                let half_weight = 0.5 * m * p.g;
                assert!(
                    (balance - half_weight).abs() <= 1e-9 * half_weight,
                    "{lo} m {m} kg: {balance} vs {half_weight}"
                );
                let eq = NonlinearModel::new(p, m).unwrap().equilibrium(0.0, lo);
                let z_nl = -(eq.y + p.r);
                assert!(
                    (z - z_nl).abs() < 1e-12 * lo,
                    "{lo} m {m} kg: {z} vs {z_nl}"
                );
                let straight = m * p.g / (2.0 * p.k);
                let stretch = l - lo;
                assert!(
                    (stretch / straight - 1.0).abs() < 1e-2,
                    "{lo} m {m} kg: {stretch} vs {straight}"
                );
            }
        }
    }

    /// Newton from z = lo: after at most 3 steps the iterate is at the root to 1e-12
    /// relative over a wide range (rope stiffness 1e5..1e8 N/m, 1..150 t, 3..80 m), so the
    /// bound STRETCH_MAX_ITERATIONS never truncates a valid case.
    #[test]
    fn three_newton_steps_suffice_over_a_wide_range() {
        for k in [1e5, 1e6, 1e7, 1e8] {
            let p = CraneParams {
                k,
                ..CraneParams::default()
            };
            let c = 0.5 * (p.d - p.w);
            for lo in [3.0, 10.0, 25.0, 80.0] {
                for m in [1e3, 30e3, 150e3] {
                    let half_weight = 0.5 * m * p.g;
                    let mut z = lo;
                    for _ in 0..3 {
                        let l = (c * c + z * z).sqrt();
                        let f = k * (l - lo) * z / l - half_weight;
                        z -= f / (k * (z * z + (l - lo) * c * c / l) / (l * l));
                    }
                    let three = (c * c + z * z).sqrt();
                    let full = stretched_length(&p, lo, m);
                    assert!(
                        (three - full).abs() <= 1e-12 * full,
                        "k {k} lo {lo} m {m}: {three} vs {full}"
                    );
                }
            }
        }
    }

    #[test]
    fn stretched_eq47_is_eq47_at_the_stretched_length_and_slower() {
        let p = CraneParams::default();
        for (lo, m) in [(15.0, 20e3), (25.0, 50e3), (35.0, 80e3)] {
            let ls = stretched_length(&p, lo, m);
            assert!(ls > lo);
            let s = stretched_elastic_omega_sq(&p, lo, m);
            assert_eq!(s, elastic_omega_sq(&p, ls, m));
            assert!(s < elastic_omega_sq(&p, lo, m));
            assert_eq!(FrequencyModel::Elastic.omega_sq(&p, lo, m), s);
            assert_eq!(FrequencyModel::Elastic.length(&p, lo, m), ls);
            assert_eq!(FrequencyModel::ElasticUnstretched.length(&p, lo, m), lo);
        }
        // Fig. 4 at 25 m still reads 0.102 / 0.100 Hz within 2 %.
        let f30 = Frequencies::from_omega_sq(stretched_elastic_omega_sq(&p, 25.0, 30e3)).hz;
        let f80 = Frequencies::from_omega_sq(stretched_elastic_omega_sq(&p, 25.0, 80e3)).hz;
        assert!((f30 - 0.102).abs() / 0.102 < 0.02, "30 t: {f30}");
        assert!((f80 - 0.100).abs() / 0.100 < 0.02, "80 t: {f80}");
    }

    #[test]
    fn invalid_inputs_give_non_finite_stretch_not_a_panic() {
        let p = CraneParams::default();
        let zero_k = CraneParams { k: 0.0, ..p };
        assert!(!stretched_length(&zero_k, 25.0, 3e4).is_finite());
        assert!(!stretched_length(&p, f64::NAN, 3e4).is_finite());
        assert!(!stretched_length(&p, 25.0, f64::NAN).is_finite());
        assert!(!stretched_length(&p, f64::INFINITY, 3e4).is_finite());
        assert!(!stretched_elastic_omega_sq(&zero_k, 25.0, 3e4).is_finite());
    }

    #[test]
    fn serde_names_of_the_three_models() {
        for (model, name) in [
            (FrequencyModel::Elastic, "elastic"),
            (FrequencyModel::ElasticUnstretched, "elastic_unstretched"),
            (FrequencyModel::Rigid, "rigid"),
        ] {
            assert_eq!(model.name(), name);
            assert_eq!(
                serde_json::to_string(&model).unwrap(),
                format!("\"{name}\"")
            );
            let back: FrequencyModel = serde_json::from_str(&format!("\"{name}\"")).unwrap();
            assert_eq!(back, model);
        }
        assert_eq!(FrequencyModel::default(), FrequencyModel::Elastic);
    }
}
