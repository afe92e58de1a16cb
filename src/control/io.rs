//! What goes into and comes out of one controller cycle.

use serde::Serialize;

/// One cycle's measurements and requests, in SI units, as decoded from the PLC and judged
/// by the daemon's validator (`daemon::validate`): the controller checks none of them again.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerInputs {
    /// Trolley position along the rail [m].
    pub trolley_position: f64,
    /// Trolley velocity [m/s].
    pub trolley_velocity: f64,
    /// Hoist (unstretched cable) length lo [m].
    pub cable_length: f64,
    /// Load-cell suspended mass [kg] (container + spreader + headblock).
    pub mass: f64,
    /// Sway angle from a sway sensor [rad]; `None` when there is no sensor or its value is
    /// invalid.
    pub sway_angle: Option<f64>,
    /// The operator's trolley acceleration demand [m/s^2] (used while no speed reference is
    /// given; 0 when the PLC has none).
    pub operator_acceleration: f64,
    /// The joystick's trolley speed reference [m/s], before the PLC's ramp; `None` when the
    /// PLC gives none (then `operator_acceleration` is the operator's intent).
    pub operator_speed_reference: Option<f64>,
    /// Anti-sway enable request (PLC control word bit 0).
    pub enable: bool,
    /// Shadow-only request (PLC control word bit 1): compute and publish, but command the
    /// operator demand.
    pub shadow: bool,
    /// Positioning (target) mode request (PLC control word bit 2): the controller plans the
    /// trolley move to `target_position` itself. A non-zero operator demand aborts the plan
    /// and hands back joystick mode (the operator always wins).
    pub positioning: bool,
    /// Target trolley position [m] for positioning mode; `None` when the PLC gives none
    /// (NaN in the register, or the signal not mapped).
    pub target_position: Option<f64>,
    /// Hoist target (unstretched cable) length [m] the hoist is moving to; `None` = unknown
    /// (the planner then assumes the length stays as it is).
    pub hoist_target: Option<f64>,
    /// Hoist speed toward `hoist_target` [m/s], magnitude; `None` = unknown.
    pub hoist_speed: Option<f64>,
}

/// Operating mode (OPC UA Cranes & Hoists words where they fit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Bypass: command = operator demand.
    #[default]
    Off,
    /// Everything computed and published; command = operator demand.
    Shadow,
    /// The command carries anti-sway.
    Active,
    /// Bypass because of a fault; see [`FaultReason`].
    Fault,
}

impl Mode {
    /// Every mode, in the order of the `antisway_mode` state set.
    pub const ALL: [Mode; 4] = [Mode::Off, Mode::Shadow, Mode::Active, Mode::Fault];

    /// The lower-case name used in logs, metrics labels and `/readyz`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Mode::Off => "off",
            Mode::Shadow => "shadow",
            Mode::Active => "active",
            Mode::Fault => "fault",
        }
    }
}

/// Why the controller is in [`Mode::Fault`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultReason {
    /// A step the controller cannot compute on: a non-finite input or time step, or a rope
    /// outside the range its model is built for (`modes::computable`; never from the
    /// daemon, whose validator and sub-steps exclude all of these), or the load-cell mass
    /// non-finite for longer than its filter holds it.
    NonFiniteInput,
    /// The mass is outside `controller.mass_min..=mass_max` (the filtered mass here; a raw
    /// reading above `mass_max` in the daemon's validator).
    MassOutOfRange,
    /// The command would have taken the trolley outside the authority envelope
    /// (`controller.authority.envelope_position`/`envelope_speed` from the reference path):
    /// it was not written.
    AuthorityExceeded,
}

/// Status flags, one per status-word bit the PLC sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub struct Status {
    pub active: bool,
    pub shadow: bool,
    pub fault: bool,
    pub no_sway_source: bool,
    pub limited: bool,
    pub sensorless: bool,
    /// Status bit 9: positioning mode, a planned move to the target is running.
    pub positioning: bool,
    /// Status bit 10: the target was refused (outside the travel limits, not finite) or no
    /// sway-free plan exists; the trolley is brought to a shaped stop instead.
    pub target_refused: bool,
    /// Status bit 8: the sway sensor's readings are implausible against the model (stuck,
    /// biased, jumping: `sway_monitor`) and ignored; the sensorless estimate is in use.
    pub sensor_rejected: bool,
}

/// One cycle's results.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControllerOutputs {
    /// Trolley acceleration command [m/s^2]: always finite and within the limits.
    pub acceleration: f64,
    /// Sway frequency in use [Hz] (Eq. 47, or Eq. 1 if so configured).
    pub frequency_hz: f64,
    /// The rigid-link Eq. 1 frequency at the same cable length [Hz], for comparison.
    pub rigid_frequency_hz: f64,
    /// Sway angle in use [rad] (measured or estimated).
    pub sway_angle: f64,
    /// The observer's sway rate [rad/s] (0 in FAULT).
    pub sway_rate: f64,
    pub mode: Mode,
    pub status: Status,
    pub fault: Option<FaultReason>,
    /// What the anti-sway path commands this cycle [m/s^2] (clamped to the acceleration
    /// limit): published in SHADOW so it can be compared with the operator demand; equal
    /// to `acceleration` once fully ACTIVE. 0 in FAULT.
    pub anti_sway_acceleration: f64,
    /// SSC delay tau in use [s] (0 in FAULT).
    pub delay: f64,
    /// SSC position correction kc L_e phi(t - tau) in use [m].
    pub correction: f64,
    /// Filtered load-cell mass used for Eq. 47 [kg] (0 until the first good sample).
    pub filtered_mass: f64,
    /// The trolley's deviation from the reference path (two-degree-of-freedom structure;
    /// 0 otherwise): what the authority envelope bounds.
    pub deviation: super::feedback::authority::Deviation,
}
