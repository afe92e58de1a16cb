//! What the controller derives from the sway mode beyond the mode itself: the effective
//! length L_e of the SSC law (a controller setting chooses it), and the longest period the
//! settings' ranges allow (it sizes the delay lines). The mode is `model::SwayMode` (Eq. 47
//! on the stretched ropes, the paper's literal Eq. 47, or Eq. 1, from `model::sway_mode`);
//! the controller evaluates it each cycle from the current cable length and the FILTERED
//! mass.

use crate::model::{rigid_omega_sq, CraneParams, FrequencyModel, SwayMode};

use super::settings::EffectiveLength;

/// The effective length L_e [m] of the law x_ref = x_op + kc L_e phi(t - tau), for `mode`
/// evaluated at cable length `lo` [m]: 1 / b, g / w^2 or the cable length itself.
pub fn effective_length(
    p: &CraneParams,
    length_choice: EffectiveLength,
    lo: f64,
    mode: &SwayMode,
) -> f64 {
    match length_choice {
        EffectiveLength::Modal => 1.0 / mode.coupling,
        EffectiveLength::Gravity => p.g / mode.omega_sq,
        EffectiveLength::Cable => lo,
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
    use crate::model::sway_mode;

    #[test]
    fn coupling_is_close_to_the_pendulum_value_and_matches_a_stiff_limit() {
        let p = CraneParams::default();
        for (lo, m) in [(15.0, 20e3), (25.0, 50e3), (35.0, 80e3)] {
            let s = sway_mode(&p, FrequencyModel::Elastic, lo, m);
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
        let s = sway_mode(&q, FrequencyModel::Elastic, 20.0, 30e3);
        assert!(
            (s.coupling * 20.0 - 1.0).abs() < 1e-3,
            "{}",
            s.coupling * 20.0
        );
        let l_e = effective_length(&q, EffectiveLength::Modal, 20.0, &s);
        assert!((l_e - 20.0).abs() < 0.02);
    }

    #[test]
    fn effective_length_is_the_chosen_one() {
        let p = CraneParams::default();
        let s = sway_mode(&p, FrequencyModel::Elastic, 25.0, 50e3);
        let l_e = |choice| effective_length(&p, choice, 25.0, &s);
        assert_eq!(l_e(EffectiveLength::Modal), 1.0 / s.coupling);
        assert_eq!(l_e(EffectiveLength::Gravity), p.g / s.omega_sq);
        assert_eq!(l_e(EffectiveLength::Cable), 25.0);
    }

    #[test]
    fn longest_period_covers_fig5() {
        let p = CraneParams::default();
        let t = longest_period(&p, 15.0, 35.0, 20e3, 80e3);
        // Fig. 5: about 11.8 s at 35 m for 50 t; heavier is slower.
        assert!(t > 11.8 && t < 13.5, "{t}");
        // The stretched ropes give the longest period of the three models: 35 m, 80 t.
        for model in FrequencyModel::ALL {
            let s = sway_mode(&p, model, 35.0, 80e3);
            assert!(s.period <= t, "{model:?}: {} > {t}", s.period);
        }
        let s = sway_mode(&p, FrequencyModel::Elastic, 35.0, 80e3);
        assert_eq!(s.period, t);
        assert!(s.length > 35.0 && s.modal_mass > 0.0);
    }
}
