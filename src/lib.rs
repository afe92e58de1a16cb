//! antisway: anti-sway control for quay-side container cranes.
//!
//! The physics ([`model`]), the controller ([`control`]) and the simulated crane
//! (`sim::plant`) are pure: no tokio, no sockets, no clocks. [`plc`] holds the PLC contract
//! (one signal table) and knows nothing above it. I/O shells wrap them; the layers and what
//! may import what are in docs/architecture.md, checked by `tests/offline/repo/layering.rs`.
#![forbid(unsafe_code)]

pub mod calibrate;
pub mod control;
pub mod daemon;
pub mod model;
pub mod plc;
pub mod plot;
pub mod recorder;
pub mod settings;
pub mod sim;
pub mod study;
pub mod telemetry;
