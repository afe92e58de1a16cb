//! The controller: one pure state-machine step per cycle.
//!
//! Per cycle (on inputs the daemon's validator judged): the defensive line
//! (`modes::computable`) -> filter the mass -> sway mode (Eq. 47 / Eq. 1) -> observer
//! (sensor or sensorless) -> delay line -> SSC correction -> shaper on the operator demand
//! -> operator motion -> tracking command -> blend (bumpless transfer) -> limits. See
//! `docs/control.md`.

use thiserror::Error;

use crate::model::{rotation_omega_sq, CraneParams, ModelError};

use super::feedback::authority::{AuthorityMonitor, Deviation, Envelope};
use super::feedback::delay_line::DelayLine;
use super::feedback::ssc::{correction, Correction, OperatorMotion, Tracking};
use super::feedback::tuning::dominant_root;
use super::feedforward::operator_ramp::RampState;
use super::feedforward::phase_shaper::SwayForecast;
use super::feedforward::planner::HoistForecast;
use super::feedforward::shaper::Shaper;
use super::frequency::{longest_period, sway_mode, SwayMode};
use super::io::{ControllerInputs, ControllerOutputs, FaultReason, Mode, Status};
use super::law::two_dof::{LawInputs, TwoDof};
use super::limits::Limiter;
use super::modes::{computable, requested_mode, ModeMachine};
use super::sense::estimator::{ObserverGains, SwayObserver};
use super::sense::filter::FirstOrder;
use super::sense::mass_filter::MassFilter;
use super::settings::{
    ControllerSettings, SettingError, ShaperKind, ShaperTuning, Structure, SwaySource,
};

pub use super::feedback::ssc::AT_REST_SPEED;

/// A joystick speed reference this small [m/s] is "released" (analogue zero noise).
pub const JOYSTICK_DEADBAND: f64 = 1e-3;

/// Why a controller could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    #[error(transparent)]
    Setting(#[from] SettingError),
    #[error(transparent)]
    Law(#[from] super::law::two_dof::LawError),
    #[error("crane parameters: {0}")]
    Crane(#[from] ModelError),
    #[error(
        "controller.cable_length_min ({min} m) must exceed the reeving limit a*R = {limit} m \
         of this crane"
    )]
    CableRangeBelowReeving { min: f64, limit: f64 },
    #[error("the cycle period must be a finite number in [0.0001, 1] s, got {0}")]
    CyclePeriod(f64),
    #[error(
        "the root analysis found no pendulum root for controller.gain = {gain} and \
         controller.delay_fraction = {delay_fraction}; choose values inside the stable map \
         of docs/tuning.md"
    )]
    NoRoot { gain: f64, delay_fraction: f64 },
}

