//! The controller variants compared by `antisway simulate`: no control, input shapers tuned
//! with Eq. 1 or Eq. 47, SSC feedback with either frequency or sensorless, and SSC on top of
//! an Eq. 47 shaper.

use std::fmt;

use crate::control::{
    ControlError, Controller, ControllerSettings, FeedbackLaw, ShaperKind, ShaperTuning, Structure,
    SwaySource,
};
use crate::model::FrequencyModel;

use super::closed_loop::{self, Run};
use super::judged::Judged;
use crate::sim::plant::scenario::{Scenario, ScenarioError};

/// One controller configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variant {
    /// Operator demand straight to the drive.
    None,
    ZvEq1,
    ZvdEq1,
    ZvEq47,
    ZvdEq47,
    EiEq47,
    SscEq1,
    SscEq47,
    /// SSC with the sway estimated from the trolley motion even when a sensor is fitted.
    SscSensorless,
    /// SSC feedback on top of an Eq. 47 ZV shaper on the operator demand.
    SscZvEq47,
    /// SSC feedback on top of an Eq. 47 ZVD shaper on the operator demand.
    SscZvdEq47,
    /// Exactly the daemon's default controller (`ControllerSettings::default()`).
    Default,
    /// Two-degree-of-freedom: period-following UM-ZV feedforward, trolley tracking only.
    UmZvFeedforward,
    /// Two-degree-of-freedom: period-following UM-ZV + SSC on the model error.
    UmZvSscError,
    /// Two-degree-of-freedom: period-following UM-ZV + LQR on the model error.
    UmZvLqrError,
}

impl Variant {
    /// Every variant, in table order.
    pub const ALL: [Variant; 15] = [
        Variant::Default,
        Variant::None,
        Variant::ZvEq1,
        Variant::ZvdEq1,
        Variant::ZvEq47,
        Variant::ZvdEq47,
        Variant::EiEq47,
        Variant::SscEq1,
        Variant::SscEq47,
        Variant::SscSensorless,
        Variant::SscZvEq47,
        Variant::SscZvdEq47,
        Variant::UmZvFeedforward,
        Variant::UmZvSscError,
        Variant::UmZvLqrError,
    ];

    /// The name used on the command line, in tables and in file names.
    pub fn name(self) -> &'static str {
        match self {
            Variant::None => "none",
            Variant::ZvEq1 => "zv-eq1",
            Variant::ZvdEq1 => "zvd-eq1",
            Variant::ZvEq47 => "zv-eq47",
            Variant::ZvdEq47 => "zvd-eq47",
            Variant::EiEq47 => "ei-eq47",
            Variant::SscEq1 => "ssc-eq1",
            Variant::SscEq47 => "ssc-eq47",
            Variant::SscSensorless => "ssc-sensorless",
            Variant::SscZvEq47 => "ssc+zv-eq47",
            Variant::SscZvdEq47 => "ssc+zvd-eq47",
            Variant::Default => "default",
            Variant::UmZvFeedforward => "umzv-ff",
            Variant::UmZvSscError => "umzv+ssc-err",
            Variant::UmZvLqrError => "umzv+lqr-err",
        }
    }

    /// Parses a name as printed by [`Variant::name`].
    pub fn parse(name: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.name() == name.trim())
    }

    /// All names, comma-separated (for help and error messages).
    pub fn names() -> String {
        Variant::ALL.map(Variant::name).join(",")
    }
}

