//! One control cycle, without I/O: validated read -> supervisor -> `Controller::step` ->
//! the registers to write. The tokio loop ([`super::cycle`]) only adds the clock and the
//! Modbus session around [`CycleCore::step`].
//!
//! Safety rules enforced here:
//! - ACTIVE is set only when the supervisor trusts the inputs and the controller is active.
//! - The command register never carries NaN/infinity: bypass writes the (validated) operator
//!   demand, and 0 when there is no fresh demand to copy (the PLC ignores the register then,
//!   since ACTIVE is clear).
//! - While the supervisor is in FAULT (including the recovery hysteresis) the controller runs
//!   with the enable request masked, so it tracks the crane and switches in bumplessly.

use crate::control::{ControlError, Controller, ControllerInputs, ControllerOutputs, Mode};
use crate::settings::Settings;

use super::fault::DaemonFault;
use super::status::{self, StatusParts};
use super::supervisor::{Health, Supervisor, Transition};
use super::validate::{InputValidator, PhysicalLimits};
use super::wire::{PlcInputs, PlcOutputs};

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
    /// The sway sensor value was dropped as implausible.
    pub sway_rejected: bool,
}

/// The per-cycle state of the daemon: validator, supervisor, controller, heartbeat.
#[derive(Debug)]
pub struct CycleCore {
    validator: InputValidator,
    supervisor: Supervisor,
    controller: Controller,
    period_s: f64,
    heartbeat: u16,
    /// Time of the last read the controller stepped on (for its `dt`).
    last_step_at: Option<f64>,
    /// The controller's history is broken (no usable read since its last step).
    gap: bool,
    /// The last fresh, validated operator demand and when it was read.
    last_demand: Option<(f64, f64)>,
    max_age_s: f64,
}

impl CycleCore {
    /// Builds the core from validated settings.
    pub fn new(settings: &Settings) -> Result<Self, ControlError> {
        let period_s = settings.cycle.period_ms / 1000.0;
        let controller = Controller::new(settings.crane, settings.controller.clone(), period_s)?;
        Ok(Self {
            validator: InputValidator::new(PhysicalLimits::for_settings(settings), &settings.cycle),
            supervisor: Supervisor::new(settings.cycle.recovery_cycles),
            controller,
            period_s,
            heartbeat: 0,
            last_step_at: None,
            gap: false,
            last_demand: None,
            max_age_s: settings.cycle.max_input_age_ms / 1000.0,
        })
    }

    /// The supervisor's state.
    pub fn health(&self) -> Health {
        self.supervisor.health()
    }

    /// Runs one cycle. `read` is the decoded read and the time its request was sent, or the
    /// fault that prevented it; `now` is the clock when the command is about to be written
    /// (seconds, monotonic).
    pub fn step(&mut self, read: Result<(PlcInputs, f64), DaemonFault>, now: f64) -> CycleReport {
        let checked = match &read {
            Ok((raw, read_at)) => self
                .validator
                .check(raw, *read_at, now)
                .map(|v| (v, *read_at)),
            Err(f) => Err(*f),
        };
        self.heartbeat = self.heartbeat.wrapping_add(1);
        match checked {
            Ok((v, read_at)) => {
                let trusted = self.supervisor.health().is_ok();
                let mut inputs = v.inputs;
                if !trusted {
                    inputs.enable = false;
                    inputs.shadow = false;
                }
                if self.gap {
                    self.controller.reset();
                    self.gap = false;
                    self.last_step_at = None;
                }
                let dt = match self.last_step_at {
                    Some(t) => (read_at - t).clamp(0.25 * self.period_s, 4.0 * self.period_s),
                    None => self.period_s,
                };
                self.last_step_at = Some(read_at);
                self.last_demand = Some((v.inputs.operator_acceleration, read_at));
                let out = self.controller.step(&inputs, dt);
                let fault = match (out.mode, out.fault) {
                    (Mode::Fault, Some(r)) => Some(DaemonFault::Controller(r)),
                    _ => None,
                };
                let transition = self.supervisor.observe(fault);
                let health = self.supervisor.health();
                let demand = v.inputs.operator_acceleration;
                let command = if health.is_ok() && out.acceleration.is_finite() {
                    out.acceleration
                } else {
                    demand
                };
                let status_word = status::compose(&StatusParts {
                    health,
                    fault,
                    controller: Some(&out),
                    sway_rejected: v.sway_rejected,
                });
                let mode = if health.is_ok() { out.mode } else { Mode::Fault };
                CycleReport {
                    outputs: PlcOutputs {
                        acceleration_command: command,
                        frequency_hz: finite_or_zero(out.frequency_hz),
                        sway_angle: finite_or_zero(out.sway_angle),
                        daemon_heartbeat: self.heartbeat,
                        status_word,
                    },
                    fault,
                    transition,
                    inputs: Some(v.inputs),
                    controller: Some(out),
                    mode,
                    sway_rejected: v.sway_rejected,
                }
            }
            Err(fault) => {
                self.gap = true;
                let transition = self.supervisor.observe(Some(fault));
                let health = self.supervisor.health();
                // Copy the operator demand only if this very read delivered a finite,
                // plausible one (e.g. mass was invalid but the demand is fine).
                let demand = match (&read, fault) {
                    (Ok((raw, _)), DaemonFault::InvalidInput(sig))
                        if sig != super::fault::Signal::OperatorAcceleration
                            && raw.operator_acceleration.is_finite()
                            && raw.operator_acceleration.abs() <= 10.0 =>
                    {
                        raw.operator_acceleration
                    }
                    _ => 0.0,
                };
                let status_word = status::compose(&StatusParts {
                    health,
                    fault: Some(fault),
                    controller: None,
                    sway_rejected: false,
                });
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
                    sway_rejected: false,
                }
            }
        }
    }

    /// The registers to write when stopping: ACTIVE cleared (status word 0 = OFF), command =
    /// the last operator demand if it is still within its time to live at `now`, else 0, and
    /// the heartbeat advanced once more so the PLC sees the write.
    pub fn shutdown_outputs(&mut self, now: f64) -> PlcOutputs {
        self.heartbeat = self.heartbeat.wrapping_add(1);
        let command = match self.last_demand {
            Some((d, at)) if now - at <= self.max_age_s && d.is_finite() => d,
            _ => 0.0,
        };
        PlcOutputs {
            acceleration_command: command,
            frequency_hz: 0.0,
            sway_angle: 0.0,
            daemon_heartbeat: self.heartbeat,
            status_word: 0,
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
