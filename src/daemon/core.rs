//! One control cycle, without I/O: validated read -> supervisor -> `Controller::step` ->
//! the registers to write. The tokio loop ([`super::cycle`]) only adds the clock and the
//! Modbus session around [`CycleCore::step`].
//!
//! Safety rules enforced here:
//! - ACTIVE is set only when the supervisor trusts the inputs and the controller is active.
//! - The command register never carries NaN/infinity: bypass writes the operator demand of
//!   this cycle's read whenever that demand is itself usable (whatever else in the read is
//!   wrong), and 0 only when there is no fresh demand to copy (no read, an expired read, a
//!   frozen PLC, or the demand itself invalid); the PLC ignores the register then, since
//!   ACTIVE is clear.
//! - Every command written, in every mode (bypass, SHADOW, FAULT, coasting, shutdown), is
//!   within `controller.limits.max_acceleration`: a larger operator demand is clamped and
//!   flagged (status bit 6, command limited).
//! - A write the PLC refused (a Modbus exception on the write) is a fault
//!   (`write_rejected`) for the next cycle: a PLC that does not take the command must not
//!   be told it is ACTIVE.
//! - While the supervisor is in FAULT (including the recovery hysteresis) the controller runs
//!   with the enable request masked, so it tracks the crane and switches in bumplessly.
//! - Every validated read is also checked against the others ([`super::consistency`]): a
//!   signal that disagrees is FAULT `inconsistent_input` (status bit 13), bypass like an
//!   invalid value, and the controller restarts from the crane's state once it agrees again.

use crate::control::controller::{HeldReading, MAX_HOLD};
use crate::control::feedforward::planner::{HoistForecast, Plan};
use crate::control::{ControlError, Controller, ControllerInputs, ControllerOutputs, Mode};
use crate::plc::{PlcInputs, PlcOutputs, Signal, SignalSet, StatusWord};
use crate::settings::Settings;

use super::coast;
use super::consistency::{ConsistencyMonitor, Reading};
use super::fault::DaemonFault;
use super::path_mode::{PathJob, PathMode, PathReason, PathState, PathStep};
use super::refusal::{RefusalWatch, TargetRefusal};
use super::status::{self, StatusParts};
use super::supervisor::{Health, Supervisor, Transition};
use super::target_frame::TargetFrame;
use super::validate::{InputValidator, PhysicalLimits, Validated};

/// Largest controller step [cycle periods]; a longer gap between two reads is integrated in
/// sub-steps. The time step is the cycle core's to get right, not a check of the
/// controller's: the core knows when each read was sent, so every step it takes is at
/// least a quarter period and at most this (a gap beyond [`MAX_STALL_PERIODS`] restarts the
/// controller instead), well inside what the controller can integrate
/// (`control::modes::MAX_STEP_CYCLES`, its defensive line).
pub const SUBSTEP_PERIODS: f64 = 2.0;

const _: () = assert!(SUBSTEP_PERIODS <= crate::control::modes::MAX_STEP_CYCLES);

/// Longest gap between two reads [cycle periods] the controller is carried across; beyond it
/// its history is stale and it restarts as after a fault.
pub const MAX_STALL_PERIODS: f64 = 100.0;

