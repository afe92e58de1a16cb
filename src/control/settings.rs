//! Controller settings: every tunable of the control core, with the tuned defaults
//! (see `docs/tuning.md` for where the numbers come from) and validation that names the key.
//!
//! The daemon reads these from the `[controller]` section of its configuration; every key
//! below is spelled as it appears there (`controller.limits.max_jerk`, ...).

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::model::FrequencyModel;

/// A setting was rejected. The message names the key and says what is allowed.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{key} must be {requirement}, got {value}")]
pub struct SettingError {
    /// Full key, e.g. `controller.gain`.
    pub key: &'static str,
    /// What the value must satisfy, e.g. `in (0, 1)`.
    pub requirement: &'static str,
    /// The rejected value as written.
    pub value: String,
}

/// Which input shaper filters the operator's acceleration demand (feedforward stage).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ShaperKind {
    /// The demand passes unchanged.
    #[default]
    None,
    /// Zero vibration: two impulses over half a period.
    Zv,
    /// Unity-magnitude zero vibration: impulses +1, -1, +1 over a third of a period. Never
    /// commands more than the operator; the shortest of the shapers.
    UmZv,
    /// Zero vibration and derivative: three impulses over one period, robust to frequency error.
    Zvd,
    /// Extra insensitive (5% residual vibration tolerance): three impulses over one period,
    /// the widest frequency tolerance of the three.
    Ei,
}

/// How the controller is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Structure {
    /// Feedforward does the move (the period-following shaper on the joystick demand, or
    /// the planned two-pulse move in positioning mode); feedback acts only on the error
    /// between the observed sway and the sway the model predicts for that feedforward,
    /// fading to whole-sway feedback after the move. The operator's move time is kept.
    #[default]
    TwoDof,
    /// The paper's SSC on the whole sway: x_ref = x_operator + kc L_e phi(t - tau), with an
    /// optional shaper under it. Damps everything, but by stretching the move; kept for
    /// comparison with the paper.
    Classic,
}

/// The feedback law of the two-degree-of-freedom structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FeedbackLaw {
    /// Gain-scheduled LQR on [x - x_ref, v - v_ref, e / b, e' / b].
    #[default]
    Lqr,
    /// The paper's delayed position feedback on the error: x_ref + kc L_e e(t - tau),
    /// tau = delay_fraction T retuned every cycle, tracked by the `tracking` loop.
    Ssc,
    /// Feedforward only: the `tracking` loop keeps the trolley on the reference motion.
    None,
}

/// Positioning (target) mode: the controller plans the trolley move to a PLC target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositioningSettings {
    /// Cruise speed of a planned move [m/s] (at most `limits.max_speed`).
    pub speed: f64,
    /// Acceleration of the planned pulses [m/s^2] (below `limits.max_acceleration`, so
    /// the feedback keeps headroom: 0.9 of the drive's rating is a good start).
    pub acceleration: f64,
    /// Trolley travel range [m]: a target outside is refused (status bit 10), never clamped.
    pub travel_min: f64,
    pub travel_max: f64,
    /// Relative sway-frequency error a planned move is made insensitive to (the move also
    /// ends sway-free at w (1 + this)), in [0, 0.1]; 0: off.
    pub frequency_robustness: f64,
}

impl Default for PositioningSettings {
    fn default() -> Self {
        Self {
            speed: 3.0,
            acceleration: 0.45,
            travel_min: -50.0,
            travel_max: 150.0,
            frequency_robustness: 0.01,
        }
    }
}

