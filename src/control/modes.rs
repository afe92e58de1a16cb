//! Operating modes, the controller's one defensive line, and bumpless transfer.
//!
//! Request (PLC control word): shadow bit -> SHADOW, else enable bit -> ACTIVE, else OFF.
//! The controller judges no input of its own: the daemon's validator (`daemon::validate`,
//! over the one range table `plc::plausible`) has passed what it is stepped on, and the
//! daemon's supervisor owns the recovery (`cycle.recovery_ms`, with the enable request
//! masked meanwhile). A cycle the controller cannot compute (see [`computable`]), or whose
//! filtered mass is unusable, or whose command the authority envelope refuses, is FAULT
//! (bypass, with the reason) for that cycle only; the next computable cycle restarts the
//! state from the measurements. Entering and leaving ACTIVE the anti-sway command is
//! blended with the operator demand over `transfer_time` (the mode stays ACTIVE while
//! blending out, so that the PLC keeps forwarding a command that is continuous).

use super::io::{ControllerInputs, FaultReason, Mode};
use super::settings::ControllerSettings;

/// A time step longer than this many cycle periods cannot be integrated (the observer and
/// the delay line are discretised at the cycle). The daemon's cycle core never passes one:
/// it covers every gap in sub-steps of at most `daemon::core::SUBSTEP_PERIODS` periods.
pub const MAX_STEP_CYCLES: f64 = 10.0;

/// The mode the PLC asks for.
pub fn requested_mode(inputs: &ControllerInputs) -> Mode {
    if inputs.shadow {
        Mode::Shadow
    } else if inputs.enable {
        Mode::Active
    } else {
        Mode::Off
    }
}

/// The controller's one defensive line, not a judgement of the inputs: a step on a
/// non-finite position, velocity, cable length or demand, on a cable length outside the
/// range its model and buffers are built for (`controller.cable_length_min..=max`: the
/// sway mode has no finite value at or below the reeving length, and the delay line and
/// the shaper hold no longer period than the longest rope's), or on a time step that is
/// not a positive number of at most [`MAX_STEP_CYCLES`] periods, would leave its outputs
/// or its state non-finite. Such a step is bypass (`NonFiniteInput`), with no recovery of
/// its own. Through the daemon it never trips: the validator's row for the cable length is
/// this same range (`PhysicalLimits::for_settings`), and its sub-steps exclude such a time
/// step; it keeps the controller total for any caller.
pub fn computable(
    inputs: &ControllerInputs,
    settings: &ControllerSettings,
    dt: f64,
    cycle_period: f64,
) -> Result<(), FaultReason> {
    let finite = [
        inputs.trolley_position,
        inputs.trolley_velocity,
        inputs.operator_acceleration,
    ];
    let step_ok = dt.is_finite() && dt > 0.0 && dt <= MAX_STEP_CYCLES * cycle_period;
    let rope_ok =
        (settings.cable_length_min..=settings.cable_length_max).contains(&inputs.cable_length);
    if step_ok && rope_ok && finite.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(FaultReason::NonFiniteInput)
    }
}

/// What the mode machine decided for this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeDecision {
    pub mode: Mode,
    pub fault: Option<FaultReason>,
    /// Weight of the anti-sway command in the output, 0 (operator demand) ..= 1.
    pub blend: f64,
    /// The controller must restart its state from the measurements this cycle (first cycle,
    /// or a fault just cleared).
    pub restart: bool,
}

/// The mode state machine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeMachine {
    mode: Mode,
    fault: Option<FaultReason>,
    blend: f64,
    needs_restart: bool,
    transfer_time: f64,
}

impl ModeMachine {
    pub fn new(transfer_time: f64) -> Self {
        Self {
            mode: Mode::Off,
            fault: None,
            blend: 0.0,
            needs_restart: true,
            transfer_time,
        }
    }

    /// Back to the power-on state (OFF, restart pending).
    pub fn reset(&mut self) {
        *self = Self::new(self.transfer_time);
    }