/// What one cycle decided (the loop logs, publishes metrics and writes `outputs`).
#[derive(Debug, Clone, PartialEq)]
pub struct CycleReport {
    /// The registers to write this cycle.
    pub outputs: PlcOutputs,
    /// This cycle's fault, if any.
    pub fault: Option<DaemonFault>,
    /// A supervisor transition to log once.
    pub transition: Option<Transition>,
    /// The validated inputs, when the read was usable.
    pub inputs: Option<ControllerInputs>,
    /// The controller's outputs, when it ran.
    pub controller: Option<ControllerOutputs>,
    /// The mode published (FAULT whenever the supervisor is not healthy).
    pub mode: Mode,
    /// Input signals whose value was not used as read this cycle (a value fault's signal
    /// included): what `antisway_invalid_inputs_total` counts.
    pub rejected: SignalSet,
    /// The read was late or missing and the controller coasted on its model (status bit
    /// 11); `inputs` are then the predicted ones.
    pub coasting: bool,
    /// Payload offset from below the trolley [m]: L_e phi with the equivalent pendulum
    /// length L_e = g / w^2 of the frequency in use and the sway angle in use; NaN without
    /// a controller step.
    pub payload_offset: f64,
    /// Input signals judged inconsistent this cycle: the signal of an `inconsistent_input`
    /// fault, and the sway sensor when the controller's sway monitor rejects it against the
    /// model (what `antisway_inconsistent_inputs_total` counts).
    pub inconsistent: SignalSet,
    /// A target refusal that started this cycle (counted and logged once).
    pub target_refusal: Option<TargetRefusal>,
    /// Path mode this cycle.
    pub path: PathReport,
}

/// What path mode did in one cycle (metrics, `/live`, logs).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PathReport {
    pub state: PathState,
    /// Status bit 14 was written.
    pub active: bool,
    /// Status bit 15 and its reason.
    pub reason: Option<PathReason>,
    /// A refusal or stop that started this cycle, with its message (count and log once).
    pub event: Option<(PathReason, String)>,
    /// The hoist speed command written [m/s].
    pub hoist_speed: f64,
    /// The clearance monitor's margin [m] (NaN without a running move).
    pub margin: f64,
    /// The rope's deviation from the running plan, when the hoist's envelope checked it.
    pub hoist_deviation: Option<crate::control::path::hoist_authority::HoistDeviation>,
}

/// L_e phi with L_e = g / (2 pi f)^2 [m]; NaN unless every factor is usable.
fn payload_offset(g: f64, frequency_hz: f64, sway_angle: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let x = g / (w * w) * sway_angle;
    if frequency_hz > 0.0 && x.is_finite() {
        x
    } else {
        f64::NAN
    }
}

/// The per-cycle state of the daemon: validator, supervisor, controller, heartbeat.
#[derive(Debug)]
pub struct CycleCore {
    validator: InputValidator,
    supervisor: Supervisor,
    controller: Controller,
    /// The controller's cycle period [s of crane time].
    period_s: f64,
    /// Crane seconds per wall second (`cycle.time_scale`; 1 on a real crane).
    time_scale: f64,
    heartbeat: u16,
    /// Time of the last cycle the controller was advanced on, stepped on a read or its
    /// operator path carried through a faulted cycle (for its `dt`).
    last_step_at: Option<f64>,
    /// The controller's history is broken (no usable read since its last step).
    gap: bool,
    /// The last fresh, validated operator demand and when it was read.
    last_demand: Option<(f64, f64)>,
    max_age_s: f64,
    /// `cycle.max_coast_ms` [s].
    max_coast_s: f64,
    /// What a coast goes on from: the last trusted cycle (or coast step).
    coast: Option<CoastState>,
    /// `controller.limits.max_acceleration`: the bound of every written command.
    max_command: f64,
    /// The last write's failure, reported at the next cycle (see [`CycleCore::write_done`]).
    write_fault: Option<DaemonFault>,
    /// The signals checked against each other.
    consistency: ConsistencyMonitor,
    /// Whose coordinates the positioning target is in (`target_frame`).
    target_frame: TargetFrame,
    /// The command the PLC forwards since the last write (`None`: bypass).
    forwarded: Option<f64>,
    /// Target refusals as events.
    refusals: RefusalWatch,
    /// Path mode (control word bit 3).
    path: PathMode,
}

/// The state a coast predicts from.
#[derive(Debug, Clone, Copy)]
struct CoastState {
    /// The inputs of the last step (read, or predicted while coasting).
    inputs: ControllerInputs,
    /// The command written on that step [m/s^2].
    command: f64,
    /// When the last good read was requested [s]: coasting ends `max_coast_s` after it.
    read_at: f64,
    /// When `inputs` hold [s].
    at: f64,
}

