//! Closed-form frequencies: Eq. 1 (rigid-link sway), Eq. 46 (cable stretch) and Eq. 47
//! (sway with elastic cables). All return omega^2 [rad^2/s^2]; [`Frequencies`] converts.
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
    /// Eq. 47: elastic cables, depends on cable length AND suspended mass.
    #[default]
    Elastic,
    /// Eq. 1: inextensible cables, depends on cable length only.
    Rigid,
}

impl FrequencyModel {
    /// omega^2 of the sway mode under this model.
    pub fn omega_sq(self, p: &CraneParams, lo: f64, m: f64) -> f64 {
        match self {
            FrequencyModel::Elastic => elastic_omega_sq(p, lo, m),
            FrequencyModel::Rigid => rigid_omega_sq(p, lo),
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

/// Eq. 47: omega^2 of the sway mode with elastic cables, the smaller root of
/// det(K2 - lambda M2) = 0, in the form 2C / (B + sqrt(B^2 - 4AC)) that stays accurate
/// as J -> 0 (where A -> 0 and the textbook form cancels catastrophically).
#[inline]
pub fn elastic_omega_sq(p: &CraneParams, lo: f64, m: f64) -> f64 {
    let [m_pp, m_pt, m_tt, k_pp, k_pt, k_tt] = sway_blocks(p, lo, m);
    let a = m * p.inertia(m) * lo * lo; // = M_pp M_tt - M_pt^2, computed without cancellation
    let b = k_pp * m_tt + k_tt * m_pp - 2.0 * k_pt * m_pt;
    let c = k_pp * k_tt - k_pt * k_pt;
    let disc = (b * b - 4.0 * a * c).max(0.0);
    2.0 * c / (b + disc.sqrt())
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
}