/// LQR weights and the scheduling range, as under `[controller.lqr]` in the configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrWeights {
    /// Weight on the position error x - x_ref [1/m^2].
    pub q_position: f64,
    /// Weight on the position error while positioning mode runs a plan [1/m^2]: stiffer,
    /// so that the feedback takes out a model error without running past the target.
    pub q_position_positioning: f64,
    /// Weight on the velocity error v - v_ref [s^2/m^2].
    pub q_velocity: f64,
    /// Weight on the sway error e/b, multiplied by w^2 in Q (potential-energy form).
    pub q_sway: f64,
    /// Weight on the sway-rate error e'/b.
    pub q_sway_rate: f64,
    /// Weight on the feedback acceleration [s^4/m^2].
    pub r_acceleration: f64,
    /// Lowest sway frequency of the gain table [rad/s]; below it the gain at omega_min.
    pub omega_min: f64,
    /// Highest sway frequency of the gain table [rad/s]; above it the gain at omega_max.
    pub omega_max: f64,
}

impl Default for LqrWeights {
    /// Q = diag(1, 0.1, 10 w^2, 10), R = 2, w in 0.35..1.2 rad/s. (The more aggressive
    /// Q = (1, 1, 30), R = 1 limit-cycled at +-0.5 m/s^2 after raising 35 -> 15 m.)
    fn default() -> Self {
        Self {
            q_position: 1.0,
            q_position_positioning: 1.0,
            q_velocity: 0.1,
            q_sway: 10.0,
            q_sway_rate: 10.0,
            r_acceleration: 2.0,
            omega_min: 0.35,
            omega_max: 1.2,
        }
    }
}

impl LqrWeights {
    /// Checks every weight (finite, > 0) and the range (0 < omega_min < omega_max <= 20).
    /// The error names the key, e.g. `controller.lqr.q_position`.
    pub fn validate(&self) -> Result<(), SettingError> {
        positive("controller.lqr.q_position", self.q_position)?;
        positive(
            "controller.lqr.q_position_positioning",
            self.q_position_positioning,
        )?;
        positive("controller.lqr.q_velocity", self.q_velocity)?;
        positive("controller.lqr.q_sway", self.q_sway)?;
        positive("controller.lqr.q_sway_rate", self.q_sway_rate)?;
        positive("controller.lqr.r_acceleration", self.r_acceleration)?;
        positive("controller.lqr.omega_min", self.omega_min)?;
        if !(self.omega_max.is_finite()
            && self.omega_max > self.omega_min
            && self.omega_max <= 20.0)
        {
            return Err(err(
                "controller.lqr.omega_max",
                "greater than controller.lqr.omega_min and at most 20 rad/s",
                self.omega_max,
            ));
        }
        Ok(())
    }
}

/// Which sway angle the SSC law uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SwaySource {
    /// The sway sensor when its reading is present and plausible, otherwise the model
    /// estimate; the observer makes the switch bumpless.
    #[default]
    Auto,
    /// The sway sensor only: without a valid reading the feedback fades out and the status
    /// says "no sway source".
    Sensor,
    /// The model estimate only (sensorless), even if a sensor is connected.
    Estimate,
}

/// Which effective pendulum length L_e scales the correction kc * L_e * phi.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EffectiveLength {
    /// L_e = 1 / b, where b is the sway mode's coupling from trolley acceleration to the
    /// centre-line angle (phi'' + w^2 phi = -b a). With ideal tracking the loop is then
    /// exactly phi'' + w^2 phi + kc phi''(t - tau) = 0, so `gain` means what the root
    /// analysis says. For a simple pendulum 1 / b = g / w^2.
    #[default]
    Modal,
    /// L_e = g / w^2, the simple-pendulum length with the frequency in use.
    Gravity,
    /// L_e = the measured (unstretched) cable length lo.
    Cable,
}

/// Which frequency the input shaper is tuned to when the SSC feedback is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ShaperTuning {
    /// The closed-loop dominant root of s^2 (1 + kc e^(-s tau)) + w^2 = 0 (its damped
    /// frequency and damping ratio) when `feedback` is on; the open-loop frequency otherwise.
    /// Right when the shaper sits under the SSC loop: the reference then drives the damped loop.
    #[default]
    ClosedLoop,
    /// Always the open-loop sway frequency (Eq. 47 or Eq. 1) with `shaper_damping`.
    OpenLoop,
}