impl CycleCore {
    /// Builds the core from validated settings.
    pub fn new(settings: &Settings) -> Result<Self, ControlError> {
        let time_scale = settings.cycle.time_scale;
        let period_s = settings.cycle.crane_period_s();
        let mut controller_settings = settings.controller.clone();
        controller_settings.operator_ramp = settings.plc.drive;
        let controller = Controller::new(settings.crane, controller_settings, period_s)?;
        Ok(Self {
            validator: InputValidator::new(PhysicalLimits::for_settings(settings), &settings.cycle),
            supervisor: Supervisor::new(settings.cycle.recovery_s()),
            controller,
            period_s,
            time_scale,
            heartbeat: 0,
            last_step_at: None,
            gap: false,
            last_demand: None,
            max_age_s: settings.cycle.max_input_age_ms / 1000.0,
            max_coast_s: settings.cycle.max_coast_ms / 1000.0,
            coast: None,
            max_command: settings.controller.limits.max_acceleration,
            write_fault: None,
            consistency: ConsistencyMonitor::new(settings.controller.limits.max_acceleration)
                .with_drive_lag(settings.controller.drive_lag),
            target_frame: TargetFrame::default(),
            forwarded: None,
            refusals: RefusalWatch::new(
                settings.controller.positioning.travel_min,
                settings.controller.positioning.travel_max,
            ),
            path: PathMode::new(settings.path.clone(), settings.crane),
        })
    }

    /// Tells the core how this cycle's write went (`None`: acknowledged). A refused write
    /// (Modbus exception) faults the next cycle as `write_rejected`; a lost connection is
    /// seen by the next read anyway.
    pub fn write_done(&mut self, fault: Option<DaemonFault>) {
        self.write_fault = fault;
    }

    /// The registers of a cycle the controller stepped on (good or coasting).
    fn stepped_outputs(
        &self,
        command: f64,
        out: &ControllerOutputs,
        status_word: StatusWord,
    ) -> PlcOutputs {
        PlcOutputs {
            acceleration_command: command,
            frequency_hz: finite_or_zero(out.frequency_hz),
            sway_angle: finite_or_zero(out.sway_angle),
            daemon_heartbeat: self.heartbeat,
            status_word,
            hoist_speed_command: 0.0,
        }
    }

    /// The payload offset of a controller step (see [`CycleReport::payload_offset`]).
    fn payload_offset(&self, out: &ControllerOutputs) -> f64 {
        payload_offset(self.controller.params().g, out.frequency_hz, out.sway_angle)
    }

    /// `command` within the command limit, and whether it had to be clamped. A non-finite
    /// value becomes 0 (the callers only pass finite ones).
    fn limit(&self, command: f64) -> (f64, bool) {
        if !command.is_finite() {
            return (0.0, true);
        }
        let c = command.clamp(-self.max_command, self.max_command);
        (c, c != command)
    }

    /// A path plan to compute off the cycle thread (hand the answer to
    /// [`CycleCore::path_planned`]).
    pub fn take_path_job(&mut self) -> Option<PathJob> {
        self.path.take_job()
    }

    /// The planner's answer to a [`PathJob`], at wall time `now` [s].
    pub fn path_planned(
        &mut self,
        id: u64,
        result: Result<crate::control::path::PathPlan, crate::control::path::PathRefusal>,
        now: f64,
    ) {
        self.path.planned(id, result, now * self.time_scale);
    }

    /// Whether the PLC's obstacle profile should be read now (wall time [s]).
    pub fn profile_due(&self, now: f64) -> bool {
        self.path.profile_due(now)
    }

    /// The result of a profile read tried at wall time `at` (`None`: it failed).
    pub fn profile_read(&mut self, bins: Option<Vec<f64>>, at: f64) {
        self.path.profile_read(bins, at);
    }

    /// The supervisor's state.
    pub fn health(&self) -> Health {
        self.supervisor.health()
    }