/// The anti-sway controller. Build once with [`Controller::new`], call
/// [`Controller::step`] every cycle.
#[derive(Debug, Clone)]
pub struct Controller {
    /// Plausibility of the sway sensor against the model (stuck, biased, jumping).
    sway_monitor: super::sense::sway_monitor::SwayMonitor,
    params: CraneParams,
    settings: ControllerSettings,
    cycle_period: f64,
    gains: ObserverGains,
    tracking: Tracking,
    /// Closed-loop pendulum root in units of w: (natural frequency ratio, damping ratio).
    closed_loop: (f64, f64),
    mass: MassFilter,
    observer: SwayObserver,
    sway_history: DelayLine<3>,
    shaper: Shaper,
    limiter: Limiter,
    modes: ModeMachine,
    /// The operator's own (unshaped) motion.
    operator: OperatorMotion,
    previous_demand: f64,
    /// The shaper's history is valid (armed at rest); otherwise the reference is unshaped.
    shaping_armed: bool,
    trolley_acceleration: f64,
    previous_velocity: f64,
    feedback_weight: f64,
    last_mode: Option<SwayMode>,
    /// tau at the last (re)start, used when `retune_every_cycle` is off.
    frozen_delay: f64,
    accel_alpha: FirstOrder,
    /// The two-degree-of-freedom law (`structure = "two_dof"`).
    two_dof: TwoDof,
    /// The authority envelope over the ACTIVE cycles (two-degree-of-freedom structure).
    authority: AuthorityMonitor,
    /// The mass the sway model uses: the filtered load cell, frozen while a move runs.
    model_mass: f64,
    /// Measured hoist rate [m/s] (filtered) and the last cable length.
    hoist_rate: f64,
    previous_length: f64,
    rate_alpha: FirstOrder,
    /// The PLC's ramp on the joystick speed reference, run here as the PLC runs it: the
    /// operator's own speed (`None` until it is seeded from the trolley's speed).
    ramp: Option<RampState>,
    /// The last usable speed reference (carried through cycles without a read) and the
    /// last acceleration demand.
    held_reference: Option<f64>,
    held_demand: f64,
    /// How long the path has been carried on held values [s].
    held_for: f64,
    /// The PLC's own ramp as it drives in bypass: it follows the trolley while the daemon
    /// drives and starts from the trolley's speed when the PLC takes the drive back (the
    /// operator side of the bumpless blend, and what the daemon expects the trolley to do
    /// while it does not drive).
    plc_ramp: RampState,
    /// The last cycle's measured trolley speed (carried through cycles without a read).
    last_speed: f64,
    /// The daemon drove the trolley fully last cycle (ACTIVE, blend complete).
    driving: bool,
    /// How long the path has been carried with neither the trolley's own speed nor a sway
    /// reading [s]: the observer then runs on a model of the PLC's ramp alone.
    blind_for: f64,
    /// The last step was in positioning mode (the PLC then runs its own move in bypass,
    /// which the PLC's ramp here does not model).
    positioning: bool,
}

/// A measured hoist rate below this [m/s] is encoder noise, not a hoist move.
pub const HOIST_RATE_DEADBAND: f64 = 0.05;

fn s_structure_two_dof(s: &ControllerSettings) -> bool {
    s.structure == Structure::TwoDof
}

/// The status of a cycle that is not a fault.
fn running_status(mode: Mode, no_sway_source: bool, limited: bool, sensorless: bool) -> Status {
    Status {
        active: mode == Mode::Active,
        shadow: mode == Mode::Shadow,
        fault: false,
        no_sway_source,
        limited,
        sensorless,
        ..Status::default()
    }
}

impl Controller {
    /// Builds a controller for crane `params` with `settings`, run every `cycle_period` [s].
    /// Checks everything; the error names the setting to fix.
    pub fn new(
        params: CraneParams,
        settings: ControllerSettings,
        cycle_period: f64,
    ) -> Result<Self, ControlError> {
        let params = params.validated()?;
        settings.validate()?;
        if !(cycle_period.is_finite() && (1e-4..=1.0).contains(&cycle_period)) {
            return Err(ControlError::CyclePeriod(cycle_period));
        }
        let limit = params.min_cable_length();
        if settings.cable_length_min <= limit * 1.05 {
            return Err(ControlError::CableRangeBelowReeving {
                min: settings.cable_length_min,
                limit,
            });
        }
        let root =
            dominant_root(settings.gain, settings.delay_fraction).ok_or(ControlError::NoRoot {
                gain: settings.gain,
                delay_fraction: settings.delay_fraction,
            })?;
        let closed_loop = (root.norm(), (-root.re / root.norm()).clamp(0.0, 0.9));
        let t_max = longest_period(
            &params,
            settings.cable_length_min,
            settings.cable_length_max,
            settings.mass_min,
            settings.mass_max,
        );
        // The shaper's longest span is one damped period of whichever tuning is in use.
        let slowest_ratio =
            if settings.feedback && settings.shaper_tuning == ShaperTuning::ClosedLoop {
                root.im.max(1e-3)
            } else {
                (1.0 - settings.shaper_damping * settings.shaper_damping).sqrt()
            };
        let shaper_span = if settings.shaper == ShaperKind::None {
            cycle_period
        } else {
            t_max / slowest_ratio * 1.02
        };
        let delay_span = settings.delay_fraction * t_max * 1.02;
        Ok(Self {
            // (the cycle core never steps the controller by less than a quarter period)
            sway_monitor: super::sense::sway_monitor::SwayMonitor::for_min_step(
                0.25 * cycle_period,
            ),
            params,
            gains: ObserverGains {
                bandwidth_ratio: settings.observer.bandwidth_ratio,
                damping: settings.observer.damping,
            },
            tracking: Tracking::new(settings.tracking.bandwidth, settings.tracking.damping),
            closed_loop,
            mass: MassFilter::new(settings.mass_filter),
            observer: SwayObserver::default(),
            sway_history: DelayLine::new(delay_span, cycle_period, [0.0; 3]),
            shaper: Shaper::new(settings.shaper, shaper_span, cycle_period),
            limiter: Limiter::new(settings.limits),
            modes: ModeMachine::new(settings.transfer_time),
            operator: OperatorMotion::default(),
            previous_demand: 0.0,
            shaping_armed: false,
            trolley_acceleration: 0.0,
            previous_velocity: 0.0,
            feedback_weight: 0.0,
            last_mode: None,
            frozen_delay: 0.0,
            accel_alpha: FirstOrder::new(),
            two_dof: TwoDof::new(&settings, t_max, cycle_period)?,
            authority: AuthorityMonitor::new(Envelope {
                position: settings.authority.envelope_position,
                speed: settings.authority.envelope_speed,
            }),
            model_mass: 0.0,
            hoist_rate: 0.0,
            previous_length: f64::NAN,
            rate_alpha: FirstOrder::new(),
            ramp: None,
            held_reference: None,
            held_demand: 0.0,
            held_for: 0.0,
            plc_ramp: RampState::REST,
            last_speed: 0.0,
            positioning: false,
            blind_for: 0.0,
            driving: false,
            settings,
            cycle_period,
        })
    }