/// Command limits. The command is always within these, in every mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Largest trolley acceleration command magnitude [m/s^2].
    pub max_acceleration: f64,
    /// Largest rate of change of the command while ACTIVE [m/s^3]. The speed and
    /// acceleration limits take precedence when they conflict.
    pub max_jerk: f64,
    /// Trolley speed the command never drives past [m/s]. Near it the command is limited to
    /// what the jerk limit can still bring back to zero in time.
    pub max_speed: f64,
    /// Largest SSC position correction |kc * L_e * phi| [m] added to the operator's motion.
    pub max_correction: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_acceleration: 1.0,
            max_jerk: 4.0,
            max_speed: 3.5,
            max_correction: 1.5,
        }
    }
}

/// `[controller.authority]`: how far the feedback may take the trolley from the operator's
/// own path (joystick mode) or the plan (positioning mode). Every term saturates, so a wrong
/// or lying position reading can ask for at most these (docs/safety.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AuthoritySettings {
    /// Saturation of the LQR's position error x - x_ref [m], in (0, 5].
    pub position_error: f64,
    /// Saturation of the LQR's speed error v - v_ref [m/s], in (0, 2].
    pub speed_error: f64,
    /// On entering ACTIVE mid-move (after a fault, SHADOW or OFF), the reference path may
    /// start at most this far [m] from the trolley; a larger gap is dropped (the path is
    /// moved to the trolley), in [0, 20].
    pub rejoin_distance: f64,
    /// The envelope: the largest |x - x_ref| [m] a written command may leave or take the
    /// trolley at (FAULT `authority_exceeded` beyond it), in (rejoin_distance, 20].
    pub envelope_position: f64,
    /// The envelope: the largest |v - v_ref| [m/s], in (0, 2].
    pub envelope_speed: f64,
}

impl Default for AuthoritySettings {
    fn default() -> Self {
        Self {
            position_error: 0.5,
            speed_error: 0.5,
            rejoin_distance: 2.0,
            envelope_position: ENVELOPE_POSITION,
            envelope_speed: ENVELOPE_SPEED,
        }
    }
}

/// Default `controller.authority.envelope_position` [m] (docs/safety.md, "The envelope"):
/// the largest deviation the controller's own return to the path after a 2 s fault in the
/// braking phase reaches on good data (4-8 m; a tighter envelope trips on it and the path
/// restarted at the trolley then ends metres from the operator's end point).
pub const ENVELOPE_POSITION: f64 = 8.0;
/// Default `controller.authority.envelope_speed` [m/s] (docs/safety.md), sized the same way
/// (1-2 m/s); also the key's hard upper bound.
pub const ENVELOPE_SPEED: f64 = 2.0;

impl AuthoritySettings {
    fn validate(&self) -> Result<(), SettingError> {
        let check = |key: &'static str, v: f64, lo: f64, hi: f64, closed: bool| {
            let ok = v.is_finite() && v <= hi && if closed { v >= lo } else { v > lo };
            if ok {
                Ok(())
            } else {
                Err(err(
                    key,
                    if closed {
                        "in [0, 20]"
                    } else if hi == 5.0 {
                        "in (0, 5]"
                    } else {
                        "in (0, 2]"
                    },
                    v,
                ))
            }
        };
        check(
            "controller.authority.position_error",
            self.position_error,
            0.0,
            5.0,
            false,
        )?;
        check(
            "controller.authority.speed_error",
            self.speed_error,
            0.0,
            2.0,
            false,
        )?;
        check(
            "controller.authority.rejoin_distance",
            self.rejoin_distance,
            0.0,
            20.0,
            true,
        )?;
        check(
            "controller.authority.envelope_speed",
            self.envelope_speed,
            0.0,
            2.0,
            false,
        )?;
        let p = self.envelope_position;
        if !(p.is_finite() && p > self.rejoin_distance && p <= 20.0) {
            return Err(err(
                "controller.authority.envelope_position",
                "in (controller.authority.rejoin_distance, 20]: a path rejoined at the rejoin distance must be inside the envelope",
                p,
            ));
        }
        Ok(())
    }
}

