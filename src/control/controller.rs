//! The controller: one pure state-machine step per cycle, the front both laws run behind.
//!
//! Per cycle (on inputs the daemon's validator judged): the defensive line
//! (`modes::computable`) -> filter the mass -> sway mode (Eq. 47 / Eq. 1) -> sway sensor
//! check -> the law in force (`control::law`: the classic SSC behind the shaped demand, or
//! the two-degree-of-freedom law) -> blend (bumpless transfer) -> limits -> the authority
//! envelope (a law with a reference path). What both laws share is here: the defensive
//! line and the mode machine, the mass filter and the model mass, the sway mode, the sway
//! monitor, the operator's intent (`controller/intent.rs`), the blend and the limits; what
//! only one law keeps is in its type, and [`Law`] is where the front asks which one runs.
//! See `docs/control.md`.

use thiserror::Error;

use crate::model::{rigid_omega_sq, sway_mode, CraneParams, ModelError, SwayMode};

use super::feedback::authority::{AuthorityMonitor, Deviation, Envelope};
use super::feedback::tuning::dominant_root;
use super::feedforward::operator_ramp::RampState;
use super::feedforward::planner::{HoistForecast, Plan};
use super::frequency::{effective_length, longest_period};
use super::io::{ControllerInputs, ControllerOutputs, FaultReason, Mode, Status};
use super::law::classic::Classic;
use super::law::two_dof::TwoDof;
use super::law::{Law, LawCycle};
use super::limits::Limiter;
use super::modes::{computable, requested_mode, ModeMachine};
use super::sense::filter::FirstOrder;
use super::sense::mass_filter::MassFilter;
use super::settings::{ControllerSettings, SettingError, Structure, SwaySource};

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
    mass: MassFilter,
    limiter: Limiter,
    modes: ModeMachine,
    /// The sway mode of the last running cycle, and the Eq. 1 frequency [rad/s] at its
    /// cable length (an output, for comparison).
    last_mode: Option<SwayMode>,
    rigid_omega: f64,
    /// The law in force (`structure`): what only it keeps from cycle to cycle.
    law: Law,
    /// The authority envelope over the ACTIVE cycles of a law with a reference path (the
    /// two-degree-of-freedom law).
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
    /// The hoist's whole motion for the next step's plans ([`Controller::schedule_hoist`]).
    scheduled_hoist: Option<HoistForecast>,
    /// The move to run for a new positioning target in the next step
    /// ([`Controller::schedule_plan`]).
    scheduled_plan: Option<Plan>,
}

