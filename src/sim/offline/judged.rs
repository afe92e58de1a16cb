//! The controller of an offline run behind the daemon's one trust authority: each cycle's
//! inputs go, as the read the PLC would give, through the daemon's validator
//! (`daemon::validate`, over the one range table) and its supervisor (`cycle.recovery_ms`),
//! in virtual time (the read is judged at the time it is taken: no clock). The controller
//! judges nothing itself, so an offline run without these would step it on whatever the
//! simulated sensors say, with no recovery hysteresis after a refusal.
//!
//! What a bad read does here is what the cycle core does, reduced to the controller's
//! outputs: bypass with the read's own demand when that is usable, the operator's path
//! carried (`Controller::hold_path`), and a restart from the measurements on the next good
//! read (`Controller::interrupt`). The supervisor hears the verdict on the read before the
//! controller steps (the cycle core: after, and so one cycle later), so that a run without
//! faults is the run it always was.

use crate::control::feedforward::planner::{HoistForecast, Plan};
use crate::control::{Controller, ControllerInputs, ControllerOutputs, Mode, Status};
use crate::daemon::supervisor::Supervisor;
use crate::daemon::validate::{InputValidator, PhysicalLimits};
use crate::model::CraneParams;
use crate::plc::{ControlWord, PlcInputs, Signal};
use crate::settings::Settings;

use super::closed_loop::LoopController;

/// A controller whose inputs the daemon's validator and supervisor judge first.
#[derive(Debug)]
pub struct Judged {
    controller: Controller,
    validator: InputValidator,
    supervisor: Supervisor,
    limits: PhysicalLimits,
    heartbeat: u16,
    /// Virtual time of the next read [s].
    t: f64,
    /// The last read was refused: the next good one restarts the controller.
    gap: bool,
}

impl Judged {
    /// `controller` for a crane `params`, judged with the default daemon settings (cycle
    /// bounds, recovery) at the controller's own period and limits.
    pub fn new(controller: Controller, params: CraneParams) -> Self {
        let mut settings = Settings {
            crane: params,
            controller: controller.settings().clone(),
            ..Settings::default()
        };
        settings.cycle.period_ms = controller.cycle_period() * 1000.0;
        let limits = PhysicalLimits::for_settings(&settings);
        Self {
            validator: InputValidator::new(limits, &settings.cycle),
            supervisor: Supervisor::new(settings.cycle.recovery_s()),
            limits,
            controller,
            heartbeat: 0,
            t: 0.0,
            gap: false,
        }
    }

    /// The controller judged.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The hoist's whole motion for the next cycle's plans (`Controller::schedule_hoist`).
    pub fn schedule_hoist(&mut self, forecast: HoistForecast) {
        self.controller.schedule_hoist(forecast);
    }

    /// The move for a new target in the next cycle (`Controller::schedule_plan`).
    pub fn schedule_plan(&mut self, plan: Plan) {
        self.controller.schedule_plan(plan);
    }

    /// Bypass on a refused read: the read's operator demand when it is usable (within the
    /// acceleration limit), else 0, as the cycle core writes it.
    fn bypass(&self, inputs: &ControllerInputs) -> ControllerOutputs {
        let amax = self.controller.settings().limits.max_acceleration;
        let d = inputs.operator_acceleration;
        let acceleration = if self.limits.demand_usable(d) {
            d.clamp(-amax, amax)
        } else {
            0.0
        };
        ControllerOutputs {
            acceleration,
            frequency_hz: 0.0,
            rigid_frequency_hz: 0.0,
            sway_angle: 0.0,
            sway_rate: 0.0,
            mode: Mode::Fault,
            status: Status {
                fault: true,
                limited: acceleration != d,
                ..Status::default()
            },
            fault: None,
            anti_sway_acceleration: 0.0,
            delay: 0.0,
            correction: 0.0,
            filtered_mass: 0.0,
            deviation: Default::default(),
        }
    }
}

