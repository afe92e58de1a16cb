use thiserror::Error;

use crate::model::ModelError;

/// Why a study case could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StudyError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("study setting {name} = {value} is not usable: {why}")]
    Setting {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error(
        "no {what} peak between {lo_hz} Hz and {hi_hz} Hz in the response at {length} m, {mass} kg"
    )]
    NoPeak {
        what: &'static str,
        lo_hz: f64,
        hi_hz: f64,
        length: f64,
        mass: f64,
    },
    #[error(
        "the simulation at {length} m, {mass} kg produced a non-finite state (step too large?)"
    )]
    Diverged { length: f64, mass: f64 },
}
