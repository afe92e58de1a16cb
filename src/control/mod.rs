//! The anti-sway controller: SSC delayed position feedback retuned every cycle from Eq. 47,
//! optional input shaping of the operator demand, limits and modes.
//!
//! Pure Rust: no tokio, no sockets, no clocks. `Controller::step(inputs, dt)` is the whole
//! per-cycle computation, the same in the offline simulator, the tests and the daemon.
//! See `docs/control.md` (derivation) and `docs/tuning.md` (the defaults).

pub mod authority;
pub mod controller;
pub mod delay_line;
pub mod drive_model;
pub mod estimator;
pub mod filter;
pub mod frequency;
pub mod io;
pub mod limits;
pub mod lqr;
pub mod mass_filter;
pub mod modal;
pub mod modal_observer;
pub mod modes;
pub mod notch;
pub mod operator_ramp;
pub mod path;
pub mod phase_shaper;
pub mod planner;
pub mod settings;
pub mod shaper;
pub mod ssc;
pub mod sway_monitor;
pub mod tuning;
pub mod two_dof;

pub use controller::{ControlError, Controller};
pub use io::{ControllerInputs, ControllerOutputs, FaultReason, Mode, Status};
pub use settings::{
    AuthoritySettings, ControllerSettings, EffectiveLength, FeedbackLaw, Limits,
    MassFilterSettings, ObserverSettings, PositioningSettings, SettingError, ShaperKind,
    ShaperTuning, Structure, SwaySource, TrackingSettings,
};