    /// One cycle: `check` is whether the cycle can be computed, `requested` the PLC's
    /// request. A FAULT lasts while `check` fails; the hysteresis before the crane is
    /// driven again is the daemon's supervisor's (it masks the request meanwhile).
    pub fn step(
        &mut self,
        requested: Mode,
        check: Result<(), FaultReason>,
        dt: f64,
    ) -> ModeDecision {
        if let Err(reason) = check {
            return self.fault(reason);
        }
        if self.mode == Mode::Fault {
            self.mode = Mode::Off;
            self.fault = None;
        }
        let restart = self.needs_restart;
        self.needs_restart = false;
        let rate = if self.transfer_time > 0.0 {
            dt / self.transfer_time
        } else {
            1.0
        };
        if requested == Mode::Active {
            self.blend = (self.blend + rate).min(1.0);
            self.mode = Mode::Active;
        } else if self.blend > 0.0 {
            self.blend = (self.blend - rate).max(0.0);
            self.mode = if self.blend > 0.0 {
                Mode::Active
            } else {
                requested
            };
        } else {
            self.mode = requested;
        }
        self.decision(restart)
    }

    /// A fault found after the cycle's check (the authority envelope): FAULT this cycle.
    pub fn fault(&mut self, reason: FaultReason) -> ModeDecision {
        self.mode = Mode::Fault;
        self.fault = Some(reason);
        self.blend = 0.0;
        self.needs_restart = true;
        self.decision(false)
    }

    fn decision(&self, restart: bool) -> ModeDecision {
        ModeDecision {
            mode: self.mode,
            fault: self.fault,
            blend: self.blend,
            restart,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fault_lasts_while_the_check_fails_and_restarts_after() {
        let mut m = ModeMachine::new(1.0);
        let d = m.step(Mode::Active, Ok(()), 0.01);
        assert!(d.restart && d.mode == Mode::Active);
        let d = m.step(Mode::Active, Err(FaultReason::NonFiniteInput), 0.01);
        assert_eq!(
            (d.mode, d.fault, d.blend),
            (Mode::Fault, Some(FaultReason::NonFiniteInput), 0.0)
        );
        // No recovery time of its own: the daemon's supervisor holds the request off.
        let d = m.step(Mode::Off, Ok(()), 0.01);
        assert!(
            d.restart && d.mode == Mode::Off && d.fault.is_none(),
            "{d:?}"
        );
        let d = m.step(Mode::Active, Ok(()), 0.01);
        assert!(
            !d.restart && d.mode == Mode::Active && d.blend > 0.0,
            "{d:?}"
        );
    }

    #[test]
    fn blend_ramps_in_and_out() {
        let mut m = ModeMachine::new(0.5);
        for _ in 0..25 {
            m.step(Mode::Active, Ok(()), 0.01);
        }
        let d = m.step(Mode::Active, Ok(()), 0.01);
        assert!((d.blend - 0.52).abs() < 1e-9, "{}", d.blend);
        let d = m.step(Mode::Off, Ok(()), 0.01);
        assert_eq!(d.mode, Mode::Active, "stays active while blending out");
        for _ in 0..60 {
            m.step(Mode::Off, Ok(()), 0.01);
        }
        let d = m.step(Mode::Shadow, Ok(()), 0.01);
        assert_eq!((d.mode, d.blend), (Mode::Shadow, 0.0));
    }

    #[test]
    fn only_an_uncomputable_step_is_refused() {
        let ok = ControllerInputs {
            cable_length: 20.0,
            mass: 30e3,
            ..ControllerInputs::default()
        };
        let s = ControllerSettings::default();
        assert_eq!(computable(&ok, &s, 0.01, 0.01), Ok(()));
        for dt in [f64::NAN, 0.0, -0.01, 1.0] {
            assert_eq!(
                computable(&ok, &s, dt, 0.01),
                Err(FaultReason::NonFiniteInput),
                "{dt}"
            );
        }
        let bad = ControllerInputs {
            trolley_velocity: f64::INFINITY,
            ..ok
        };
        assert_eq!(
            computable(&bad, &s, 0.01, 0.01),
            Err(FaultReason::NonFiniteInput)
        );
        // A rope outside the range the model is built for (at -30 m or 0 m the sway mode
        // is not finite).
        for lo in [-30.0, 0.0, 100.0, f64::NAN] {
            let rope = ControllerInputs {
                cable_length: lo,
                ..ok
            };
            assert!(computable(&rope, &s, 0.01, 0.01).is_err(), "{lo}");
        }
        // Implausible but finite values are the daemon's to judge, not the controller's.
        let far = ControllerInputs {
            trolley_velocity: 9.0,
            operator_acceleration: -5.0,
            ..ok
        };
        assert_eq!(computable(&far, &s, 0.01, 0.01), Ok(()));
    }
}