    /// Runs one cycle. `read` is the decoded read and the time its request was sent, or the
    /// fault that prevented it; `now` is the clock when the command is about to be written
    /// (seconds, monotonic). A failed read is taken as attempted at `now`; the loop, which
    /// knows when its request went out, calls [`CycleCore::cycle`].
    pub fn step(&mut self, read: Result<(PlcInputs, f64), DaemonFault>, now: f64) -> CycleReport {
        match read {
            Ok((raw, read_at)) => self.cycle(Ok(&raw), read_at, now),
            Err(f) => self.cycle(Err(f), now, now),
        }
    }

    /// Runs one cycle: `read` is the decoded read (or why there is none) of the request sent
    /// at `read_at` (when the cycle sent its request); `now` is the clock when the command is
    /// about to be written (seconds, monotonic).
    pub fn cycle(
        &mut self,
        read: Result<&PlcInputs, DaemonFault>,
        read_at: f64,
        now: f64,
    ) -> CycleReport {
        let report = self.run_cycle(read, read_at, now);
        // What the PLC forwards to the drive until the next read: the command written with
        // the ACTIVE bit (the consistency check holds the velocity against it).
        let o = &report.outputs;
        self.forwarded = (o.status_word.has(StatusWord::ACTIVE)
            && !o.status_word.has(StatusWord::FAULT))
        .then_some(o.acceleration_command);
        report
    }

    fn run_cycle(
        &mut self,
        read: Result<&PlcInputs, DaemonFault>,
        read_at: f64,
        now: f64,
    ) -> CycleReport {
        let checked = match read {
            Ok(raw) => self.validator.check(raw, read_at, now),
            Err(f) => Err(f),
        };
        // A plausible read whose signals disagree is not acted on either.
        let checked = checked.and_then(|v| self.consistent(v, read_at, now));
        // A refused write of the previous cycle faults this one (the read itself was fine).
        let checked = match (checked, self.write_fault.take()) {
            (Ok(_), Some(w)) => Err(w),
            (c, _) => c,
        };
        self.heartbeat = self.heartbeat.wrapping_add(1);
        match checked {
            Ok(v) => self.good_cycle(&v, read_at),
            Err(fault) => {
                if let Some(report) = self.coast(fault, read_at, now) {
                    return report;
                }
                self.bad_cycle(read, fault, read_at)
            }
        }
    }

    /// `v` if its signals agree with each other and with the previous reads.
    fn consistent(
        &mut self,
        v: Validated,
        read_at: f64,
        now: f64,
    ) -> Result<Validated, DaemonFault> {
        let i = &v.inputs;
        let reading = Reading {
            position: i.trolley_position,
            velocity: i.trolley_velocity,
            cable_length: i.cable_length,
            mass: i.mass,
            // the validator has bounded now - read_at by the read's time to live
            skew: (now - read_at) * self.time_scale,
            commanded: self.forwarded,
        };
        let named = self.consistency.check(&reading, read_at * self.time_scale);
        // A position episode over: the reading's coordinates moved by this much, not the
        // trolley (a re-homed encoder); the operator's path follows them.
        let shift = self.consistency.take_coordinate_shift();
        // A positioning target given before the coordinates moved under a running move is
        // not driven toward in the new ones (`target_frame`): the fault is held, the PLC
        // drives. Otherwise the path follows the new coordinates.
        self.target_frame
            .observe(i.target_position.filter(|_| i.positioning));
        if shift != 0.0 {
            if self
                .target_frame
                .takes(self.controller.planned_move_running())
            {
                self.target_frame.add(shift);
            } else {
                self.controller.shift_coordinates(shift);
            }
        }
        let frame_moved = self.target_frame.holding();
        match named {
            Some(signal) => Err(DaemonFault::InconsistentInput(signal)),
            None if frame_moved => Err(DaemonFault::InconsistentInput(Signal::TrolleyPosition)),
            None => Ok(v),
        }
    }

    /// The residuals of the consistency check after the last read.
    pub fn residuals(&self) -> super::consistency::Residuals {
        self.consistency.residuals()
    }

