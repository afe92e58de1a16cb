//! The anti-sway controller: SSC delayed position feedback retuned every cycle from Eq. 47,
//! optional input shaping of the operator demand, limits and modes.
//!
//! Pure Rust: no tokio, no sockets, no clocks. `Controller::step(inputs, dt)` is the whole
//! per-cycle computation, the same in the offline simulator, the tests and the daemon.
//! See `docs/control.md` (derivation) and `docs/tuning.md` (the defaults).
//!
//! The modules by job, so that a change to one job is read in one place: [`sense`] (what the
//! sensors say, filtered and checked), [`feedforward`] (the command that does the move, from
//! the demand and the model), [`feedback`] (the correction from what was measured, and its
//! bounds), [`law`] (how the two make one command). What every job uses stays here: the
//! [`controller`] that runs them in order, its [`io`] and [`settings`], the [`modes`], the
//! [`limits`] applied last, what the cycle derives from the sway mode ([`frequency`]) and the
//! oscillator that steps it ([`modal`]; the mode itself is one record, `model::SwayMode`),
//! and path mode ([`path`]), which drives the controller from outside.

pub mod controller;
pub mod feedback;
pub mod feedforward;
pub mod frequency;
pub mod io;
pub mod law;
pub mod limits;
pub mod modal;
pub mod modes;
pub mod path;
pub mod sense;
pub mod settings;

pub use controller::{ControlError, Controller};
pub use io::{ControllerInputs, ControllerOutputs, FaultReason, Mode, Status};
pub use settings::{
    AuthoritySettings, ControllerSettings, EffectiveLength, FeedbackLaw, Limits,
    MassFilterSettings, ObserverSettings, PositioningSettings, SettingError, ShaperKind,
    ShaperTuning, Structure, SwaySource, TrackingSettings,
};