    /// The settings in force.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The crane parameters in force.
    pub fn params(&self) -> &CraneParams {
        &self.params
    }

    /// The configured cycle period [s].
    pub fn cycle_period(&self) -> f64 {
        self.cycle_period
    }

    /// Back to the power-on state: OFF, no history (the daemon calls this after an I/O fault;
    /// the next valid cycle restarts from the measurements).
    pub fn reset(&mut self) {
        self.mass.reset();
        self.observer.reset();
        self.modes.reset();
        self.limiter.reset(0.0);
        self.operator = OperatorMotion::default();
        self.previous_demand = 0.0;
        self.shaping_armed = false;
        self.trolley_acceleration = 0.0;
        self.feedback_weight = 0.0;
        self.last_mode = None;
        self.two_dof.reset();
        self.ramp = None;
        self.held_reference = None;
        self.held_demand = 0.0;
        self.held_for = 0.0;
        self.blind_for = 0.0;
        // The sway monitor keeps its history: a stuck sensor stays rejected across a
        // restart (a link gap), and a jump across the gap is still judged.
    }

    /// The trolley-position reading stepped by `offset` [m] more than the velocity explains
    /// (the daemon's consistency check named it): the operator's path follows the reading's
    /// coordinates (see `TwoDof::shift_coordinates`), so that a lie and its release, or a
    /// re-homed encoder, leave the path where it is on the crane.
    pub fn shift_coordinates(&mut self, offset: f64) {
        self.two_dof.shift_coordinates(offset);
    }

    fn bypass(&mut self, inputs: &ControllerInputs, dt: f64) -> (f64, bool) {
        let demand = inputs.operator_acceleration;
        self.limiter
            .apply(demand, inputs.trolley_velocity, dt, false)
    }

    /// ACTIVE: the anti-sway command blended with the operator demand (bumpless transfer),
    /// then every limit; otherwise bypass. Returns the command and whether a limit acted.
    fn blend_and_limit(
        &mut self,
        inputs: &ControllerInputs,
        decision: &super::modes::ModeDecision,
        anti_sway: f64,
        dt: f64,
    ) -> (f64, bool) {
        if decision.mode == Mode::Active {
            let b = decision.blend;
            let desired = b * anti_sway + (1.0 - b) * inputs.operator_acceleration;
            self.limiter
                .apply(desired, inputs.trolley_velocity, dt, true)
        } else {
            self.bypass(inputs, dt)
        }
    }

