//! Crane physics from Masoud, AIAA 2008-2269: crane parameters, the closed-form sway and
//! stretch frequencies (Eq. 1, 46, 47, and Eq. 47 on the statically stretched ropes), the
//! single-mode sway model the controller uses (`modal`) and the full nonlinear planar model
//! (Eq. 22-27).
//!
//! Pure Rust: no I/O, no clocks. Everything here is deterministic and cheap enough to call
//! every control cycle.

pub mod error;
pub mod frequency;
pub mod linear;
pub mod modal;
pub mod nonlinear;
pub mod params;

pub use error::ModelError;
pub use frequency::{
    elastic_omega_sq, rigid_omega_sq, rotation_omega_sq, stretch_omega_sq,
    stretched_elastic_omega_sq, stretched_length, Frequencies, FrequencyModel,
};
pub use modal::{sway_mode, SwayMode};
pub use nonlinear::{Hoist, NonlinearModel, State, Trolley};
pub use params::CraneParams;
