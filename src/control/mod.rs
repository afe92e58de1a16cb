//! The anti-sway controller: SSC delayed position feedback retuned every cycle from Eq. 47,
//! optional input shaping of the operator demand, limits and modes.
//!
//! Pure Rust: no tokio, no sockets, no clocks. `Controller::step(inputs, dt)` is the whole
//! per-cycle computation, the same in the offline simulator, the tests and the daemon.
//! See `docs/control.md` (derivation) and `docs/tuning.md` (the defaults).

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
