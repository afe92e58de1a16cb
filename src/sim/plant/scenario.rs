//! Scenario files: one TOML file describes a crane, its payload, drives, sensors,
//! disturbances and the operator's program, so that a closed-loop run is reproducible from
//! the file alone (noise comes from a seeded generator).
//!
//! Every section uses `deny_unknown_fields`: a misspelt key is an error that names it, not a
//! silently ignored setting. Values are checked by [`Scenario::validate`], whose errors name
//! the key (`hoist.max_speed`, `operator.steps[2].travel.distance`, ...).

use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::control::feedforward::operator_ramp::DriveRamp;
// Beside the PLC's ramp, below the settings tree: `sim.operator_interface` overrides it.
pub use crate::control::feedforward::operator_ramp::OperatorInterface;

use crate::model::{CraneParams, ModelError};

/// Why a scenario could not be loaded or used.
#[derive(Debug, Error)]
pub enum ScenarioError {
    #[error("cannot read scenario file {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("scenario {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("scenario setting `{key}`: {message}")]
    Invalid { key: String, message: String },
    #[error("scenario crane parameters: {0}")]
    Model(#[from] ModelError),
}

fn invalid(key: impl Into<String>, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        key: key.into(),
        message: message.into(),
    }
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name used in tables and file names.
    pub name: String,
    /// Free text shown in reports.
    #[serde(default)]
    pub description: String,
    /// Seed of the noise generators (sensor, load cell): same seed, same run.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Crane geometry overrides; absent keys keep the paper's crane.
    #[serde(default)]
    pub crane: CraneSection,
    /// How the real crane differs from `crane` (what the controller is told): the plant
    /// runs on these, the controller keeps `crane`. Absent: the plant is the model.
    #[serde(default)]
    pub truth: TruthSection,
    pub payload: PayloadSection,
    pub hoist: HoistSection,
    #[serde(default)]
    pub trolley: TrolleySection,
    #[serde(default)]
    pub sensor: SensorSection,
    #[serde(default)]
    pub load_cell: LoadCellSection,
    /// A horizontal force pulse on the payload (wind gust, a snag, a push).
    #[serde(default)]
    pub gust: Option<GustSection>,
    pub operator: OperatorSection,
    #[serde(default)]
    pub simulation: SimulationSection,
    /// The ship and quay profile and a path move (path mode); absent: none.
    #[serde(default)]
    pub path: Option<super::ship_profile::PathSection>,
}

fn default_seed() -> u64 {
    1
}

/// Optional overrides of [`CraneParams`] (the paper's crane by default).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CraneSection {
    pub d: Option<f64>,
    pub w: Option<f64>,
    pub r: Option<f64>,
    pub k: Option<f64>,
    pub gyration_radius: Option<f64>,
    pub g: Option<f64>,
}

impl CraneSection {
    /// The paper's crane with these overrides applied, validated.
    pub fn params(&self) -> Result<CraneParams, ModelError> {
        let p = CraneParams::default();
        CraneParams {
            d: self.d.unwrap_or(p.d),
            w: self.w.unwrap_or(p.w),
            r: self.r.unwrap_or(p.r),
            k: self.k.unwrap_or(p.k),
            gyration_radius: self.gyration_radius.unwrap_or(p.gyration_radius),
            g: self.g.unwrap_or(p.g),
        }
        .validated()
    }
}

/// A crane that is not its model: robustness runs (`antisway simulate --period-error 2
/// --rigid-ropes`) change the plant and leave the controller's model alone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthSection {
    /// The plant's free-sway period is this much longer than the model's [%] (negative:
    /// shorter). Made by scaling the plant's gravity and rope stiffness both by
    /// 1 / (1 + e/100)^2: the static stretch stays, and every natural frequency of the
    /// plant (sway, rotation, rope bounce) scales by 1 / (1 + e/100). It stands for
    /// whatever the model gets wrong about the period (rope geometry, a rope-length
    /// encoder's gain, a load cell read as right). Default 0.
    #[serde(default)]
    pub period_error_percent: f64,
    /// The plant's rope stiffness k [N/m] (`crane.k` when absent). 1e9 is a practically
    /// rigid rope: the elastic formula's lengthening of the period is gone (0.5-0.9 %
    /// shorter than the model's at the grid points).
    #[serde(default)]
    pub rope_stiffness: Option<f64>,
    /// A hoist drive that does not do what it is asked: it delivers this share of the speed
    /// it is asked for (the PLC's own hoist control's, and path mode's hoist speed command
    /// alike), within its speed and acceleration limits. 0: stuck (it stops at its
    /// deceleration and stays), 0.5: half speed (a drive in its current limit, a slipping
    /// brake), above 1: running ahead of its command. In [0, 2]; default 1 (the drive
    /// follows).
    #[serde(default = "default_hoist_gain")]
    pub hoist_gain: f64,
    /// When `hoist_gain` starts [s of crane time]; default 0 (from the start).
    #[serde(default)]
    pub hoist_gain_from: f64,
}