pub use super::law::two_dof::HOIST_RATE_DEADBAND;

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
        let t_max = longest_period(
            &params,
            settings.cable_length_min,
            settings.cable_length_max,
            settings.mass_min,
            settings.mass_max,
        );
        // The two-degree-of-freedom law is built for either structure: a classic controller
        // refuses the settings it always refused (the LQR table, the positioning planner).
        let two_dof = TwoDof::new(&settings, t_max, cycle_period)?;
        let law = match settings.structure {
            Structure::Classic => {
                Law::Classic(Box::new(Classic::new(&settings, root, t_max, cycle_period)))
            }
            Structure::TwoDof => Law::TwoDof(Box::new(two_dof)),
        };
        Ok(Self {
            // (the cycle core never steps the controller by less than a quarter period)
            sway_monitor: super::sense::sway_monitor::SwayMonitor::for_min_step(
                0.25 * cycle_period,
            ),
            params,
            mass: MassFilter::new(settings.mass_filter),
            limiter: Limiter::new(settings.limits),
            modes: ModeMachine::new(settings.transfer_time),
            last_mode: None,
            rigid_omega: 0.0,
            law,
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
            scheduled_hoist: None,
            scheduled_plan: None,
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
        self.modes.reset();
        self.limiter.reset(0.0);
        self.last_mode = None;
        self.law.reset();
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
        self.law.shift_coordinates(offset);
    }

    /// The hoist's whole motion, for the next [`Controller::step`] only: a positioning
    /// plan made in that step forecasts the rope along it instead of the PLC's hoist
    /// target and speed, and takes it before the rope is seen moving. Path mode gives it
    /// every cycle (it commands the hoist, so it knows the raise, the hold and the
    /// lowering), so the trolley's stop is solved for the lowering from the release on and
    /// never again part-way. A rope that strays from it by `REPLAN_LENGTH` is replanned
    /// as any forecast is.
    pub fn schedule_hoist(&mut self, forecast: HoistForecast) {
        self.scheduled_hoist = Some(forecast);
    }

    /// The move to run, for the next [`Controller::step`] only, when that step takes a new
    /// positioning target with the trolley at rest: instead of solving its own. Path mode
    /// gives the trolley's plan its planner predicted and checked against the profile, so
    /// the trolley runs what was checked. Replans (a rope straying from the forecast) and
    /// stops are the controller's own as ever.
    pub fn schedule_plan(&mut self, plan: Plan) {
        self.scheduled_plan = Some(plan);
    }

    /// Whether a planned move (positioning, or a return after a fault) is under way, not
    /// yet at rest at its end.
    pub fn planned_move_running(&self) -> bool {
        self.law.planned_move_running()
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

    fn frequency_outputs(&self) -> (f64, f64) {
        match self.last_mode {
            Some(m) => (
                m.omega / std::f64::consts::TAU,
                self.rigid_omega / std::f64::consts::TAU,
            ),
            None => (0.0, 0.0),
        }
    }

    /// One control cycle, `dt` [s] after the previous one. Never panics; the returned
    /// acceleration is finite and within the limits for any input.
    pub fn step(&mut self, inputs: &ControllerInputs, dt: f64) -> ControllerOutputs {
        self.positioning = inputs.positioning;
        let scheduled_hoist = self.scheduled_hoist.take();
        let scheduled_plan = self.scheduled_plan.take();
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
                if dt.is_finite() && dt > 0.0 {
                    let sway = inputs.sway_angle.filter(|a| a.is_finite());
                    self.law.advance_path(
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
        // The model mass: frozen while a move of the law runs (the load cell is noisy and
        // its error would otherwise move the model under the feedforward); the classic law
        // has no such move and takes the filtered mass every cycle.
        if !self.law.moving() || decision.restart {
            self.model_mass = m;
        }
        let mode = sway_mode(&self.params, s.frequency_model, lo, self.model_mass);
        let effective_length = effective_length(&self.params, s.effective_length, lo, &mode);
        self.last_mode = Some(mode);
        self.rigid_omega = rigid_omega_sq(&self.params, lo).sqrt();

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

        let amax = s.limits.max_acceleration;
        let lag = s.drive_lag;
        let engaged = decision.blend > 0.0 && !decision.restart;
        let command = self.law.step(&LawCycle {
            inputs,
            dt,
            restart: decision.restart,
            engaged,
            mode,
            effective_length,
            measurement,
            no_source,
            demand: intent.demand.clamp(-amax, amax),
            operator_speed: intent.speed,
            operator_moves: intent.deflected,
            params: &self.params,
            model_mass: self.model_mass,
            hoist_rate: self.hoist_rate,
            scheduled_hoist,
            scheduled_plan,
        });
        // While positioning mode has the joystick released the PLC's ramp is wherever the
        // trolley's motion is (the plan's, or the PLC's own move): an operator who takes
        // the joystick ramps from there.
        if let Some(speed) = command.reference_speed {
            if inputs.positioning && !intent.deflected && self.ramp.is_some() {
                self.ramp = Some(RampState::from_speed(speed));
            }
        }
        let (acceleration, limited) =
            self.blend_and_limit(inputs, &decision, command.acceleration, dt);
        let limited = limited || (decision.mode == Mode::Active && command.correction_clamped);
        // The authority envelope: a command that reaches the drive with the trolley outside
        // it, or that would take it out within a drive lag, is not written.
        if let Some(feedforward) = command.envelope {
            let relative = acceleration - feedforward;
            // Checked once the anti-sway command is written whole: during the bumpless blend
            // the command is a mix of the operator's (the PLC's own) and a saturated anti-sway
            // one, and the gap the blend leaves is the entry the allowance starts from.
            let written = decision.mode == Mode::Active && engaged && decision.blend >= 1.0;
            if !written {
                self.authority.disengage();
            } else if !self
                .authority
                .admits(&command.deviation, relative, lag + dt)
            {
                self.authority.disengage();
                let reason = FaultReason::AuthorityExceeded;
                self.modes.fault(reason);
                self.law.reanchor();
                self.driving = false;
                let mut out = self.fault_outputs(inputs, dt, Some(reason));
                out.deviation = command.deviation;
                out.status.sensor_rejected = sensor_rejected;
                return out;
            }
        }
        let (frequency_hz, rigid_frequency_hz) = self.frequency_outputs();
        ControllerOutputs {
            acceleration,
            frequency_hz,
            rigid_frequency_hz,
            sway_angle: command.sway_angle,
            sway_rate: if command.sway_rate.is_finite() {
                command.sway_rate
            } else {
                0.0
            },
            mode: decision.mode,
            status: Status {
                positioning: command.positioning,
                target_refused: command.target_refused,
                sensor_rejected,
                ..running_status(decision.mode, no_source, limited, sensorless)
            },
            fault: None,
            anti_sway_acceleration: command.acceleration.clamp(-amax, amax),
            delay: command.delay,
            correction: command.correction,
            filtered_mass: m,
            deviation: command.deviation,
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
        let angle = self.law.fault_sway_angle();
        ControllerOutputs {
            acceleration,
            frequency_hz,
            rigid_frequency_hz,
            sway_angle: if angle.is_finite() { angle } else { 0.0 },
            sway_rate: 0.0,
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