/// The largest median window the filter holds (fixed storage, no allocation).
pub const MAX_MEDIAN_WINDOW: usize = 15;

/// Load-cell filter: median against spikes, slew-rate limit, then first-order smoothing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MassFilterSettings {
    /// Median window [samples], odd, 1..=15. A spike shorter than half the window is
    /// removed entirely. 1 disables the median.
    pub median_window: usize,
    /// Largest rate of change the filtered mass follows [kg/s]. A container pick-up
    /// (0 -> 80 t) is followed in mass / max_rate seconds.
    pub max_rate: f64,
    /// First-order smoothing time constant [s] (0 = none).
    pub time_constant: f64,
}

impl Default for MassFilterSettings {
    fn default() -> Self {
        Self {
            median_window: 7,
            max_rate: 40_000.0,
            time_constant: 0.5,
        }
    }
}

/// How the trolley is made to follow the SSC position reference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingSettings {
    /// Natural frequency of the position/velocity tracking loop [rad/s]: how fast a
    /// position error (drive lag, limits) is removed. This is what prevents drift.
    pub bandwidth: f64,
    /// Damping ratio of the tracking loop.
    pub damping: f64,
}

impl Default for TrackingSettings {
    fn default() -> Self {
        Self {
            bandwidth: 1.0,
            damping: 1.0,
        }
    }
}

/// `controller.observer.sensor_delay` by default [s]: off (docs/tuning.md, "The sensor's
/// delay", says what 0.03 s, the simulated sensor's, changed and why it is not the
/// default yet).
pub const SENSOR_DELAY_DEFAULT: f64 = 0.0;
/// `controller.observer.sensor_delay` at most [s]: beyond a tenth of the shortest sway
/// period here the first-order comparison no longer holds.
pub const SENSOR_DELAY_MAX: f64 = 0.2;

/// The sway observer (the model estimate, corrected by the sensor when one is used).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverSettings {
    /// Observer error-dynamics natural frequency as a multiple of the sway frequency.
    /// Higher follows the sensor faster, lower rejects more sensor noise.
    pub bandwidth_ratio: f64,
    /// Observer error-dynamics damping ratio.
    pub damping: f64,
    /// A sensor reading with |phi| above this is treated as invalid [rad].
    pub max_sensor_angle: f64,
    /// The same ratio for the two-degree-of-freedom structure's observer. Lower than the
    /// classic one: the LQR acts on the observed sway rate, and at 3 w the sensor's view of
    /// the 1.3 Hz payload-rotation mode came through (docs/tuning.md).
    pub two_dof_bandwidth_ratio: f64,
    /// Quality Q of the notch at the payload-rotation frequency on the two-degree-of-freedom
    /// observer's innovation (width = frequency / Q); 0 switches it off. The sensor sees the
    /// rotation mode (about 1.3 Hz at 50 t) that the single-mode model lacks.
    pub rotation_notch_q: f64,
    /// Quality Q of the notch on the two-degree-of-freedom observer's reading at the
    /// difference of the payload-rotation and rope-bounce frequencies, blended in while the
    /// crane is at rest; 0 switches it off. A rotating payload moves the spreader at that
    /// tone, and on undamped ropes the loop pumped it (docs/tuning.md, "Lower then raise").
    pub tone_notch_q: f64,
    /// How old a sway reading is when the controller gets it [s]: the sensor's latency
    /// plus half its sample period. The two-degree-of-freedom observer compares the
    /// reading with the model's angle that long ago.
    pub sensor_delay: f64,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        Self {
            bandwidth_ratio: 3.0,
            damping: 0.7,
            max_sensor_angle: 0.35,
            two_dof_bandwidth_ratio: 2.0,
            rotation_notch_q: 1.0,
            tone_notch_q: 3.0,
            sensor_delay: SENSOR_DELAY_DEFAULT,
        }
    }
}

