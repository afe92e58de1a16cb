//! The cases of the paper's Figs. 4, 5 and 6 and the computation of one case: pulse run,
//! spectra, peaks, and the closed-form frequencies beside them (Eq. 47 as published, Eq. 47
//! on the stretched ropes, Eq. 1, Eq. 46).

use serde::Serialize;

use super::error::StudyError;
use super::fft::Spectrum;
use super::pulse::{pulse_response, PulseSpec};
use crate::model::{
    elastic_omega_sq, rigid_omega_sq, stretch_omega_sq, stretched_elastic_omega_sq,
    stretched_length, CraneParams, Frequencies,
};

/// Which figure of the paper a case belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Figure {
    /// Spectra at 25 m for 30 t and 80 t.
    Fig4,
    /// Period vs cable length, 50 t, 15..35 m.
    Fig5,
    /// Period vs mass, 30 m, 20..80 t.
    Fig6,
}

impl Figure {
    pub fn name(self) -> &'static str {
        match self {
            Figure::Fig4 => "fig4",
            Figure::Fig5 => "fig5",
            Figure::Fig6 => "fig6",
        }
    }
}

/// One operating point to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Case {
    pub figure: Figure,
    /// Unstretched cable length [m].
    pub length: f64,
    /// Suspended mass [kg].
    pub mass: f64,
}

/// The paper's cases: Fig. 4 (25 m; 30 t, 80 t), Fig. 5 (50 t; 15, 17.5, ..., 35 m),
/// Fig. 6 (30 m; 20, 30, ..., 80 t). 18 runs.
pub fn paper_cases() -> Vec<Case> {
    let mut v = vec![
        Case {
            figure: Figure::Fig4,
            length: 25.0,
            mass: 30e3,
        },
        Case {
            figure: Figure::Fig4,
            length: 25.0,
            mass: 80e3,
        },
    ];
    v.extend((0..=8).map(|i| Case {
        figure: Figure::Fig5,
        length: 15.0 + 2.5 * i as f64,
        mass: 50e3,
    }));
    v.extend((0..=6).map(|i| Case {
        figure: Figure::Fig6,
        length: 30.0,
        mass: 20e3 + 10e3 * i as f64,
    }));
    v
}

/// How every case is run and analysed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudySettings {
    pub pulse: PulseSpec,
    /// Zero-padding factor of the FFT (the record is padded to >= pad x its length).
    pub pad: usize,
    /// Sway peak search band [Hz]: covers pendulum lengths from about 1 m to 600 m.
    pub sway_band: (f64, f64),
    /// Stretch peak search band, as fractions of the Eq. 46 frequency.
    pub stretch_band: (f64, f64),
    /// Spectrum kept in the result up to this frequency [Hz] (Fig. 4 plots).
    pub spectrum_max_hz: f64,
}

impl Default for StudySettings {
    fn default() -> Self {
        Self {
            pulse: PulseSpec::default(),
            pad: 8,
            sway_band: (0.02, 0.5),
            stretch_band: (0.6, 1.4),
            spectrum_max_hz: 2.0,
        }
    }
}

/// What one case gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseResult {
    pub case: Case,
    /// Sway peak of the simulated lateral response x - u [Hz].
    pub sway_sim_hz: f64,
    /// Eq. 47 sway frequency as published, at the unstretched length [Hz].
    pub sway_eq47_hz: f64,
    /// Eq. 47 sway frequency on the statically stretched ropes [Hz].
    pub sway_eq47_stretched_hz: f64,
    /// The statically stretched rope length l_s that the stretched Eq. 47 uses [m].
    pub stretched_length: f64,
    /// Eq. 1 sway frequency [Hz].
    pub sway_eq1_hz: f64,
    /// Stretch peak of the simulated vertical response [Hz].
    pub stretch_sim_hz: f64,
    /// Eq. 46 stretch frequency [Hz].
    pub stretch_eq46_hz: f64,
    /// Lateral amplitude spectrum up to `spectrum_max_hz` (frequency [Hz], amplitude [m]).
    #[serde(skip)]
    pub lateral_spectrum: Vec<(f64, f64)>,
    /// Vertical amplitude spectrum up to `spectrum_max_hz` (frequency [Hz], amplitude [m]).
    #[serde(skip)]
    pub vertical_spectrum: Vec<(f64, f64)>,
}

