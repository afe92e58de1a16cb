//! One cycle in the recorder: a fixed-size `Copy` record, so the ring never allocates.

use crate::control::Mode;

/// What one control cycle saw and did. Values the cycle did not have (no usable read, no
/// sway sensor, no target) are NaN; nothing here is an `Option` so that a record is plain
/// data of one fixed size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// Monotonic time of the cycle [s of crane time since the daemon started].
    pub time: f64,
    /// Mode published this cycle.
    pub mode: Mode,
    /// Status word written this cycle (bit meanings in README "PLC contract").
    pub status: u16,
    /// Trolley position [m] (validated read).
    pub trolley_position: f64,
    /// Trolley velocity [m/s].
    pub trolley_velocity: f64,
    /// Hoist (unstretched) cable length [m], as decoded by the register map.
    pub cable_length: f64,
    /// Load-cell mass [kg], as read.
    pub mass: f64,
    /// Sway sensor angle [rad]; NaN when the sensor sent nothing usable.
    pub sway_measured: f64,
    /// Sway angle the controller used [rad] (measured or estimated).
    pub sway_used: f64,
    /// Operator acceleration demand [m/s^2].
    pub operator_acceleration: f64,
    /// Acceleration command written [m/s^2].
    pub command: f64,
    /// Sway frequency the model uses [Hz].
    pub frequency_hz: f64,
    /// Filtered mass the model uses [kg].
    pub model_mass: f64,
    /// Positioning target [m].
    pub target_position: f64,
    /// Announced hoist target [m].
    pub hoist_target: f64,
    /// The control word read (PLC requests).
    pub control_word: u16,
}

impl Default for Record {
    fn default() -> Self {
        Self {
            time: f64::NAN,
            mode: Mode::Off,
            status: 0,
            trolley_position: f64::NAN,
            trolley_velocity: f64::NAN,
            cable_length: f64::NAN,
            mass: f64::NAN,
            sway_measured: f64::NAN,
            sway_used: f64::NAN,
            operator_acceleration: f64::NAN,
            command: f64::NAN,
            frequency_hz: f64::NAN,
            model_mass: f64::NAN,
            target_position: f64::NAN,
            hoist_target: f64::NAN,
            control_word: 0,
        }
    }
}