/// Every setting of the control core. `Default` is the tuned configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSettings {
    /// `two_dof` (feedforward + feedback on the model error) or `classic` (SSC on the
    /// whole sway, the paper's law as it stands).
    pub structure: Structure,
    /// Feedback law of the `two_dof` structure: `lqr`, `ssc` or `none`.
    pub feedback_law: FeedbackLaw,
    /// Nominal trolley drive lag [s] (first order, command -> acceleration) the reference
    /// and the planner assume.
    pub drive_lag: f64,
    /// After the feedforward ends, the feedback moves from the model error to the whole sway
    /// over this time [s] (then it damps what nothing foresaw: wind, a swinging pick-up).
    pub error_fade_time: f64,
    /// Positioning (target) mode.
    pub positioning: PositioningSettings,
    /// LQR weights of the `lqr` feedback law.
    pub lqr: LqrWeights,
    /// Sway frequency formula recomputed every cycle: `elastic` (Eq. 47, cable length and
    /// filtered load-cell mass) or `rigid` (Eq. 1, cable length only).
    pub frequency_model: FrequencyModel,
    /// SSC delayed position feedback on (true) or off (false: shaper/bypass only).
    pub feedback: bool,
    /// SSC gain kc (dimensionless), in (0, 1): x_ref = x_operator + kc L_e phi(t - tau).
    pub gain: f64,
    /// SSC delay as a fraction of the current sway period: tau = delay_fraction * T,
    /// recomputed every cycle. In (0, 0.5).
    pub delay_fraction: f64,
    /// Recompute tau = delay_fraction * T every cycle (true, the design). false freezes tau
    /// at its value on the first cycle after a (re)start: for comparison studies only (it
    /// shows why per-cycle retuning is needed while hoisting).
    pub retune_every_cycle: bool,
    /// Effective pendulum length L_e in the law: `modal`, `gravity` (g / w^2) or `cable` (lo).
    pub effective_length: EffectiveLength,
    /// Input shaper on the operator demand: `none`, `zv`, `zvd` or `ei`.
    pub shaper: ShaperKind,
    /// Frequency the shaper is tuned to: `closed_loop` or `open_loop`.
    pub shaper_tuning: ShaperTuning,
    /// Damping ratio assumed by the shaper in `open_loop` tuning, in [0, 0.5).
    pub shaper_damping: f64,
    /// Sway angle source: `auto`, `sensor` or `estimate`.
    pub sway_source: SwaySource,
    /// Command limits.
    pub limits: Limits,
    /// How far the feedback may take the trolley from the operator's path or the plan.
    pub authority: AuthoritySettings,
    /// The PLC's ramp on the joystick speed reference: `[plc.drive]`, copied here by the
    /// daemon and the simulator (not a `[controller]` key).
    #[serde(skip)]
    pub operator_ramp: crate::control::feedforward::operator_ramp::DriveRamp,
    /// Shortest valid cable length [m]; shorter is a fault. Must exceed a * R of the crane.
    pub cable_length_min: f64,
    /// Longest valid cable length [m]; longer is a fault. Sizes the delay lines.
    pub cable_length_max: f64,
    /// Smallest valid (filtered) suspended mass [kg]; lighter is a fault.
    pub mass_min: f64,
    /// Largest valid (filtered) suspended mass [kg]; heavier is a fault.
    pub mass_max: f64,
    /// Load-cell filter.
    pub mass_filter: MassFilterSettings,
    /// Trolley position/velocity tracking of the SSC reference.
    pub tracking: TrackingSettings,
    /// Sway observer / sensorless estimator.
    pub observer: ObserverSettings,
    /// Time constant of the filter on the trolley acceleration derived from the measured
    /// velocity [s].
    pub acceleration_filter: f64,
    /// Bumpless transfer time [s]: entering and leaving ACTIVE, the command blends between
    /// the operator demand and the anti-sway command over this time (0 = instant).
    pub transfer_time: f64,
    /// Deprecated, no longer used: the one recovery hysteresis is the daemon's
    /// `cycle.recovery_ms` (the controller has no recovery of its own). Still accepted in a
    /// settings file, with a warning in the log.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovery_time: Option<f64>,
    /// Operator rest speed [m/s]: with no operator demand, an integrated operator speed
    /// below this is integration residue (the demand is sampled once per cycle, so each
    /// demand edge can leave up to max_acceleration x cycle of speed behind), not intent;
    /// it is bled to zero (time constant 0.5 s) so the trolley cannot creep after a move.
    /// 0 disables. Keep it below the slowest deliberate creep speed of the crane.
    pub operator_rest_speed: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            structure: Structure::TwoDof,
            feedback_law: FeedbackLaw::Lqr,
            drive_lag: 0.05,
            error_fade_time: 1.0,
            positioning: PositioningSettings::default(),
            // Tuned on the matrix (docs/tuning.md): a softer position weight and a firmer
            // sway weight than the textbook (1, 0.1, 10, 10; 2) damp a hoisted move's
            // residue within the 5 s window.
            lqr: LqrWeights {
                q_position: 0.3,
                q_position_positioning: 40.0,
                q_sway: 20.0,
                ..LqrWeights::default()
            },
            frequency_model: FrequencyModel::Elastic,
            feedback: true,
            gain: 0.6,
            delay_fraction: 0.2,
            retune_every_cycle: true,
            effective_length: EffectiveLength::Modal,
            shaper: ShaperKind::UmZv,
            shaper_tuning: ShaperTuning::ClosedLoop,
            shaper_damping: 0.0,
            sway_source: SwaySource::Auto,
            limits: Limits::default(),
            authority: AuthoritySettings::default(),
            operator_ramp: Default::default(),
            cable_length_min: 5.0,
            cable_length_max: 60.0,
            mass_min: 5_000.0,
            mass_max: 100_000.0,
            mass_filter: MassFilterSettings::default(),
            tracking: TrackingSettings::default(),
            observer: ObserverSettings::default(),
            acceleration_filter: 0.05,
            transfer_time: 1.0,
            recovery_time: None,
            operator_rest_speed: 0.05,
        }
    }
}

