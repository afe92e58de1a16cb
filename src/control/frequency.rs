//! The sway frequency in use this cycle: Eq. 47 on the stretched ropes (or the paper's
//! literal Eq. 47, or Eq. 1) from the current cable length and the FILTERED mass, plus what
//! the law and the observer derive from it (period, the trolley-acceleration coupling b, the
//! modal mass, the effective length L_e). The physics is `model::sway_modal`.

use crate::model::{rigid_omega_sq, sway_modal, CraneParams, FrequencyModel};

use super::settings::EffectiveLength;

/// Everything the cycle needs to know about the sway mode at one operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwayMode {
    /// Angular frequency w [rad/s] of the model in use.
    pub omega: f64,
    /// Period T = 2 pi / w [s].
    pub period: f64,
    /// Coupling b of the single-mode model phi'' + w^2 phi = -b a_trolley [1/m].
    pub coupling: f64,
    /// Modal mass mu of that single-mode model [kg m^2] (`model::SwayModal::modal_mass`):
    /// while hoisting, mu phi' is the quantity to keep continuous.
    pub modal_mass: f64,
    /// Rope length the frequency model evaluated [m]: stretched l_s for `Elastic`, lo
    /// otherwise.
    pub length: f64,
    /// Effective length L_e [m] of the law x_ref = x_op + kc L_e phi(t - tau).
    pub effective_length: f64,
    /// Eq. 1 frequency at the same cable length [rad/s], for comparison outputs.
    pub rigid_omega: f64,
}

impl SwayMode {
    /// The single-mode model's parameters.
    pub fn params(&self) -> super::modal::ModeParams {
        super::modal::ModeParams {
            omega: self.omega,
            coupling: self.coupling,
            modal_mass: self.modal_mass,
        }
    }
}

/// The sway mode at cable length `lo` [m] and mass `m` [kg]. Callers pass an operating
/// point already checked against the settings' ranges; the result is then finite.
pub fn sway_mode(
    p: &CraneParams,
    model: FrequencyModel,
    length_choice: EffectiveLength,
    lo: f64,
    m: f64,
) -> SwayMode {
    let rigid_sq = rigid_omega_sq(p, lo);
    let modal = sway_modal(p, model, lo, m);
    let (omega_sq, coupling) = (modal.omega_sq, modal.coupling);
    let effective_length = match length_choice {
        EffectiveLength::Modal => 1.0 / coupling,
        EffectiveLength::Gravity => p.g / omega_sq,
        EffectiveLength::Cable => lo,
    };
    SwayMode {
        omega: modal.omega,
        period: modal.period,
        coupling,
        modal_mass: modal.modal_mass,
        length: modal.length,
        effective_length,
        rigid_omega: rigid_sq.sqrt(),
    }
}

/// The longest sway period any operating point within the ranges can have [s], over all
/// three frequency models: sizes the delay lines. The period grows with length and (Eq. 47)
/// with mass, so the corners suffice; a few interior points guard against a non-monotone
/// case.
pub fn longest_period(p: &CraneParams, lo_min: f64, lo_max: f64, m_min: f64, m_max: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..=8 {
        let lo = lo_min + (lo_max - lo_min) * f64::from(i) / 8.0;
        let rigid = rigid_omega_sq(p, lo);
        worst = worst.max(std::f64::consts::TAU / rigid.sqrt());
        for j in 0..=8 {
            let m = m_min + (m_max - m_min) * f64::from(j) / 8.0;
            for model in [FrequencyModel::Elastic, FrequencyModel::ElasticUnstretched] {
                let el = model.omega_sq(p, lo, m);
                worst = worst.max(std::f64::consts::TAU / el.sqrt());
            }
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coupling_is_close_to_the_pendulum_value_and_matches_a_stiff_limit() {
        let p = CraneParams::default();
        for (lo, m) in [(15.0, 20e3), (25.0, 50e3), (35.0, 80e3)] {
            let s = sway_mode(&p, FrequencyModel::Elastic, EffectiveLength::Modal, lo, m);
            let pend = s.omega * s.omega / p.g;
            let ratio = s.coupling / pend;
            assert!(
                (0.8..1.2).contains(&ratio),
                "lo {lo} m {m}: b / (w^2/g) = {ratio}"
            );
        }
        // A point mass on a very stiff single cable (d = w -> reeving a = 0 is not allowed,
        // use tiny R and J): b -> 1 / lo.
        let q = CraneParams {
            r: 1e-4,
            gyration_radius: 1e-4,
            d: 1.0001,
            w: 1.0,
            k: 1e12,
            ..CraneParams::default()
        };
        let s = sway_mode(
            &q,
            FrequencyModel::Elastic,
            EffectiveLength::Modal,
            20.0,
            30e3,
        );
        assert!(
            (s.coupling * 20.0 - 1.0).abs() < 1e-3,
            "{}",
            s.coupling * 20.0
        );
        assert!((s.effective_length - 20.0).abs() < 0.02);
    }

    #[test]
    fn longest_period_covers_fig5() {
        let p = CraneParams::default();
        let t = longest_period(&p, 15.0, 35.0, 20e3, 80e3);
        // Fig. 5: about 11.8 s at 35 m for 50 t; heavier is slower.
        assert!(t > 11.8 && t < 13.5, "{t}");
        // The stretched ropes give the longest period of the three models: 35 m, 80 t.
        for model in FrequencyModel::ALL {
            let s = sway_mode(&p, model, EffectiveLength::Modal, 35.0, 80e3);
            assert!(s.period <= t, "{model:?}: {} > {t}", s.period);
        }
        let s = sway_mode(
            &p,
            FrequencyModel::Elastic,
            EffectiveLength::Modal,
            35.0,
            80e3,
        );
        assert_eq!(s.period, t);
        assert!(s.length > 35.0 && s.modal_mass > 0.0);
    }
}