fn default_hoist_gain() -> f64 {
    1.0
}

impl Default for TruthSection {
    fn default() -> Self {
        Self {
            period_error_percent: 0.0,
            rope_stiffness: None,
            hoist_gain: default_hoist_gain(),
            hoist_gain_from: 0.0,
        }
    }
}

/// Plant stiffness of `--rigid-ropes` [N/m]: 0.1 mm of stretch per 10 t, the rope-bounce
/// mode at 316 rad/s at 20 t, still well inside the 1 ms RK4 step's stability.
pub const RIGID_ROPE_STIFFNESS: f64 = 1e9;

impl TruthSection {
    /// The plant's crane: `model` with this section applied, validated.
    pub fn params(&self, model: CraneParams) -> Result<CraneParams, ModelError> {
        let scale = 1.0 + self.period_error_percent / 100.0;
        CraneParams {
            k: self.rope_stiffness.unwrap_or(model.k) / (scale * scale),
            g: model.g / (scale * scale),
            ..model
        }
        .validated()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSection {
    /// Suspended mass at the start [kg]: container + spreader + headblock.
    pub mass: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoistSection {
    /// Unstretched cable length at the start [m].
    pub initial_length: f64,
    /// Hoist speed limit [m/s].
    #[serde(default = "default_hoist_speed")]
    pub max_speed: f64,
    /// Hoist acceleration limit [m/s^2] (speed ramps, smooth stop at the target).
    #[serde(default = "default_hoist_acceleration")]
    pub max_acceleration: f64,
    /// What the rope-length encoder reads above the true unstretched length [m] (the
    /// PLC's cable length and hoist target carry it; the physics does not). Default 0.
    #[serde(default)]
    pub length_encoder_offset: f64,
}

fn default_hoist_speed() -> f64 {
    2.0
}
fn default_hoist_acceleration() -> f64 {
    1.0
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrolleySection {
    /// Trolley position at the start [m].
    #[serde(default)]
    pub initial_position: f64,
    /// Drive acceleration limit [m/s^2]: the drive never accelerates harder than this.
    #[serde(default = "default_trolley_acceleration")]
    pub max_acceleration: f64,
    /// Drive speed limit [m/s].
    #[serde(default = "default_trolley_speed")]
    pub max_speed: f64,
    /// Time constant of the drive's first-order lag from commanded to actual
    /// acceleration [s]; 0 = ideal drive.
    #[serde(default = "default_trolley_lag")]
    pub lag: f64,
}

fn default_trolley_acceleration() -> f64 {
    1.0
}
fn default_trolley_speed() -> f64 {
    3.5
}
/// 0.05 s: the trolley drive's speed loop seen from the acceleration command (the
/// controller's nominal `drive_lag` is the same).
fn default_trolley_lag() -> f64 {
    0.05
}

impl Default for TrolleySection {
    fn default() -> Self {
        Self {
            initial_position: 0.0,
            max_acceleration: default_trolley_acceleration(),
            max_speed: default_trolley_speed(),
            lag: default_trolley_lag(),
        }
    }
}

/// The sway sensor (camera or laser on the trolley looking at the spreader).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSection {
    /// Whether a sway sensor is fitted. Without one the measurement is `None` (NaN on the
    /// PLC register) and the controller must estimate the sway.
    #[serde(default = "default_true")]
    pub present: bool,
    /// Standard deviation of white measurement noise [rad].
    #[serde(default)]
    pub noise: f64,
    /// Transport delay from the true angle to the reported one [s].
    #[serde(default)]
    pub latency: f64,
    /// Sample-and-hold period [s]; 0 = a new sample every physics step.
    #[serde(default)]
    pub sample_period: f64,
}

fn default_true() -> bool {
    true
}

impl Default for SensorSection {
    fn default() -> Self {
        Self {
            present: true,
            noise: 0.0,
            latency: 0.0,
            sample_period: 0.0,
        }
    }
}

/// The load cell that weighs the suspended mass.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadCellSection {
    /// Calibration (gain) error [%]: reading = true mass * (1 + gain_error_percent / 100).
    #[serde(default)]
    pub gain_error_percent: f64,
    /// Standard deviation of white noise on the reading [kg].
    #[serde(default)]
    pub noise: f64,
}

/// Shape of the gust force over its duration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GustShape {
    /// Constant force for the whole duration.
    Rectangle,
    /// force * sin(pi t / duration): no step in the load.
    #[default]
    HalfSine,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GustSection {
    /// Start time [s].
    pub start: f64,
    /// Duration [s].
    pub duration: f64,
    /// Peak horizontal force on the payload centre of mass [N], + = direction of travel.
    pub force: f64,
    #[serde(default)]
    pub shape: GustShape,
}

/// What the operator does, as a list of steps run one after the other.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorSection {
    /// Run the steps again and again (the simulated PLC's container cycle). A repeating
    /// program must return the trolley and the hoist to where they started.
    #[serde(default)]
    pub repeat: bool,
    /// Phase boundaries are rounded up to multiples of this [s], so a PLC or controller
    /// cycling at a divisor of it sees every phase change on a cycle boundary.
    #[serde(default = "default_quantum")]
    pub time_quantum: f64,
    /// Every travel of the program is a positioning (target) move: the PLC publishes the
    /// travel's end point as the target with the positioning bit set, its joystick demand
    /// stays 0, and its own fallback drives the same trapezoid when the anti-sway is not
    /// ACTIVE. `false`: joystick moves (the demand is the trapezoid's acceleration).
    #[serde(default)]
    pub positioning: bool,
    /// What the PLC's joystick gives: `speed_reference` (the default: the master switch's
    /// speed, which the PLC ramps, `ramp`) or `acceleration` (a PLC that only has an
    /// acceleration demand: the trapezoid's acceleration, no speed reference published).
    #[serde(default)]
    pub interface: OperatorInterface,
    /// The PLC's ramp on the speed reference (the daemon's `[plc.drive]`; the simulator
    /// sets it from there). Each travel's reference is its cruise speed from its start to
    /// the start of its deceleration, so with `ramp.acceleration` = the travel's
    /// acceleration the ramp reproduces the trapezoid.
    #[serde(default)]
    pub ramp: DriveRamp,
    pub steps: Vec<Step>,
}

fn default_quantum() -> f64 {
    0.01
}

/// One step of the operator program. Everything given in one step starts together; the step
/// lasts until all of it is done (and at least `wait` seconds).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Minimum duration of the step [s] (a pause, or the time to lock/unlock the spreader).
    #[serde(default)]
    pub wait: f64,
    /// A trolley move with a trapezoidal speed profile.
    pub travel: Option<Travel>,
    /// A hoist move (concurrent with the travel when both are given).
    pub hoist: Option<HoistMove>,
    /// Suspended mass from the start of this step [kg]: a container picked up or set down.
    pub mass: Option<f64>,
    /// This step's travel is a positioning (target) move (see `operator.positioning`).
    #[serde(default)]
    pub positioning: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Travel {
    /// Signed travel distance [m].
    pub distance: f64,
    /// Cruise speed [m/s].
    pub speed: f64,
    /// Acceleration and deceleration [m/s^2].
    pub acceleration: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoistMove {
    /// Target unstretched cable length [m] (longer = lower).
    pub to: f64,
    /// Hoist speed [m/s].
    pub speed: f64,
    /// Start of the hoist move after the start of the step [s].
    #[serde(default)]
    pub delay: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Physics (RK4) step [s].
    #[serde(default = "default_physics_step")]
    pub physics_step: f64,
    /// Controller cycle period [s] in closed-loop runs.
    #[serde(default = "default_cycle_period")]
    pub cycle_period: f64,
    /// Length of a closed-loop run [s]; default: end of the operator program + 60 s.
    #[serde(default)]
    pub duration: Option<f64>,
    /// The trolley counts as stopped once its speed stays below this [m/s].
    #[serde(default = "default_stop_speed")]
    pub stop_speed: f64,
    /// Sway settling band [m] (the "within +-50 mm" of the metrics).
    #[serde(default = "default_settle_band")]
    pub settle_band: f64,
}

fn default_physics_step() -> f64 {
    crate::model::nonlinear::DEFAULT_STEP
}
fn default_cycle_period() -> f64 {
    0.01
}
fn default_stop_speed() -> f64 {
    0.05
}
fn default_settle_band() -> f64 {
    0.05
}

impl Default for SimulationSection {
    fn default() -> Self {
        Self {
            physics_step: default_physics_step(),
            cycle_period: default_cycle_period(),
            duration: None,
            stop_speed: default_stop_speed(),
            settle_band: default_settle_band(),
        }
    }
}

fn finite(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be a finite number, got {v}")))
    }
}

fn positive(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if finite(key, v)? > 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be greater than zero, got {v}")))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if finite(key, v)? >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must not be negative, got {v}")))
    }
}