    /// Steps the controller on path mode's step of the read at `read_at` (its inputs, and a
    /// running move's hoist schedule and trolley plan), with the true elapsed time since its
    /// last step; path mode is told the sway the step used.
    fn step_controller(&mut self, path: &PathStep, read_at: f64) -> ControllerOutputs {
        let out = self.step_controller_on(
            &path.inputs,
            path.hoist_schedule,
            path.trolley_plan,
            read_at,
        );
        self.path.note_sway(out.sway_angle, out.sway_rate);
        out
    }

    fn step_controller_on(
        &mut self,
        inputs: &ControllerInputs,
        schedule: Option<HoistForecast>,
        plan: Option<Plan>,
        read_at: f64,
    ) -> ControllerOutputs {
        // The controller integrates with dt (operator motion, delay line), so it gets
        // the true elapsed time, skipped ticks included: a late cycle is covered by
        // sub-steps of at most SUBSTEP_PERIODS periods with these (latest) inputs, as
        // the PLC itself holds them. Restarting the controller instead would re-seed
        // its operator motion from the measured velocity (a lasting creep), so that
        // is kept for real gaps (no usable read, or longer than MAX_STALL_PERIODS).
        let elapsed = self.last_step_at.map(|t| (read_at - t) * self.time_scale);
        if self.gap {
            // The faulted cycles carried the operator's path (`hold_path`) up to the last
            // of them; the observer and the modes restart from this read, which steps on
            // the time since that cycle.
            self.controller.interrupt();
            self.gap = false;
        }
        if elapsed.is_some_and(|e| e.is_nan() || e > MAX_STALL_PERIODS * self.period_s) {
            self.controller.reset();
            self.last_step_at = None;
        }
        let elapsed = match (self.last_step_at, elapsed) {
            (Some(_), Some(e)) => e.max(0.25 * self.period_s),
            _ => self.period_s,
        };
        let (substeps, dt) = self.substeps(elapsed);
        self.last_step_at = Some(read_at);
        // Path mode's hoist schedule holds for every sub-step of this cycle (each step
        // consumes it).
        let schedule = |c: &mut Controller| {
            if let Some(f) = schedule {
                c.schedule_hoist(f);
            }
            if let Some(p) = plan {
                c.schedule_plan(p);
            }
        };
        for _ in 1..substeps {
            schedule(&mut self.controller);
            let _ = self.controller.step(inputs, dt);
        }
        schedule(&mut self.controller);
        self.controller.step(inputs, dt)
    }

    /// `elapsed` [s] in equal sub-steps of at most [`SUBSTEP_PERIODS`] periods: how many,
    /// and each one's length.
    fn substeps(&self, elapsed: f64) -> (u32, f64) {
        let n = (elapsed / (SUBSTEP_PERIODS * self.period_s))
            .ceil()
            .max(1.0);
        (n as u32, elapsed / n)
    }