    /// The payload-rotation frequency [rad/s] at rope length `lo` with the model mass, where
    /// the observer's innovation notch sits; NaN with the notch off (not computed then).
    fn rotation_omega(&self, lo: f64) -> f64 {
        if self.settings.observer.rotation_notch_q > 0.0 {
            rotation_omega_sq(&self.params, lo, self.model_mass).sqrt()
        } else {
            f64::NAN
        }
    }

    fn frequency_outputs(&self) -> (f64, f64) {
        match self.last_mode {
            Some(m) => (
                m.omega / std::f64::consts::TAU,
                m.rigid_omega / std::f64::consts::TAU,
            ),
            None => (0.0, 0.0),
        }
    }

    /// One control cycle, `dt` [s] after the previous one. Never panics; the returned
    /// acceleration is finite and within the limits for any input.
    pub fn step(&mut self, inputs: &ControllerInputs, dt: f64) -> ControllerOutputs {
        self.positioning = inputs.positioning;
        let intent = self.intent(inputs, dt);
        // In positioning mode with the joystick released the PLC has no operator motion to
        // give: its demand is 0 (it moves on its own, or the plan does).
        let released_positioning = inputs.positioning && !intent.deflected;
        let intent = if released_positioning {
            Intent {
                demand: 0.0,
                bypass: 0.0,
                ..intent
            }
        } else {
            intent
        };
        // The blend's and the bypass's operator side is what the PLC drives when it does
        // not forward the command; the law gets the operator's own motion.
        let effective = ControllerInputs {
            operator_acceleration: intent.bypass,
            ..*inputs
        };
        let inputs = &effective;
        let requested = requested_mode(inputs);
        let dt_mass = if dt.is_finite() {
            dt.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let mass = self.mass.update(inputs.mass, dt_mass);
        // The inputs were judged by the daemon's validator; only what cannot be computed
        // on is refused here (bypass for the cycle, no recovery of its own).
        let check =
            computable(inputs, &self.settings, dt, self.cycle_period).and_then(|()| match mass {
                None => Err(FaultReason::NonFiniteInput),
                Some(m) if !(self.settings.mass_min..=self.settings.mass_max).contains(&m) => {
                    Err(FaultReason::MassOutOfRange)
                }
                Some(m) => Ok(m),
            });
        let decision = self.modes.step(requested, check.map(|_| ()), dt);
        self.driving = decision.mode == Mode::Active && decision.blend >= 1.0;
        let m = match (decision.mode, check) {
            (Mode::Fault, _) | (_, Err(_)) => {
                // The PLC drives; the operator's path keeps its time.
                self.driving = false;
                if s_structure_two_dof(&self.settings) && dt.is_finite() && dt > 0.0 {
                    let sway = inputs.sway_angle.filter(|a| a.is_finite());
                    self.two_dof.advance_path(
                        intent.demand,
                        intent.speed,
                        (self.last_speed, sway),
                        dt.min(1.0),
                    );
                }
                return self.fault_outputs(inputs, dt, decision.fault);
            }
            (_, Ok(m)) => m,
        };

        let lo = inputs.cable_length;
        if self.previous_length.is_finite() && !decision.restart && dt > 0.0 {
            let raw = (lo - self.previous_length) / dt;
            let alpha = self.rate_alpha.get(dt, 0.5);
            self.hoist_rate += alpha * (raw - self.hoist_rate);
        } else {
            self.hoist_rate = 0.0;
        }
        self.previous_length = lo;
        let s = &self.settings;
        let v = inputs.trolley_velocity;
        let x = inputs.trolley_position;
        // The model mass: frozen while a two-degree-of-freedom move runs (the load cell is
        // noisy and its error would otherwise move the model under the feedforward).
        if s.structure == Structure::Classic || !self.two_dof.moving() || decision.restart {
            self.model_mass = m;
        }
        let m_model = if s.structure == Structure::Classic {
            m
        } else {
            self.model_mass
        };
        let mode = sway_mode(
            &self.params,
            s.frequency_model,
            s.effective_length,
            lo,
            m_model,
        );
        self.last_mode = Some(mode);

        // Sway source.
        let reading = inputs
            .sway_angle
            .filter(|y| y.is_finite() && y.abs() <= s.observer.max_sensor_angle);
        // A reading the pendulum model says cannot be true is dropped (sensorless).
        let estimate = self.sway_estimate();
        self.sway_monitor.set_estimate(estimate);
        let reading = match s.sway_source {
            SwaySource::Estimate => reading,
            _ => self.sway_monitor.check(
                reading,
                inputs.trolley_velocity,
                mode.omega,
                mode.coupling,
                dt,
            ),
        };
        let sensor_rejected = self.sway_monitor.rejected().is_some();
        let (measurement, sensorless, no_source) = match s.sway_source {
            SwaySource::Auto => (reading, reading.is_none(), false),
            SwaySource::Sensor => (reading, false, reading.is_none()),
            SwaySource::Estimate => (None, true, false),
        };

        if s.structure == Structure::TwoDof {
            let mut out = self.two_dof_outputs(
                inputs,
                dt,
                &decision,
                mode,
                measurement,
                m,
                (sensorless, no_source),
                intent,
            );
            out.status.sensor_rejected = sensor_rejected;
            return out;
        }

        // Trolley acceleration from the measured velocity (for phi'' of the model).
        if decision.restart || !self.observer.is_started() {
            self.observer
                .start(measurement.unwrap_or(0.0), v, mode.coupling);
            self.trolley_acceleration = 0.0;
            self.sway_history.fill([self.observer.angle(), 0.0, 0.0]);
            self.previous_demand = 0.0;
            self.shaping_armed = false;
            self.feedback_weight = 0.0;
            self.frozen_delay = s.delay_fraction * mode.period;
        } else {
            let raw = (v - self.previous_velocity) / dt;
            let alpha = self.accel_alpha.get(dt, s.acceleration_filter);
            self.trolley_acceleration += alpha * (raw - self.trolley_acceleration);
            self.observer
                .update(v, mode.omega, mode.coupling, dt, measurement, self.gains);
            let phi = self.observer.angle();
            let phi_dd = -mode.omega * mode.omega * phi - mode.coupling * self.trolley_acceleration;
            self.sway_history
                .push([phi, self.observer.rate(), phi_dd], dt);
        }
        self.previous_velocity = v;

        // SSC correction, delay retuned from this cycle's period.
        let tau = if s.retune_every_cycle {
            s.delay_fraction * mode.period
        } else {
            self.frozen_delay
        };
        let delayed = self.sway_history.read(tau);
        let fb_target = if s.feedback && !no_source { 1.0 } else { 0.0 };
        let fb_rate = dt / s.transfer_time.max(self.cycle_period);
        self.feedback_weight += (fb_target - self.feedback_weight).clamp(-fb_rate, fb_rate);
        let raw_corr = correction(
            s.gain,
            mode.effective_length,
            delayed,
            s.limits.max_correction,
        );
        let w = self.feedback_weight;
        let corr = Correction {
            position: w * raw_corr.position,
            velocity: w * raw_corr.velocity,
            acceleration: w * raw_corr.acceleration,
            clamped: raw_corr.clamped,
        };

        // Shaper on the operator demand, tuned from the same frequency.
        let (wn, zeta) = if s.feedback && s.shaper_tuning == ShaperTuning::ClosedLoop {
            (mode.omega * self.closed_loop.0, self.closed_loop.1)
        } else {
            (mode.omega, s.shaper_damping)
        };
        // The classic law integrates the operator's own motion from its acceleration (the
        // PLC's ramp on a speed reference, else the demand).
        let demand = intent
            .demand
            .clamp(-s.limits.max_acceleration, s.limits.max_acceleration);

        // The operator's own (raw) motion: follows the trolley while disengaged (bumpless
        // entry), integrated from the demand once engaged.
        let engaged = decision.blend > 0.0 && !decision.restart;
        if engaged {
            self.operator
                .advance(self.previous_demand, dt, s.limits.max_speed);
            self.operator
                .bleed_residue(self.previous_demand, dt, s.operator_rest_speed);
        } else {
            self.operator.position = x - corr.position;
            self.operator.velocity = v - corr.velocity;
            self.shaping_armed = false;
        }
        self.previous_demand = demand;
        let raw = [self.operator.position, self.operator.velocity, demand];
        // The shaper acts on the operator's POSITION, velocity and acceleration together, so
        // a shaped move ends exactly where the raw one does even while the impulse times move
        // with the period (hoisting). It is armed with the trolley at rest (history = at rest
        // here); a move already under way when the controller engages is passed unshaped.
        if engaged && !self.shaping_armed && s.shaper != ShaperKind::None {
            let at_rest = v.abs() < AT_REST_SPEED && self.operator.velocity.abs() < AT_REST_SPEED;
            if at_rest {
                self.shaper.fill([self.operator.position, 0.0, 0.0]);
                self.shaping_armed = true;
            }
        }
        let reference = if self.shaping_armed {
            self.shaper.step(raw, dt, wn, zeta)
        } else {
            raw
        };

        let anti_sway = self.tracking.command(
            reference[0] + corr.position,
            reference[1] + corr.velocity,
            reference[2] + corr.acceleration,
            x,
            v,
        );
        let anti_sway = if anti_sway.is_finite() {
            anti_sway
        } else {
            0.0
        };
        let amax = s.limits.max_acceleration;
        let (acceleration, limited) = self.blend_and_limit(inputs, &decision, anti_sway, dt);
        let limited = limited || (decision.mode == Mode::Active && corr.clamped);
        let (frequency_hz, rigid_frequency_hz) = self.frequency_outputs();
        ControllerOutputs {
            acceleration,
            frequency_hz,
            rigid_frequency_hz,
            sway_angle: self.observer.angle(),
            mode: decision.mode,
            status: Status {
                sensor_rejected,
                ..running_status(decision.mode, no_source, limited, sensorless)
            },
            fault: None,
            anti_sway_acceleration: anti_sway.clamp(-amax, amax),
            delay: tau,
            correction: corr.position,
            filtered_mass: m,
            deviation: Deviation::default(),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn two_dof_outputs(
        &mut self,
        inputs: &ControllerInputs,
        dt: f64,
        decision: &super::modes::ModeDecision,
        mode: SwayMode,
        measurement: Option<f64>,
        filtered_mass: f64,
        (sensorless, no_source): (bool, bool),
        intent: Intent,
    ) -> ControllerOutputs {
        let s = &self.settings;
        let amax = s.limits.max_acceleration;
        let demand = intent.demand.clamp(-amax, amax);
        let engaged = decision.blend > 0.0 && !decision.restart;
        // The sway mode at any rope length with the model mass: the forecast, the mean
        // delay and the planner all take it from here.
        let (params, model_mass) = (self.params, self.model_mass);
        let (model, eff, lo_min, lo_max) = (
            s.frequency_model,
            s.effective_length,
            s.cable_length_min,
            s.cable_length_max,
        );
        let forecast_mode =
            move |l: f64| sway_mode(&params, model, eff, l.clamp(lo_min, lo_max), model_mass);
        let mode_at = move |l: f64| forecast_mode(l).params();
        // Where the rope is going: the PLC's hoist target at its speed when given, else the
        // measured hoist rate over one period. The mode at the hoist target is evaluated
        // once per cycle.
        let lo = inputs.cable_length;
        let rate = self.hoist_rate;
        let target_mode = inputs
            .hoist_target
            .filter(|t| (lo_min..=lo_max).contains(t))
            .map(forecast_mode);
        let (far, duration) = match (inputs.hoist_target, inputs.hoist_speed, target_mode) {
            // An announced hoist the rope does not follow yet is not forecast (the PLC may
            // give the target seconds before the hoist starts).
            (Some(t), Some(v), Some(tm))
                if v.is_finite()
                    && v > 1e-3
                    && (t - lo).abs() > 0.01
                    && rate.abs() > HOIST_RATE_DEADBAND =>
            {
                (Some(tm), (t - lo).abs() / v)
            }
            _ if rate.abs() > HOIST_RATE_DEADBAND => {
                (Some(forecast_mode(lo + rate * mode.period)), mode.period)
            }
            _ => (None, 0.0),
        };
        let forecast = match far {
            Some(f) => SwayForecast::ramp(&mode.params(), &f.params(), duration),
            None => SwayForecast::constant(&mode.params()),
        };
        let slowest_omega = match (target_mode, far) {
            (Some(tm), _) => tm.omega.min(mode.omega),
            (None, Some(f)) => f.omega.min(mode.omega),
            (None, None) => mode.omega,
        };
        let hoist = match (inputs.hoist_target, inputs.hoist_speed) {
            (Some(t), Some(v)) if t.is_finite() && v.is_finite() && v >= 0.0 => {
                Some(HoistForecast {
                    target: t.clamp(lo_min, lo_max),
                    speed: v,
                })
            }
            _ => None,
        };
        let law = self.two_dof.step(&LawInputs {
            slowest_omega,
            forecast,
            positioning: inputs.positioning,
            target: inputs.target_position.filter(|t| t.is_finite()),
            rope_length: lo,
            hoist,
            hoist_rate: rate,
            mode_at: &mode_at,
            x: inputs.trolley_position,
            v: inputs.trolley_velocity,
            demand,
            operator_speed: intent.speed,
            operator_moves: intent.deflected,
            dt,
            mode,
            measurement,
            rotation_omega: self.rotation_omega(lo),
            engaged,
            restart: decision.restart,
        });
        // While positioning mode has the joystick released the PLC's ramp is wherever the
        // trolley's motion is (the plan's, or the PLC's own move): an operator who takes
        // the joystick ramps from there.
        if inputs.positioning && !intent.deflected && self.ramp.is_some() {
            self.ramp = Some(RampState::from_speed(self.two_dof.reference().0.v));
        }
        let anti_sway = law.acceleration;
        let lag = self.settings.drive_lag;
        let (acceleration, limited) = self.blend_and_limit(inputs, decision, anti_sway, dt);
        // The authority envelope: a command that reaches the drive with the trolley outside
        // it, or that would take it out within a drive lag, is not written.
        let relative = acceleration - (law.acceleration - law.feedback);
        // Checked once the anti-sway command is written whole: during the bumpless blend
        // the command is a mix of the operator's (the PLC's own) and a saturated anti-sway
        // one, and the gap the blend leaves is the entry the allowance starts from.
        let written = decision.mode == Mode::Active && engaged && decision.blend >= 1.0;
        if !written {
            self.authority.disengage();
        } else if !self.authority.admits(&law.deviation, relative, lag + dt) {
            self.authority.disengage();
            let reason = FaultReason::AuthorityExceeded;
            self.modes.fault(reason);
            self.two_dof.reanchor();
            self.driving = false;
            let mut out = self.fault_outputs(inputs, dt, Some(reason));
            out.deviation = law.deviation;
            return out;
        }
        let (frequency_hz, rigid_frequency_hz) = self.frequency_outputs();
        ControllerOutputs {
            acceleration,
            frequency_hz,
            rigid_frequency_hz,
            sway_angle: law.sway_angle,
            mode: decision.mode,
            status: Status {
                positioning: law.positioning,
                target_refused: law.target_refused,
                ..running_status(decision.mode, no_source, limited, sensorless)
            },
            fault: None,
            anti_sway_acceleration: anti_sway.clamp(-amax, amax),
            delay: law.delay,
            correction: law.correction,
            filtered_mass,
            deviation: law.deviation,
        }
    }

    fn fault_outputs(
        &mut self,
        inputs: &ControllerInputs,
        dt: f64,
        fault: Option<FaultReason>,
    ) -> ControllerOutputs {
        let (acceleration, limited) = self.bypass(inputs, dt);
        let (frequency_hz, rigid_frequency_hz) = self.frequency_outputs();
        let angle = self.observer.angle();
        ControllerOutputs {
            acceleration,
            frequency_hz,
            rigid_frequency_hz,
            sway_angle: if angle.is_finite() { angle } else { 0.0 },
            mode: Mode::Fault,
            status: Status {
                fault: true,
                limited,
                ..Status::default()
            },
            fault,
            anti_sway_acceleration: 0.0,
            delay: 0.0,
            correction: 0.0,
            filtered_mass: self.mass.value(),
            deviation: Deviation::default(),
        }
    }
}

mod intent;
use intent::Intent;
pub use intent::{HeldReading, MAX_HOLD};

#[cfg(test)]
mod tests;