impl Scenario {
    /// Parses TOML text; `origin` (a file name) goes into error messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        s.validate()?;
        Ok(s)
    }

    /// Reads and validates a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Checks every value; the error names the key to fix.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if let Some(path) = &self.path {
            path.validate().map_err(|e| invalid(e.key, e.message))?;
        }
        let p = self.crane.params()?;
        let e = finite(
            "truth.period_error_percent",
            self.truth.period_error_percent,
        )?;
        if !(-20.0..=20.0).contains(&e) {
            return Err(invalid(
                "truth.period_error_percent",
                format!("{e} % is not a model error this plant can stand for: use -20 .. 20 %"),
            ));
        }
        if let Some(k) = self.truth.rope_stiffness {
            let k = positive("truth.rope_stiffness", k)?;
            if !(1e4..=1e10).contains(&k) {
                return Err(invalid(
                    "truth.rope_stiffness",
                    format!(
                        "{k} N/m is outside 1e4 .. 1e10 N/m (1e10: the 1 ms physics step's limit)"
                    ),
                ));
            }
        }
        self.truth.params(p)?;
        let g = finite("truth.hoist_gain", self.truth.hoist_gain)?;
        if !(0.0..=2.0).contains(&g) {
            return Err(invalid(
                "truth.hoist_gain",
                format!("{g} is not a hoist drive's share of its command: use 0 .. 2"),
            ));
        }
        non_negative("truth.hoist_gain_from", self.truth.hoist_gain_from)?;
        positive("payload.mass", self.payload.mass)?;
        let min_lo = p.min_cable_length() * 1.5;
        let lo = positive("hoist.initial_length", self.hoist.initial_length)?;
        if lo <= min_lo {
            return Err(invalid(
                "hoist.initial_length",
                format!("{lo} m is too short for this reeving: use more than {min_lo:.2} m"),
            ));
        }
        positive("hoist.max_speed", self.hoist.max_speed)?;
        positive("hoist.max_acceleration", self.hoist.max_acceleration)?;
        finite(
            "hoist.length_encoder_offset",
            self.hoist.length_encoder_offset,
        )?;
        finite("trolley.initial_position", self.trolley.initial_position)?;
        positive("trolley.max_acceleration", self.trolley.max_acceleration)?;
        positive("trolley.max_speed", self.trolley.max_speed)?;
        non_negative("trolley.lag", self.trolley.lag)?;
        non_negative("sensor.noise", self.sensor.noise)?;
        non_negative("sensor.latency", self.sensor.latency)?;
        if self.sensor.latency > 5.0 {
            return Err(invalid(
                "sensor.latency",
                format!(
                    "{} s is beyond any usable sway sensor: use 0 .. 5 s",
                    self.sensor.latency
                ),
            ));
        }
        non_negative("sensor.sample_period", self.sensor.sample_period)?;
        let gain = finite(
            "load_cell.gain_error_percent",
            self.load_cell.gain_error_percent,
        )?;
        if gain <= -90.0 || gain > 1000.0 {
            return Err(invalid(
                "load_cell.gain_error_percent",
                format!("{gain} % is not a load-cell error: use -90 .. 1000 %"),
            ));
        }
        non_negative("load_cell.noise", self.load_cell.noise)?;
        if let Some(g) = &self.gust {
            non_negative("gust.start", g.start)?;
            positive("gust.duration", g.duration)?;
            finite("gust.force", g.force)?;
        }
        let sim = &self.simulation;
        let h = positive("simulation.physics_step", sim.physics_step)?;
        if h > 0.01 {
            return Err(invalid(
                "simulation.physics_step",
                format!("{h} s is too coarse for the cable-stretch mode: use at most 0.01 s"),
            ));
        }
        let c = positive("simulation.cycle_period", sim.cycle_period)?;
        if c < h {
            return Err(invalid(
                "simulation.cycle_period",
                format!("{c} s is shorter than simulation.physics_step ({h} s)"),
            ));
        }
        if let Some(d) = sim.duration {
            positive("simulation.duration", d)?;
        }
        positive("simulation.stop_speed", sim.stop_speed)?;
        positive("simulation.settle_band", sim.settle_band)?;
        self.validate_operator(&p)
    }

    fn validate_operator(&self, p: &CraneParams) -> Result<(), ScenarioError> {
        let op = &self.operator;
        let q = positive("operator.time_quantum", op.time_quantum)?;
        if q > 1.0 {
            return Err(invalid(
                "operator.time_quantum",
                format!("{q} s is too coarse: use at most 1 s"),
            ));
        }
        if op.steps.is_empty() {
            return Err(invalid("operator.steps", "give at least one step"));
        }
        if let Err((key, requirement, value)) = op.ramp.check() {
            let key = key.replace("plc.drive", "operator.ramp");
            return Err(invalid(key, format!("must be {requirement}, got {value}")));
        }
        let min_lo = p.min_cable_length() * 1.5;
        let mut lo = self.hoist.initial_length;
        let mut travel = 0.0;
        for (i, s) in op.steps.iter().enumerate() {
            let key = |k: &str| format!("operator.steps[{i}].{k}");
            non_negative(&key("wait"), s.wait)?;
            if let Some(t) = &s.travel {
                finite(&key("travel.distance"), t.distance)?;
                let v = positive(&key("travel.speed"), t.speed)?;
                if v > self.trolley.max_speed {
                    return Err(invalid(
                        key("travel.speed"),
                        format!(
                            "{v} m/s is above trolley.max_speed ({} m/s)",
                            self.trolley.max_speed
                        ),
                    ));
                }
                let a = positive(&key("travel.acceleration"), t.acceleration)?;
                if a > self.trolley.max_acceleration {
                    return Err(invalid(
                        key("travel.acceleration"),
                        format!(
                            "{a} m/s^2 is above trolley.max_acceleration ({} m/s^2)",
                            self.trolley.max_acceleration
                        ),
                    ));
                }
                travel += t.distance;
            }
            if let Some(h) = &s.hoist {
                let to = positive(&key("hoist.to"), h.to)?;
                if to <= min_lo {
                    return Err(invalid(
                        key("hoist.to"),
                        format!(
                            "{to} m is too short for this reeving: use more than {min_lo:.2} m"
                        ),
                    ));
                }
                let v = positive(&key("hoist.speed"), h.speed)?;
                if v > self.hoist.max_speed {
                    return Err(invalid(
                        key("hoist.speed"),
                        format!(
                            "{v} m/s is above hoist.max_speed ({} m/s)",
                            self.hoist.max_speed
                        ),
                    ));
                }
                non_negative(&key("hoist.delay"), h.delay)?;
                lo = to;
            }
            if let Some(m) = s.mass {
                positive(&key("mass"), m)?;
            }
        }
        if op.repeat {
            if (lo - self.hoist.initial_length).abs() > 1e-9 {
                return Err(invalid(
                    "operator.repeat",
                    format!(
                        "a repeating program must end at hoist.initial_length ({} m), it ends at {lo} m",
                        self.hoist.initial_length
                    ),
                ));
            }
            if travel.abs() > 1e-9 {
                return Err(invalid(
                    "operator.repeat",
                    format!("a repeating program must return the trolley: its travels add up to {travel} m"),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
name = "t"
[payload]
mass = 50000.0
[hoist]
initial_length = 25.0
[[operator.steps]]
travel = { distance = 40.0, speed = 3.0, acceleration = 0.5 }
"#;

    #[test]
    fn minimal_scenario_gets_defaults() {
        let s = Scenario::from_toml_str(MINIMAL, "inline").unwrap();
        assert_eq!(s.simulation.physics_step, 1e-3);
        assert_eq!(s.simulation.cycle_period, 1e-2);
        assert!(s.sensor.present);
        assert_eq!(s.trolley.lag, 0.05);
    }

    #[test]
    fn unknown_key_is_named() {
        let text = MINIMAL.replace("mass = 50000.0", "mass = 50000.0\nmas = 1.0");
        let e = Scenario::from_toml_str(&text, "inline").unwrap_err();
        assert!(e.to_string().contains("mas"), "{e}");
    }

    #[test]
    fn bad_value_names_the_key() {
        let text = MINIMAL.replace("speed = 3.0", "speed = 9.0");
        let e = Scenario::from_toml_str(&text, "inline").unwrap_err();
        assert!(
            e.to_string().contains("operator.steps[0].travel.speed"),
            "{e}"
        );
        let text = MINIMAL.replace("initial_length = 25.0", "initial_length = 2.0");
        let e = Scenario::from_toml_str(&text, "inline").unwrap_err();
        assert!(e.to_string().contains("hoist.initial_length"), "{e}");
    }

    #[test]
    fn repeating_program_must_close() {
        let text = MINIMAL.replace(
            "[[operator.steps]]",
            "[operator]\nrepeat = true\n[[operator.steps]]",
        );
        let e = Scenario::from_toml_str(&text, "inline").unwrap_err();
        assert!(e.to_string().contains("operator.repeat"), "{e}");
    }
}