    fn good_cycle(&mut self, v: &Validated, read_at: f64) -> CycleReport {
        let trusted = self.supervisor.health().is_ok();
        let mut inputs = v.inputs;
        if !trusted {
            inputs.enable = false;
            inputs.shadow = false;
        }
        self.last_demand = Some((v.inputs.operator_acceleration, read_at));
        // Path mode acts only while the daemon drives: trusted, asked to, and its last
        // write forwarded (ACTIVE without FAULT).
        let drives = trusted && inputs.enable && !inputs.shadow && self.forwarded.is_some();
        let path = self.path.cycle(
            &inputs,
            v.path,
            drives,
            true,
            read_at * self.time_scale,
            read_at,
        );
        let out = self.step_controller(&path, read_at);
        // The hoist's envelope refused the path's hoist command (bit 14 is then clear): the
        // trolley's command is not written either, bypass as at the trolley's envelope.
        let fault = match (out.mode, out.fault) {
            (Mode::Fault, Some(r)) => Some(DaemonFault::from_controller(r)),
            _ => path.hoist_refused.then_some(DaemonFault::HoistAuthority),
        };
        let transition = self.supervisor.observe(fault, read_at);
        let health = self.supervisor.health();
        let demand = v.inputs.operator_acceleration;
        let command = if health.is_ok() && out.acceleration.is_finite() {
            out.acceleration
        } else {
            demand
        };
        let (command, limited) = self.limit(command);
        self.coast = (health.is_ok() && fault.is_none()).then_some(CoastState {
            inputs: v.inputs,
            command,
            read_at,
            at: read_at,
        });
        let status_word = status::compose(&StatusParts {
            health,
            fault,
            controller: Some(&out),
            sway_rejected: v.sway_rejected(),
            mass_held: v.mass_held && fault.is_none(),
        })
        .with(StatusWord::COMMAND_LIMITED, limited || out.status.limited);
        let mode = if health.is_ok() {
            out.mode
        } else {
            Mode::Fault
        };
        // While path mode moves the crane, the positioning target is the path's own (a
        // hold where the trolley is, then the target): not the PLC's to be refused.
        let path_drives = matches!(
            path.state,
            PathState::Planning | PathState::Running | PathState::Stopping | PathState::Done
        );
        let status_word = status_word
            .with(StatusWord::TARGET_REFUSED, v.target_refused)
            .without(StatusWord::TARGET_REFUSED, path_drives && !v.target_refused);
        let (status_word, hoist_speed) = path_bits(status_word, &path);
        let mut rejected = v.rejected;
        let mut inconsistent = SignalSet::EMPTY;
        if out.status.sensor_rejected {
            rejected.insert(Signal::SwayAngle);
            inconsistent.insert(Signal::SwayAngle);
        }
        let target = if v.target_refused {
            v.raw_target
        } else {
            v.inputs.target_position
        };
        let target_refusal = self.refusals.observe(
            target.filter(|_| v.target_refused || (v.inputs.positioning && !path_drives)),
            v.target_refused,
            out.status.target_refused && !path_drives,
        );
        let mut outputs = self.stepped_outputs(command, &out, status_word);
        outputs.hoist_speed_command = hoist_speed;
        CycleReport {
            outputs,
            fault,
            transition,
            inputs: Some(v.inputs),
            controller: Some(out),
            mode,
            rejected,
            coasting: false,
            payload_offset: self.payload_offset(&out),
            inconsistent,
            target_refusal,
            path: PathReport::of(path, hoist_speed),
        }
    }

    /// A late or missing read while everything was trusted: the controller goes on from
    /// its model (predicted trolley state, observer without a measurement) as long as the
    /// last good read is within `cycle.max_coast_ms` and its time to live. `None`: FAULT.
    fn coast(&mut self, fault: DaemonFault, read_at: f64, now: f64) -> Option<CycleReport> {
        let c = self.coast?;
        let coastable = matches!(
            fault,
            DaemonFault::PlcTimeout
                | DaemonFault::PlcUnreachable
                | DaemonFault::PlcProtocol
                | DaemonFault::StaleInput
        );
        let within = read_at - c.read_at <= self.max_coast_s + coast::TIME_SLACK
            && now - c.read_at <= self.max_age_s;
        if !(coastable && within && self.supervisor.health().is_ok()) {
            return None;
        }
        let inputs = coast::predict(&c.inputs, c.command, (read_at - c.at) * self.time_scale);
        let requested = self.path.requested();
        let path = self.path.cycle(
            &inputs,
            requested,
            true,
            false,
            read_at * self.time_scale,
            read_at,
        );
        let out = self.step_controller(&path, read_at);
        if out.mode == Mode::Fault || !out.acceleration.is_finite() {
            return None;
        }
        let (command, limited) = self.limit(out.acceleration);
        self.coast = Some(CoastState {
            inputs,
            command,
            at: read_at,
            ..c
        });
        let status_word = status::compose(&StatusParts {
            health: self.supervisor.health(),
            fault: None,
            controller: Some(&out),
            sway_rejected: false,
            mass_held: false,
        })
        .with(StatusWord::COASTING, true)
        .with(StatusWord::COMMAND_LIMITED, limited || out.status.limited);
        let (status_word, hoist_speed) = path_bits(status_word, &path);
        let mut outputs = self.stepped_outputs(command, &out, status_word);
        outputs.hoist_speed_command = hoist_speed;
        Some(CycleReport {
            outputs,
            fault: None,
            transition: None,
            inputs: Some(inputs),
            controller: Some(out),
            mode: out.mode,
            rejected: SignalSet::EMPTY,
            coasting: true,
            payload_offset: self.payload_offset(&out),
            inconsistent: SignalSet::EMPTY,
            target_refusal: None,
            path: PathReport::of(path, hoist_speed),
        })
    }

