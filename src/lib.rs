//! antisway: anti-sway control for quay-side container cranes.
//!
//! The physics ([`model`]) and the controller ([`control`]) are pure: no tokio, no sockets,
//! no clocks. I/O shells wrap them.
#![forbid(unsafe_code)]

pub mod control;
pub mod daemon;
pub mod model;
pub mod plc;
pub mod plot;
pub mod settings;
pub mod sim;
pub mod study;
pub mod telemetry;