impl fmt::Display for Variant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Variant {
    /// The controller settings of this variant, starting from `base` (the tuned defaults
    /// unless told otherwise); `None` for the uncontrolled variant.
    pub fn settings(self, base: &ControllerSettings) -> Option<ControllerSettings> {
        let mut s = base.clone();
        let two_dof = |law: FeedbackLaw| {
            let mut t = base.clone();
            t.structure = Structure::TwoDof;
            t.feedback_law = law;
            t.shaper = ShaperKind::UmZv;
            t.frequency_model = FrequencyModel::Elastic;
            Some(t)
        };
        let (feedback, shaper, model) = match self {
            Variant::None => return None,
            Variant::Default => return Some(ControllerSettings::default()),
            Variant::UmZvFeedforward => return two_dof(FeedbackLaw::None),
            Variant::UmZvSscError => return two_dof(FeedbackLaw::Ssc),
            Variant::UmZvLqrError => return two_dof(FeedbackLaw::Lqr),
            Variant::ZvEq1 => (false, ShaperKind::Zv, FrequencyModel::Rigid),
            Variant::ZvdEq1 => (false, ShaperKind::Zvd, FrequencyModel::Rigid),
            Variant::ZvEq47 => (false, ShaperKind::Zv, FrequencyModel::Elastic),
            Variant::ZvdEq47 => (false, ShaperKind::Zvd, FrequencyModel::Elastic),
            Variant::EiEq47 => (false, ShaperKind::Ei, FrequencyModel::Elastic),
            Variant::SscEq1 => (true, ShaperKind::None, FrequencyModel::Rigid),
            Variant::SscEq47 | Variant::SscSensorless => {
                (true, ShaperKind::None, FrequencyModel::Elastic)
            }
            Variant::SscZvEq47 => (true, ShaperKind::Zv, FrequencyModel::Elastic),
            Variant::SscZvdEq47 => (true, ShaperKind::Zvd, FrequencyModel::Elastic),
        };
        s.structure = Structure::Classic;
        s.feedback = feedback;
        s.shaper = shaper;
        s.frequency_model = model;
        if !feedback {
            // A shaper alone is tuned to the open-loop sway frequency.
            s.shaper_tuning = ShaperTuning::OpenLoop;
        }
        if self == Variant::SscSensorless {
            s.sway_source = SwaySource::Estimate;
        }
        Some(s)
    }
}

/// Why a variant could not run.
#[derive(Debug, thiserror::Error)]
pub enum VariantError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("controller for variant {variant}: {source}")]
    Controller {
        variant: Variant,
        #[source]
        source: ControlError,
    },
}

/// Runs `scenario` with `variant` in the loop, the controller built from the tuned
/// default settings.
pub fn run_variant(scenario: &Scenario, variant: Variant) -> Result<Run, VariantError> {
    run_variant_with(scenario, variant, &ControllerSettings::default())
}

/// Runs `scenario` with `variant` in the loop, its settings derived from `base`.
pub fn run_variant_with(
    scenario: &Scenario,
    variant: Variant,
    base: &ControllerSettings,
) -> Result<Run, VariantError> {
    let Some(mut settings) = variant.settings(base) else {
        return Ok(closed_loop::run(scenario, None)?);
    };
    // The controller models the ramp this scenario's PLC runs.
    settings.operator_ramp = scenario.operator.ramp;
    let params = scenario.crane.params().map_err(ScenarioError::from)?;
    let c = Controller::new(params, settings, scenario.simulation.cycle_period)
        .map_err(|source| VariantError::Controller { variant, source })?;
    // Its inputs judged as the daemon judges them (the controller judges none itself).
    let mut c = Judged::new(c, params);
    Ok(closed_loop::run(scenario, Some(&mut c))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_settings_match_the_variant() {
        for v in Variant::ALL {
            assert_eq!(Variant::parse(v.name()), Some(v));
        }
        assert_eq!(Variant::parse("zv"), None);
        let base = ControllerSettings::default();
        assert!(Variant::None.settings(&base).is_none());
        let zv1 = Variant::ZvEq1.settings(&base).unwrap();
        assert!(!zv1.feedback && zv1.shaper == ShaperKind::Zv);
        assert_eq!(zv1.frequency_model, FrequencyModel::Rigid);
        assert_eq!(zv1.shaper_tuning, ShaperTuning::OpenLoop);
        let ssc = Variant::SscEq47.settings(&base).unwrap();
        assert!(ssc.feedback && ssc.shaper == ShaperKind::None);
        assert_eq!(ssc.sway_source, SwaySource::Auto);
        let est = Variant::SscSensorless.settings(&base).unwrap();
        assert_eq!(est.sway_source, SwaySource::Estimate);
        let both = Variant::SscZvdEq47.settings(&base).unwrap();
        assert!(both.feedback && both.shaper == ShaperKind::Zvd);
        assert_eq!(both.shaper_tuning, base.shaper_tuning);
        assert_eq!(both.gain, base.gain);
    }
}