    fn bad_cycle(
        &mut self,
        read: Result<&PlcInputs, DaemonFault>,
        fault: DaemonFault,
        read_at: f64,
    ) -> CycleReport {
        self.gap = true;
        self.coast = None;
        // The PLC has both axes now; a running path move is over.
        self.path.interrupt();
        // The PLC drives; the operator's own motion goes on and so does the path the
        // daemon will converge on when it returns (on what the read still had). A fresh
        // read that failed on one value, or whose signals disagree, still has the
        // joystick's speed reference, which no residual judges: the operator's path runs
        // on it for as long as the fault lasts (not only `MAX_HOLD` on the last one).
        // The trolley's own speed and the sway reading only when the fault is not theirs
        // (a NaN or disagreeing trolley signal: the PLC's ramp stands in for the speed).
        let (fresh, trolley_trusted) = match fault {
            DaemonFault::InvalidInput(_)
            | DaemonFault::WriteRejected
            | DaemonFault::ModeFlapping => (true, true),
            DaemonFault::InconsistentInput(sig) => (
                true,
                !matches!(sig, Signal::TrolleyPosition | Signal::TrolleyVelocity),
            ),
            _ => (false, false),
        };
        let reading = read.ok().filter(|_| fresh).and_then(|raw| {
            let l = self.validator.limits();
            let v = raw.number(Signal::TrolleyVelocity);
            let trolley_speed = if trolley_trusted && v.is_finite() && v.abs() <= l.max_abs_velocity
            {
                v
            } else {
                f64::NAN
            };
            let sway = raw
                .optional(Signal::SwayAngle)
                .filter(|a| trolley_trusted && a.is_finite() && a.abs() <= l.max_abs_sway);
            let speed_reference = raw
                .optional(Signal::OperatorSpeedReference)
                .filter(|r| r.is_finite() && r.abs() <= l.max_abs_velocity);
            (trolley_speed.is_finite() || speed_reference.is_some()).then_some(HeldReading {
                trolley_speed,
                sway_angle: sway,
                speed_reference,
            })
        });
        // The operator's path keeps the time that passed, not one period per faulted
        // cycle: a read that waited for its timeout, or a stalled host, skips ticks, and
        // the PLC's ramp ran on meanwhile (a path short of that time would end short of
        // where the operator stops). Beyond `MAX_HOLD` the path is not carried anyway.
        let elapsed = match self.last_step_at.map(|t| (read_at - t) * self.time_scale) {
            Some(e) if e.is_finite() => e.clamp(0.25 * self.period_s, MAX_HOLD + self.period_s),
            _ => self.period_s,
        };
        let (substeps, dt) = self.substeps(elapsed);
        for _ in 0..substeps {
            self.controller.hold_path(dt, reading);
        }
        self.last_step_at = Some(read_at);
        let transition = self.supervisor.observe(Some(fault), read_at);
        let health = self.supervisor.health();
        // Copy the operator demand whenever this very read delivered a usable one
        // (e.g. the cable length was NaN but the demand is fine).
        let limits = self.validator.limits();
        let (demand, rejected) = match (read, fault) {
            (Ok(raw), DaemonFault::WriteRejected) => {
                let d = raw.number(Signal::OperatorAcceleration);
                (
                    if limits.demand_usable(d) { d } else { 0.0 },
                    SignalSet::EMPTY,
                )
            }
            (Ok(raw), DaemonFault::InvalidInput(sig)) => {
                let mut rejected = SignalSet::EMPTY;
                rejected.insert(sig);
                let d = raw.number(Signal::OperatorAcceleration);
                (if limits.demand_usable(d) { d } else { 0.0 }, rejected)
            }
            (_, DaemonFault::HeartbeatFrozen) => {
                let mut rejected = SignalSet::EMPTY;
                rejected.insert(Signal::PlcHeartbeat);
                (0.0, rejected)
            }
            // Signals that disagree, or a flapping mode request: the demand of the same
            // read is still the operator's.
            (Ok(raw), DaemonFault::InconsistentInput(_) | DaemonFault::ModeFlapping) => {
                let mut rejected = SignalSet::EMPTY;
                if let Some(sig) = fault.signal() {
                    rejected.insert(sig);
                }
                let d = raw.number(Signal::OperatorAcceleration);
                (if limits.demand_usable(d) { d } else { 0.0 }, rejected)
            }
            _ => (0.0, SignalSet::EMPTY),
        };
        let (demand, limited) = self.limit(demand);
        let status_word = status::compose(&StatusParts {
            health,
            fault: Some(fault),
            controller: None,
            sway_rejected: false,
            mass_held: false,
        })
        .with(StatusWord::COMMAND_LIMITED, limited);
        CycleReport {
            outputs: PlcOutputs {
                acceleration_command: demand,
                frequency_hz: 0.0,
                sway_angle: 0.0,
                daemon_heartbeat: self.heartbeat,
                status_word,
                hoist_speed_command: 0.0,
            },
            fault: Some(fault),
            transition,
            inputs: None,
            controller: None,
            mode: Mode::Fault,
            rejected,
            coasting: false,
            payload_offset: f64::NAN,
            inconsistent: match fault {
                DaemonFault::InconsistentInput(_) => rejected,
                _ => SignalSet::EMPTY,
            },
            target_refusal: None,
            path: PathReport {
                state: self.path.state(),
                margin: f64::NAN,
                ..PathReport::default()
            },
        }
    }