fn err(key: &'static str, requirement: &'static str, value: impl ToString) -> SettingError {
    SettingError {
        key,
        requirement,
        value: value.to_string(),
    }
}

/// `value` must be finite and in the open interval (lo, hi).
fn open(
    key: &'static str,
    req: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
) -> Result<(), SettingError> {
    if v.is_finite() && v > lo && v < hi {
        Ok(())
    } else {
        Err(err(key, req, v))
    }
}

/// `value` must be finite and > 0.
fn positive(key: &'static str, v: f64) -> Result<(), SettingError> {
    open(key, "a finite number > 0", v, 0.0, f64::INFINITY)
}

/// `value` must be finite and >= 0.
fn non_negative(key: &'static str, v: f64) -> Result<(), SettingError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(err(key, "a finite number >= 0", v))
    }
}

impl ControllerSettings {
    /// Checks every key; the first violation is returned with the key's full name.
    pub fn validate(&self) -> Result<(), SettingError> {
        open("controller.gain", "in (0, 1)", self.gain, 0.0, 1.0)?;
        open(
            "controller.delay_fraction",
            "in (0, 0.5)",
            self.delay_fraction,
            0.0,
            0.5,
        )?;
        if !(self.shaper_damping.is_finite() && (0.0..0.5).contains(&self.shaper_damping)) {
            return Err(err(
                "controller.shaper_damping",
                "in [0, 0.5)",
                self.shaper_damping,
            ));
        }
        positive(
            "controller.limits.max_acceleration",
            self.limits.max_acceleration,
        )?;
        positive("controller.limits.max_jerk", self.limits.max_jerk)?;
        positive("controller.limits.max_speed", self.limits.max_speed)?;
        positive(
            "controller.limits.max_correction",
            self.limits.max_correction,
        )?;
        self.authority.validate()?;
        positive("controller.cable_length_min", self.cable_length_min)?;
        positive("controller.cable_length_max", self.cable_length_max)?;
        if self.cable_length_max <= self.cable_length_min {
            return Err(err(
                "controller.cable_length_max",
                "greater than controller.cable_length_min",
                self.cable_length_max,
            ));
        }
        if self.cable_length_max > 500.0 {
            return Err(err(
                "controller.cable_length_max",
                "at most 500 m",
                self.cable_length_max,
            ));
        }
        positive("controller.mass_min", self.mass_min)?;
        positive("controller.mass_max", self.mass_max)?;
        if self.mass_max <= self.mass_min {
            return Err(err(
                "controller.mass_max",
                "greater than controller.mass_min",
                self.mass_max,
            ));
        }
        let w = self.mass_filter.median_window;
        if w == 0 || w > MAX_MEDIAN_WINDOW || w % 2 == 0 {
            return Err(err(
                "controller.mass_filter.median_window",
                "an odd number of samples from 1 to 15",
                w,
            ));
        }
        positive("controller.mass_filter.max_rate", self.mass_filter.max_rate)?;
        non_negative(
            "controller.mass_filter.time_constant",
            self.mass_filter.time_constant,
        )?;
        positive("controller.tracking.bandwidth", self.tracking.bandwidth)?;
        positive("controller.tracking.damping", self.tracking.damping)?;
        positive(
            "controller.observer.bandwidth_ratio",
            self.observer.bandwidth_ratio,
        )?;
        positive("controller.observer.damping", self.observer.damping)?;
        positive(
            "controller.observer.two_dof_bandwidth_ratio",
            self.observer.two_dof_bandwidth_ratio,
        )?;
        let q = self.observer.rotation_notch_q;
        if !(q == 0.0 || (q.is_finite() && (0.5..=20.0).contains(&q))) {
            return Err(err(
                "controller.observer.rotation_notch_q",
                "0 (no notch) or from 0.5 to 20 (a wider notch would take the sway with it)",
                q,
            ));
        }
        let q = self.observer.tone_notch_q;
        if !(q == 0.0 || (q.is_finite() && (1.0..=20.0).contains(&q))) {
            return Err(err(
                "controller.observer.tone_notch_q",
                "0 (no notch) or from 1 to 20 (a wider notch would take the sway with it)",
                q,
            ));
        }
        let d = self.observer.sensor_delay;
        if !(d.is_finite() && (0.0..=SENSOR_DELAY_MAX).contains(&d)) {
            return Err(err(
                "controller.observer.sensor_delay",
                "from 0 to 0.2 s (the sensor's latency plus half its sample period)",
                d,
            ));
        }
        open(
            "controller.observer.max_sensor_angle",
            "in (0, 1.5) rad",
            self.observer.max_sensor_angle,
            0.0,
            1.5,
        )?;
        non_negative("controller.acceleration_filter", self.acceleration_filter)?;
        non_negative("controller.transfer_time", self.transfer_time)?;
        non_negative("controller.operator_rest_speed", self.operator_rest_speed)?;
        if !(self.drive_lag.is_finite() && (0.0..=2.0).contains(&self.drive_lag)) {
            return Err(err("controller.drive_lag", "in [0, 2] s", self.drive_lag));
        }
        positive("controller.error_fade_time", self.error_fade_time)?;
        self.lqr.validate()?;
        let p = &self.positioning;
        open(
            "controller.positioning.speed",
            "in (0, controller.limits.max_speed]",
            p.speed,
            0.0,
            self.limits.max_speed * (1.0 + 1e-12),
        )?;
        open(
            "controller.positioning.acceleration",
            "in (0, controller.limits.max_acceleration)",
            p.acceleration,
            0.0,
            self.limits.max_acceleration,
        )?;
        let r = p.frequency_robustness;
        if !(r.is_finite() && (0.0..=0.1).contains(&r)) {
            return Err(err(
                "controller.positioning.frequency_robustness",
                "in [0, 0.1]",
                r,
            ));
        }
        if !p.travel_min.is_finite() {
            return Err(err(
                "controller.positioning.travel_min",
                "a finite number",
                p.travel_min,
            ));
        }
        if !(p.travel_max.is_finite() && p.travel_max > p.travel_min) {
            return Err(err(
                "controller.positioning.travel_max",
                "finite and greater than controller.positioning.travel_min",
                p.travel_max,
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        ControllerSettings::default().validate().unwrap();
    }

    #[test]
    fn bad_gain_names_the_key() {
        let s = ControllerSettings {
            gain: 1.3,
            ..ControllerSettings::default()
        };
        let e = s.validate().unwrap_err();
        assert_eq!(e.to_string(), "controller.gain must be in (0, 1), got 1.3");
    }

    #[test]
    fn bad_nested_key_is_named() {
        let mut s = ControllerSettings::default();
        s.limits.max_jerk = f64::NAN;
        assert_eq!(s.validate().unwrap_err().key, "controller.limits.max_jerk");
        let mut s = ControllerSettings::default();
        s.mass_filter.median_window = 4;
        assert_eq!(
            s.validate().unwrap_err().key,
            "controller.mass_filter.median_window"
        );
        let s = ControllerSettings {
            mass_max: 1000.0,
            ..ControllerSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().key, "controller.mass_max");
        // Each value set into the defaults: `Some(key)` the key it must be refused under,
        // `None` accepted.
        let check = |set: fn(&mut ControllerSettings, f64), v: f64, key: Option<&str>| {
            let mut s = ControllerSettings::default();
            set(&mut s, v);
            assert_eq!(s.validate().err().map(|e| e.key), key, "{v}");
        };
        for bad in [-0.01, 0.25, f64::NAN, f64::INFINITY] {
            let key = Some("controller.observer.sensor_delay");
            check(|s, v| s.observer.sensor_delay = v, bad, key);
        }
        let tone = |s: &mut ControllerSettings, v: f64| s.observer.tone_notch_q = v;
        for bad in [-1.0, 0.5, 25.0, f64::NAN, f64::INFINITY] {
            check(tone, bad, Some("controller.observer.tone_notch_q"));
        }
        for good in [0.0, 1.0, 20.0] {
            check(tone, good, None);
        }
    }

    #[test]
    fn toml_round_trip_and_unknown_keys_rejected() {
        let s = ControllerSettings::default();
        let text = toml::to_string(&s).unwrap();
        let back: ControllerSettings = toml::from_str(&text).unwrap();
        assert_eq!(back, s);
        let partial: ControllerSettings =
            toml::from_str("gain = 0.3\nshaper = \"zvd\"\n[limits]\nmax_speed = 3.0\n").unwrap();
        assert_eq!(partial.gain, 0.3);
        assert_eq!(partial.shaper, ShaperKind::Zvd);
        assert_eq!(partial.limits.max_speed, 3.0);
        assert_eq!(partial.limits.max_jerk, Limits::default().max_jerk);
        assert!(toml::from_str::<ControllerSettings>("gian = 0.3").is_err());
        assert!(toml::from_str::<ControllerSettings>("[limits]\nmax_sped = 3.0").is_err());
    }
}