/// Signed period error of `model_hz` against the simulated `sim_hz`, in percent of the
/// simulated period: (T_model - T_sim) / T_sim * 100.
pub fn period_error_pct(model_hz: f64, sim_hz: f64) -> f64 {
    (sim_hz / model_hz - 1.0) * 100.0
}

impl CaseResult {
    pub fn sway_sim_period(&self) -> f64 {
        1.0 / self.sway_sim_hz
    }
    pub fn sway_eq47_period(&self) -> f64 {
        1.0 / self.sway_eq47_hz
    }
    pub fn sway_eq47_stretched_period(&self) -> f64 {
        1.0 / self.sway_eq47_stretched_hz
    }
    pub fn sway_eq1_period(&self) -> f64 {
        1.0 / self.sway_eq1_hz
    }
    /// Eq. 47 (as published, unstretched) period error against the simulation [%].
    pub fn eq47_error_pct(&self) -> f64 {
        period_error_pct(self.sway_eq47_hz, self.sway_sim_hz)
    }
    /// Stretched Eq. 47 period error against the simulation [%].
    pub fn eq47_stretched_error_pct(&self) -> f64 {
        period_error_pct(self.sway_eq47_stretched_hz, self.sway_sim_hz)
    }
    /// Eq. 1 period error against the simulation [%].
    pub fn eq1_error_pct(&self) -> f64 {
        period_error_pct(self.sway_eq1_hz, self.sway_sim_hz)
    }
    /// Eq. 46 stretch frequency error against the simulated stretch peak [%].
    pub fn eq46_error_pct(&self) -> f64 {
        (self.stretch_eq46_hz / self.stretch_sim_hz - 1.0) * 100.0
    }
}

/// Simulates and analyses one case.
pub fn run_case(
    params: &CraneParams,
    case: Case,
    settings: &StudySettings,
) -> Result<CaseResult, StudyError> {
    let (lo, m) = (case.length, case.mass);
    let resp = pulse_response(params, lo, m, &settings.pulse)?;
    let lateral = Spectrum::of(&resp.lateral, resp.dt, settings.pad);
    let vertical = Spectrum::of(&resp.vertical, resp.dt, settings.pad);
    let stretch_eq46_hz = Frequencies::from_omega_sq(stretch_omega_sq(params, m)).hz;
    let no_peak = |what, lo_hz, hi_hz| StudyError::NoPeak {
        what,
        lo_hz,
        hi_hz,
        length: lo,
        mass: m,
    };
    let (s0, s1) = settings.sway_band;
    let sway = lateral
        .peak_in(s0, s1)
        .ok_or_else(|| no_peak("sway", s0, s1))?;
    let (t0, t1) = (
        settings.stretch_band.0 * stretch_eq46_hz,
        settings.stretch_band.1 * stretch_eq46_hz,
    );
    let stretch = vertical
        .peak_in(t0, t1)
        .ok_or_else(|| no_peak("stretch", t0, t1))?;
    Ok(CaseResult {
        case,
        sway_sim_hz: sway.hz,
        sway_eq47_hz: Frequencies::from_omega_sq(elastic_omega_sq(params, lo, m)).hz,
        sway_eq47_stretched_hz: Frequencies::from_omega_sq(stretched_elastic_omega_sq(
            params, lo, m,
        ))
        .hz,
        stretched_length: stretched_length(params, lo, m),
        sway_eq1_hz: Frequencies::from_omega_sq(rigid_omega_sq(params, lo)).hz,
        stretch_sim_hz: stretch.hz,
        stretch_eq46_hz,
        lateral_spectrum: lateral.points(settings.spectrum_max_hz),
        vertical_spectrum: vertical.points(settings.spectrum_max_hz),
    })
}