/// The read a PLC would give for `inputs` (an absent optional signal is not mapped).
fn plc_read(inputs: &ControllerInputs, heartbeat: u16) -> PlcInputs {
    let mut cw = 0;
    for (on, bit) in [
        (inputs.enable, ControlWord::ENABLE),
        (inputs.shadow, ControlWord::SHADOW),
        (inputs.positioning, ControlWord::POSITIONING),
    ] {
        if on {
            cw |= bit;
        }
    }
    PlcInputs::default()
        .with(Signal::TrolleyPosition, inputs.trolley_position)
        .with(Signal::TrolleyVelocity, inputs.trolley_velocity)
        .with(Signal::CableLength, inputs.cable_length)
        .with(Signal::Mass, inputs.mass)
        .with(Signal::SwayAngle, inputs.sway_angle)
        .with(Signal::OperatorAcceleration, inputs.operator_acceleration)
        .with(
            Signal::OperatorSpeedReference,
            inputs.operator_speed_reference,
        )
        .with(Signal::TargetPosition, inputs.target_position)
        .with(Signal::HoistTarget, inputs.hoist_target)
        .with(Signal::HoistSpeed, inputs.hoist_speed)
        .with(Signal::PlcHeartbeat, heartbeat)
        .with(Signal::ControlWord, ControlWord(cw))
}

impl LoopController for Judged {
    fn cycle(&mut self, inputs: &ControllerInputs, dt: f64) -> ControllerOutputs {
        let t = self.t;
        self.t += dt;
        self.heartbeat = self.heartbeat.wrapping_add(1);
        let judged = self
            .validator
            .check(&plc_read(inputs, self.heartbeat), t, t);
        let valid = match judged {
            Ok(v) => v,
            Err(fault) => {
                self.supervisor.observe(Some(fault), t);
                self.controller.hold_path(dt, None);
                self.gap = true;
                return self.bypass(inputs);
            }
        };
        self.supervisor.observe(None, t);
        let mut judged = valid.inputs;
        if !self.supervisor.health().is_ok() {
            judged.enable = false;
            judged.shadow = false;
        }
        if std::mem::take(&mut self.gap) {
            self.controller.interrupt();
        }
        let out = self.controller.step(&judged, dt);
        if let (Mode::Fault, Some(reason)) = (out.mode, out.fault) {
            let fault = crate::daemon::fault::DaemonFault::from_controller(reason);
            self.supervisor.observe(Some(fault), t);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControllerSettings;

    fn judged() -> Judged {
        let c =
            Controller::new(CraneParams::default(), ControllerSettings::default(), 0.01).unwrap();
        Judged::new(c, CraneParams::default())
    }

    fn good() -> ControllerInputs {
        ControllerInputs {
            trolley_position: 10.0,
            cable_length: 25.0,
            mass: 30e3,
            enable: true,
            ..ControllerInputs::default()
        }
    }

    /// A velocity only the controller used to refuse (1.6 x max_speed) is refused by the
    /// daemon's validator; the crane is in bypass and stays there for `cycle.recovery_ms`.
    #[test]
    fn an_implausible_read_is_bypass_then_the_daemons_recovery() {
        let mut j = judged();
        for _ in 0..10 {
            assert_eq!(j.cycle(&good(), 0.01).mode, Mode::Active);
        }
        let v = 1.6 * j.controller().settings().limits.max_speed;
        let bad = ControllerInputs {
            trolley_velocity: v,
            operator_acceleration: 0.3,
            ..good()
        };
        let o = j.cycle(&bad, 0.01);
        assert_eq!((o.mode, o.acceleration), (Mode::Fault, 0.3));
        let mut back = None;
        for k in 1..100 {
            if j.cycle(&good(), 0.01).mode == Mode::Active {
                back.get_or_insert(k);
            }
        }
        // 200 ms of good reads after the bad one (the 20th read is 200 ms after it).
        assert_eq!(back, Some(20));
    }
}
