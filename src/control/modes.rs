//! Operating modes, input validation and bumpless transfer.
//!
//! Request (PLC control word): shadow bit -> SHADOW, else enable bit -> ACTIVE, else OFF.
//! Any invalid input -> FAULT at once (bypass, with the reason). A fault clears by itself
//! once the inputs have been valid for `recovery_time`; the controller then restarts its
//! state from the measurements. Entering and leaving ACTIVE the anti-sway command is blended
//! with the operator demand over `transfer_time` (the mode stays ACTIVE while blending out,
//! so that the PLC keeps forwarding a command that is continuous).

use super::io::{ControllerInputs, FaultReason, Mode};
use super::settings::ControllerSettings;

/// A time step longer than this many cycle periods is a fault (a stalled cycle: the state
/// can no longer be propagated meaningfully).
pub const MAX_STEP_CYCLES: f64 = 10.0;

/// A measured |trolley velocity| above this multiple of `max_speed` is a fault.
pub const VELOCITY_FAULT_FACTOR: f64 = 1.5;

/// An |operator demand| above this multiple of `max_acceleration` is a fault (a scaling
/// error in the PLC mapping, not an operator).
pub const DEMAND_FAULT_FACTOR: f64 = 2.0;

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

/// Checks the time step and every input but the mass (filtered separately) and the sway
/// sensor (an invalid sensor reading just means "no sensor this cycle").
pub fn validate(
    inputs: &ControllerInputs,
    settings: &ControllerSettings,
    dt: f64,
    cycle_period: f64,
) -> Result<(), FaultReason> {
    if !(dt.is_finite() && dt > 0.0 && dt <= MAX_STEP_CYCLES * cycle_period) {
        return Err(FaultReason::InvalidTimeStep);
    }
    let finite = [
        inputs.trolley_position,
        inputs.trolley_velocity,
        inputs.cable_length,
        inputs.operator_acceleration,
    ];
    if finite.iter().any(|v| !v.is_finite()) {
        return Err(FaultReason::NonFiniteInput);
    }
    if !(settings.cable_length_min..=settings.cable_length_max).contains(&inputs.cable_length) {
        return Err(FaultReason::CableLengthOutOfRange);
    }
    if inputs.trolley_velocity.abs() > VELOCITY_FAULT_FACTOR * settings.limits.max_speed {
        return Err(FaultReason::VelocityOutOfRange);
    }
    if inputs.operator_acceleration.abs() > DEMAND_FAULT_FACTOR * settings.limits.max_acceleration {
        return Err(FaultReason::DemandOutOfRange);
    }
    match inputs.operator_speed_reference {
        Some(r) if !r.is_finite() => return Err(FaultReason::NonFiniteInput),
        Some(r) if r.abs() > VELOCITY_FAULT_FACTOR * settings.limits.max_speed => {
            return Err(FaultReason::DemandOutOfRange)
        }
        _ => {}
    }
    Ok(())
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
    healthy_for: f64,
    blend: f64,
    needs_restart: bool,
    transfer_time: f64,
    recovery_time: f64,
}

impl ModeMachine {
    pub fn new(transfer_time: f64, recovery_time: f64) -> Self {
        Self {
            mode: Mode::Off,
            fault: None,
            healthy_for: 0.0,
            blend: 0.0,
            needs_restart: true,
            transfer_time,
            recovery_time,
        }
    }

    /// Back to the power-on state (OFF, restart pending).
    pub fn reset(&mut self) {
        *self = Self::new(self.transfer_time, self.recovery_time);
    }

    /// One cycle: `check` is the validation result, `requested` the PLC's request.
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
            self.healthy_for += dt;
            if self.healthy_for < self.recovery_time {
                return self.decision(false);
            }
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

    /// A fault found after the cycle's validation (the authority envelope): FAULT now, with
    /// the usual recovery.
    pub fn fault(&mut self, reason: FaultReason) -> ModeDecision {
        self.mode = Mode::Fault;
        self.fault = Some(reason);
        self.healthy_for = 0.0;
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
    fn fault_is_immediate_and_recovers_after_the_recovery_time() {
        let mut m = ModeMachine::new(1.0, 1.0);
        let d = m.step(Mode::Active, Ok(()), 0.01);
        assert!(d.restart && d.mode == Mode::Active);
        let d = m.step(Mode::Active, Err(FaultReason::NonFiniteInput), 0.01);
        assert_eq!(
            (d.mode, d.fault, d.blend),
            (Mode::Fault, Some(FaultReason::NonFiniteInput), 0.0)
        );
        for _ in 0..99 {
            let d = m.step(Mode::Active, Ok(()), 0.01);
            assert_eq!(d.mode, Mode::Fault);
        }
        let d = m.step(Mode::Active, Ok(()), 0.011);
        assert!(
            d.restart && d.mode == Mode::Active && d.fault.is_none(),
            "{d:?}"
        );
    }

    #[test]
    fn blend_ramps_in_and_out() {
        let mut m = ModeMachine::new(0.5, 1.0);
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
    fn validation_names_the_reason() {
        let s = ControllerSettings::default();
        let ok = ControllerInputs {
            cable_length: 20.0,
            mass: 30e3,
            ..ControllerInputs::default()
        };
        assert_eq!(validate(&ok, &s, 0.01, 0.01), Ok(()));
        assert_eq!(
            validate(&ok, &s, f64::NAN, 0.01),
            Err(FaultReason::InvalidTimeStep)
        );
        assert_eq!(
            validate(&ok, &s, 1.0, 0.01),
            Err(FaultReason::InvalidTimeStep)
        );
        let bad = ControllerInputs {
            trolley_velocity: f64::INFINITY,
            ..ok
        };
        assert_eq!(
            validate(&bad, &s, 0.01, 0.01),
            Err(FaultReason::NonFiniteInput)
        );
        let bad = ControllerInputs {
            cable_length: 100.0,
            ..ok
        };
        assert_eq!(
            validate(&bad, &s, 0.01, 0.01),
            Err(FaultReason::CableLengthOutOfRange)
        );
        let bad = ControllerInputs {
            trolley_velocity: 9.0,
            ..ok
        };
        assert_eq!(
            validate(&bad, &s, 0.01, 0.01),
            Err(FaultReason::VelocityOutOfRange)
        );
        let bad = ControllerInputs {
            operator_acceleration: -5.0,
            ..ok
        };
        assert_eq!(
            validate(&bad, &s, 0.01, 0.01),
            Err(FaultReason::DemandOutOfRange)
        );
    }
}