    /// The registers to write when stopping: ACTIVE cleared (status word 0 = OFF), command =
    /// the last operator demand if it is still within its time to live at `now`, else 0, and
    /// the heartbeat advanced once more so the PLC sees the write.
    pub fn shutdown_outputs(&mut self, now: f64) -> PlcOutputs {
        self.heartbeat = self.heartbeat.wrapping_add(1);
        let command = match self.last_demand {
            Some((d, at)) if now - at <= self.max_age_s && d.is_finite() => self.limit(d).0,
            _ => 0.0,
        };
        PlcOutputs {
            acceleration_command: command,
            frequency_hz: 0.0,
            sway_angle: 0.0,
            daemon_heartbeat: self.heartbeat,
            status_word: StatusWord::default(),
            hoist_speed_command: 0.0,
        }
    }
}

/// Status bits 14 and 15 and the hoist speed command of a stepped cycle: bit 14 and a
/// non-zero command only on a write the PLC forwards (ACTIVE, FAULT clear).
fn path_bits(status_word: StatusWord, path: &PathStep) -> (StatusWord, f64) {
    let active = path.active && status_word.forwardable();
    let w = status_word
        .with(StatusWord::PATH_ACTIVE, active)
        .with(StatusWord::PATH_REFUSED, path.reason.is_some());
    (
        w,
        if active {
            finite_or_zero(path.hoist_speed)
        } else {
            0.0
        },
    )
}

impl PathReport {
    fn of(step: PathStep, hoist_speed: f64) -> Self {
        Self {
            state: step.state,
            active: hoist_speed != 0.0 || step.active,
            reason: step.reason,
            event: step.event,
            hoist_speed,
            margin: step.margin,
            hoist_deviation: step.hoist_deviation,
        }
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests;
