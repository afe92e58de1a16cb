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

use crate::control::controller::HeldReading;
use crate::control::{ControlError, Controller, ControllerInputs, ControllerOutputs, Mode};
use crate::plc::{PlcInputs, PlcOutputs, Signal, SignalSet, StatusWord};
use crate::settings::Settings;

use super::coast;
use super::consistency::{ConsistencyMonitor, Reading};
use super::fault::DaemonFault;
use super::refusal::{RefusalWatch, TargetRefusal};
use super::status::{self, StatusParts};
use super::supervisor::{Health, Supervisor, Transition};
use super::validate::{InputValidator, PhysicalLimits, Validated};

/// Largest controller step [cycle periods]; a longer gap between two reads is integrated in
/// sub-steps (the controller itself rejects steps above `control::modes::MAX_STEP_CYCLES`).
pub const SUBSTEP_PERIODS: f64 = 2.0;

/// Longest gap between two reads [cycle periods] the controller is carried across; beyond it
/// its history is stale and it restarts as after a fault.
pub const MAX_STALL_PERIODS: f64 = 100.0;

/// What one cycle decided (the loop logs, publishes metrics and writes `outputs`).
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// Time of the last read the controller stepped on (for its `dt`).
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
    /// The command the PLC forwards since the last write (`None`: bypass).
    forwarded: Option<f64>,
    /// Target refusals as events.
    refusals: RefusalWatch,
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
            forwarded: None,
            refusals: RefusalWatch::new(
                settings.controller.positioning.travel_min,
                settings.controller.positioning.travel_max,
            ),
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

    /// The supervisor's state.
    pub fn health(&self) -> Health {
        self.supervisor.health()
    }

    /// Runs one cycle. `read` is the decoded read and the time its request was sent, or the
    /// fault that prevented it; `now` is the clock when the command is about to be written
    /// (seconds, monotonic). A failed read is taken as attempted at `now`; the loop, which
    /// knows the cycle's scheduled time, calls [`CycleCore::cycle`].
    pub fn step(&mut self, read: Result<(PlcInputs, f64), DaemonFault>, now: f64) -> CycleReport {
        match read {
            Ok((raw, read_at)) => self.cycle(Ok(&raw), read_at, now),
            Err(f) => self.cycle(Err(f), now, now),
        }
    }

    /// Runs one cycle: `read` is the decoded read (or why there is none) of the request sent
    /// at `read_at` (the cycle's scheduled time); `now` is the clock when the command is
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
        if shift != 0.0 {
            self.controller.shift_coordinates(shift);
        }
        match named {
            Some(signal) => Err(DaemonFault::InconsistentInput(signal)),
            None => Ok(v),
        }
    }

    /// The residuals of the consistency check after the last read.
    pub fn residuals(&self) -> super::consistency::Residuals {
        self.consistency.residuals()
    }

    /// Steps the controller on `inputs` read at `read_at`, with the true elapsed time since
    /// its last step.
    fn step_controller(&mut self, inputs: &ControllerInputs, read_at: f64) -> ControllerOutputs {
        // The controller integrates with dt (operator motion, delay line), so it gets
        // the true elapsed time, skipped ticks included: a late cycle is covered by
        // sub-steps of at most SUBSTEP_PERIODS periods with these (latest) inputs, as
        // the PLC itself holds them. Restarting the controller instead would re-seed
        // its operator motion from the measured velocity (a lasting creep), so that
        // is kept for real gaps (no usable read, or longer than MAX_STALL_PERIODS).
        let elapsed = self.last_step_at.map(|t| (read_at - t) * self.time_scale);
        if self.gap {
            // The faulted cycles carried the operator's path (`hold_path`); the observer
            // and the modes restart from this read.
            self.controller.interrupt();
            self.gap = false;
            self.last_step_at = None;
        } else if elapsed.is_some_and(|e| e.is_nan() || e > MAX_STALL_PERIODS * self.period_s) {
            self.controller.reset();
            self.last_step_at = None;
        }
        let elapsed = match (self.last_step_at, elapsed) {
            (Some(_), Some(e)) => e.max(0.25 * self.period_s),
            _ => self.period_s,
        };
        let substeps = (elapsed / (SUBSTEP_PERIODS * self.period_s))
            .ceil()
            .max(1.0);
        let dt = elapsed / substeps;
        self.last_step_at = Some(read_at);
        for _ in 1..(substeps as u32) {
            let _ = self.controller.step(inputs, dt);
        }
        self.controller.step(inputs, dt)
    }

    fn good_cycle(&mut self, v: &Validated, read_at: f64) -> CycleReport {
        let trusted = self.supervisor.health().is_ok();
        let mut inputs = v.inputs;
        if !trusted {
            inputs.enable = false;
            inputs.shadow = false;
        }
        self.last_demand = Some((v.inputs.operator_acceleration, read_at));
        let out = self.step_controller(&inputs, read_at);
        let fault = match (out.mode, out.fault) {
            (Mode::Fault, Some(r)) => Some(DaemonFault::from_controller(r)),
            _ => None,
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
        let status_word = status_word.with(StatusWord::TARGET_REFUSED, v.target_refused);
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
            target.filter(|_| v.target_refused || v.inputs.positioning),
            v.target_refused,
            out.status.target_refused,
        );
        CycleReport {
            outputs: self.stepped_outputs(command, &out, status_word),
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
        let out = self.step_controller(&inputs, read_at);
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
        Some(CycleReport {
            outputs: self.stepped_outputs(command, &out, status_word),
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
        // The PLC drives; the operator's own motion goes on and so does the path the
        // daemon will converge on when it returns (on what the read still had).
        let fresh = matches!(
            fault,
            DaemonFault::InvalidInput(_) | DaemonFault::WriteRejected
        );
        let reading = read.ok().filter(|_| fresh).and_then(|raw| {
            let l = self.validator.limits();
            let v = raw.number(Signal::TrolleyVelocity);
            let sway = raw
                .optional(Signal::SwayAngle)
                .filter(|a| a.is_finite() && a.abs() <= l.max_abs_sway);
            let speed_reference = raw
                .optional(Signal::OperatorSpeedReference)
                .filter(|r| r.is_finite() && r.abs() <= l.max_abs_velocity);
            (v.is_finite() && v.abs() <= l.max_abs_velocity).then_some(HeldReading {
                trolley_speed: v,
                sway_angle: sway,
                speed_reference,
            })
        });
        self.controller.hold_path(self.period_s, reading);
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
mod tests {
    use super::*;
    use crate::plc::ControlWord;

    const CONTROL_ENABLE: u16 = ControlWord::ENABLE;
    const CONTROL_SHADOW: u16 = ControlWord::SHADOW;

    use crate::daemon::validate::sample_read as raw;

    /// Runs `n` good cycles of 10 ms starting at `t0`; returns the last report and the time.
    fn run(core: &mut CycleCore, t0: f64, n: usize, cw: u16, demand: f64) -> (CycleReport, f64) {
        let mut t = t0;
        let mut last = None;
        for _ in 0..n {
            let hb = (t * 100.0).round() as u16;
            let r = core.step(Ok((raw(hb, cw, demand), t)), t + 0.001);
            assert!(r.outputs.acceleration_command.is_finite());
            last = Some(r);
            t += 0.01;
        }
        (last.unwrap(), t)
    }

    #[test]
    fn enable_request_goes_active_and_sets_only_the_active_bit_family() {
        let mut core = CycleCore::new(&Settings::default()).unwrap();
        // demand 0: the fixed read stands still (a demand it never follows would be
        // `inconsistent_input`)
        let (r, _) = run(&mut core, 0.0, 200, CONTROL_ENABLE, 0.0);
        assert_eq!(r.mode, Mode::Active);
        assert!(
            r.outputs.status_word.has(StatusWord::ACTIVE),
            "{:?}",
            r.outputs.status_word
        );
        assert!(!r.outputs.status_word.has(StatusWord::FAULT));
        assert!(!r.outputs.status_word.has(StatusWord::SHADOW));
        assert!(
            r.outputs.frequency_hz > 0.09 && r.outputs.frequency_hz < 0.11,
            "{}",
            r.outputs.frequency_hz
        );
    }

    #[test]
    fn shadow_writes_the_operator_demand() {
        let mut core = CycleCore::new(&Settings::default()).unwrap();
        let (r, _) = run(&mut core, 0.0, 100, CONTROL_SHADOW | CONTROL_ENABLE, 0.37);
        assert_eq!(r.mode, Mode::Shadow);
        assert_eq!(r.outputs.acceleration_command, 0.37);
        assert!(r.outputs.status_word.has(StatusWord::SHADOW));
        assert!(!r.outputs.status_word.has(StatusWord::ACTIVE));
    }

    #[test]
    fn lost_plc_faults_at_once_writes_no_stale_command_and_recovers_with_hysteresis() {
        let mut s = Settings::default(); // 200 ms recovery = 20 cycles
        s.cycle.max_coast_ms = 0.0; // no coasting: the first missing read faults
        let mut core = CycleCore::new(&s).unwrap();
        let (_, t) = run(&mut core, 0.0, 150, CONTROL_ENABLE, 0.3);
        let hb0 = core
            .step(Err(DaemonFault::PlcUnreachable), t)
            .outputs
            .daemon_heartbeat;
        let r = core.step(Err(DaemonFault::PlcUnreachable), t + 0.01);
        assert_eq!(r.mode, Mode::Fault);
        assert_eq!(
            r.outputs.acceleration_command, 0.0,
            "no fresh demand: nothing to copy"
        );
        assert_eq!(
            r.outputs.status_word,
            StatusWord(StatusWord::FAULT | StatusWord::STALE_INPUT)
        );
        assert_eq!(
            r.outputs.daemon_heartbeat,
            hb0.wrapping_add(1),
            "heartbeat keeps counting"
        );
        assert!(r.transition.is_none(), "same fault: no new transition");
        // back: 19 good cycles still in FAULT (bypass = operator demand), the 20th recovers
        let (r, t) = run(&mut core, t + 0.02, 19, CONTROL_ENABLE, 0.3);
        assert_eq!(r.mode, Mode::Fault);
        assert_eq!(r.outputs.acceleration_command, 0.3);
        assert!(!r.outputs.status_word.has(StatusWord::ACTIVE));
        let (r, t) = run(&mut core, t, 1, CONTROL_ENABLE, 0.3);
        assert!(matches!(
            r.transition,
            Some(Transition::Recovered { cycles: 20, .. })
        ));
        let (r, _) = run(&mut core, t, 150, CONTROL_ENABLE, 0.0);
        assert_eq!(r.mode, Mode::Active);
    }

    #[test]
    fn garbage_from_the_plc_never_reaches_the_wire() {
        let mut core = CycleCore::new(&Settings::default()).unwrap();
        let values = [f64::NAN, f64::INFINITY, -1e38, 1e-45, 0.0, 1e9];
        let mut t = 0.0;
        for (i, v) in values.iter().enumerate() {
            for field in [
                Signal::TrolleyPosition,
                Signal::TrolleyVelocity,
                Signal::CableLength,
                Signal::Mass,
                Signal::SwayAngle,
                Signal::OperatorAcceleration,
            ] {
                let r = raw(i as u16 * 8 + field as u16, CONTROL_ENABLE, 0.2).with(field, *v);
                let rep = core.step(Ok((r, t)), t);
                let o = rep.outputs;
                assert!(o.acceleration_command.is_finite() && o.acceleration_command.abs() <= 10.0);
                assert!(o.frequency_hz.is_finite() && o.sway_angle.is_finite());
                if rep.fault.is_some() {
                    assert!(!o.status_word.has(StatusWord::ACTIVE));
                }
                t += 0.01;
            }
        }
    }

    #[test]
    fn shutdown_clears_active_and_copies_a_fresh_demand_only() {
        let mut core = CycleCore::new(&Settings::default()).unwrap();
        let (_, t) = run(&mut core, 0.0, 50, CONTROL_ENABLE, 0.25);
        let o = core.shutdown_outputs(t);
        assert_eq!(o.status_word, StatusWord(0));
        assert_eq!(o.acceleration_command, 0.25);
        let o = core.shutdown_outputs(t + 1.0);
        assert_eq!(
            o.acceleration_command, 0.0,
            "demand older than its TTL is not copied"
        );
    }

    /// Defect: bypass copied the operator demand unclamped (5.0 m/s^2 was written while
    /// `max_acceleration` is 1). Every mode clamps, flags bit 6.
    #[test]
    fn the_operator_demand_is_clamped_to_the_limits_in_every_mode() {
        for cw in [0, CONTROL_SHADOW | CONTROL_ENABLE, CONTROL_ENABLE] {
            let mut core = CycleCore::new(&Settings::default()).unwrap();
            let (r, t) = run(&mut core, 0.0, 50, cw, 5.0);
            assert_eq!(r.outputs.acceleration_command.abs(), 1.0, "cw {cw}: {r:?}");
            assert!(r.outputs.status_word.has(StatusWord::COMMAND_LIMITED));
            let (r, t) = run(&mut core, t, 5, cw, -7.5);
            assert!(r.outputs.acceleration_command >= -1.0, "{r:?}");
            assert!(r.outputs.status_word.has(StatusWord::COMMAND_LIMITED));
            // FAULT (an invalid cable length): bypass copies the demand, clamped
            let bad = raw(4242, cw, 5.0).with(Signal::CableLength, f64::NAN);
            let r = core.step(Ok((bad, t)), t);
            assert_eq!(r.mode, Mode::Fault);
            assert_eq!(r.outputs.acceleration_command, 1.0);
            assert!(r.outputs.status_word.has(StatusWord::COMMAND_LIMITED));
            // the last fresh demand (-7.5), clamped
            assert_eq!(core.shutdown_outputs(t).acceleration_command, -1.0);
        }
        // within the limits: not flagged, copied exactly
        let mut core = CycleCore::new(&Settings::default()).unwrap();
        let (r, _) = run(&mut core, 0.0, 50, 0, 0.4);
        assert_eq!(r.outputs.acceleration_command, 0.4);
        assert!(!r.outputs.status_word.has(StatusWord::COMMAND_LIMITED));
    }

    /// Defect: a write the PLC refuses left the daemon ACTIVE. It is a fault
    /// (`write_rejected`) from the next cycle until writes are taken again.
    #[test]
    fn a_refused_write_faults_the_next_cycle_and_recovers_with_hysteresis() {
        let mut core = CycleCore::new(&Settings::default()).unwrap();
        // The fixed read stands still: ACTIVE on it with demand 0 (a demand the velocity
        // never follows is `inconsistent_input`).
        let (r, t) = run(&mut core, 0.0, 200, CONTROL_ENABLE, 0.0);
        assert_eq!(r.mode, Mode::Active);
        core.write_done(Some(DaemonFault::WriteRejected));
        let r = core.step(Ok((raw(5000, CONTROL_ENABLE, 0.3), t)), t);
        assert_eq!(r.fault, Some(DaemonFault::WriteRejected));
        assert_eq!(r.mode, Mode::Fault);
        assert!(!r.outputs.status_word.has(StatusWord::ACTIVE));
        assert!(r.outputs.status_word.has(StatusWord::FAULT));
        assert_eq!(r.outputs.acceleration_command, 0.3, "bypass: the demand");
        assert!(matches!(
            r.transition,
            Some(Transition::Faulted {
                reason: DaemonFault::WriteRejected,
                ..
            })
        ));
        // still refused: same episode, no new transition
        core.write_done(Some(DaemonFault::WriteRejected));
        let r = core.step(Ok((raw(5001, CONTROL_ENABLE, 0.3), t + 0.01)), t + 0.01);
        assert!(r.transition.is_none() && r.mode == Mode::Fault);
        core.write_done(None);
        let (r, _) = run(&mut core, t + 0.02, 200, CONTROL_ENABLE, 0.0);
        assert_eq!(r.mode, Mode::Active);
    }

    /// Defect: a raw mass above `controller.mass_max` stayed ACTIVE for 2 s (the check was on
    /// the filtered mass). It faults on the first such read.
    #[test]
    fn a_raw_mass_above_mass_max_faults_at_once() {
        let mut core = CycleCore::new(&Settings::default()).unwrap(); // mass_max 100 t
        let (r, t) = run(&mut core, 0.0, 200, CONTROL_ENABLE, 0.0);
        assert_eq!(r.mode, Mode::Active);
        let heavy = raw(6000, CONTROL_ENABLE, 0.0).with(Signal::Mass, 150_000.0);
        let r = core.step(Ok((heavy, t)), t);
        assert_eq!(
            r.fault,
            Some(DaemonFault::Controller(
                crate::control::FaultReason::MassOutOfRange
            ))
        );
        assert!(!r.outputs.status_word.has(StatusWord::ACTIVE));
    }

    #[test]
    fn payload_offset_is_the_equivalent_pendulum_length_times_the_angle() {
        // f of a 25 m simple pendulum: L_e = g / w^2 = 25 m, phi = 0.01 rad -> 0.25 m.
        let f = (9.81f64 / 25.0).sqrt() / (2.0 * std::f64::consts::PI);
        assert!((payload_offset(9.81, f, 0.01) - 0.25).abs() < 1e-12);
        assert!((payload_offset(9.81, f, -0.02) + 0.5).abs() < 1e-12);
        assert!(payload_offset(9.81, 0.0, 0.01).is_nan());
        assert!(payload_offset(9.81, f, f64::NAN).is_nan());
    }
}
