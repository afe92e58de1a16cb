//! The decoded PLC register values the daemon exchanges each cycle.
//!
//! TEMPORARY: mirrors `plc::codec::{PlcInputs, PlcOutputs}` until the `plc` branch is merged;
//! then this file re-exports those types.

/// One coalesced read of the PLC -> daemon registers, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlcInputs {
    pub trolley_position: f64,
    pub trolley_velocity: f64,
    pub cable_length: f64,
    pub mass: f64,
    pub sway_angle: Option<f64>,
    pub operator_acceleration: f64,
    pub plc_heartbeat: u16,
    pub control_word: u16,
}

/// The daemon -> PLC registers written each cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlcOutputs {
    pub acceleration_command: f64,
    pub frequency_hz: f64,
    pub sway_angle: f64,
    pub daemon_heartbeat: u16,
    pub status_word: u16,
}
