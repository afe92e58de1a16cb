//! The operator's intent, cycle by cycle: the PLC's ramp run on the joystick's speed
//! reference (or the acceleration demand taken as it is), and the same carried through
//! the cycles without a usable read, so that the operator's path keeps its time through
//! a fault, and what of the controller restarts after one (`interrupt`) (docs/control.md,
//! "Through a fault").

use super::*;

/// The operator's path is carried through an I/O gap on the last reference for at most
/// this long [s]; after a longer gap nothing is known of what the operator did, and the
/// path restarts at the trolley.
pub const MAX_HOLD: f64 = 2.5;

/// What a faulted read still had (one value was bad, the rest of it usable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldReading {
    /// Trolley velocity [m/s]; NaN when the read's own is not usable (the PLC's ramp
    /// stands in for it).
    pub trolley_speed: f64,
    /// The sway sensor's reading [rad], if usable.
    pub sway_angle: Option<f64>,
    /// The joystick's speed reference [m/s], if usable.
    pub speed_reference: Option<f64>,
}

/// The operator's intent for one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Intent {
    /// The acceleration the operator's own motion has this cycle [m/s^2].
    pub(super) demand: f64,
    /// The operator's own speed [m/s] (speed reference given), else `None`.
    pub(super) speed: Option<f64>,
    /// The joystick is deflected (the operator asks for motion).
    pub(super) deflected: bool,
    /// What the PLC drives from when it does not forward the command [m/s^2]: the
    /// acceleration demand, or its own ramp from where the trolley was at the hand-over.
    pub(super) bypass: f64,
}

impl Controller {
    /// One cycle without a usable read (the daemon's FAULT cycles): the PLC drives, so
    /// nothing is commanded, but the operator's path keeps its time: the PLC's ramp on the
    /// last speed reference (or the last acceleration demand), and the reference path on
    /// it.
    pub fn hold_path(&mut self, dt: f64, reading: Option<HeldReading>) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        // A read with one bad value still tells what the joystick says, and the path runs
        // on it for as long as that lasts. Not in positioning mode without the trolley's
        // own speed: the PLC then runs its own move, which nothing here models, so the
        // observer carried on the PLC's ramp would drift from the crane (a velocity
        // reading that lied for 9 s in a positioning move: replanned from that, the
        // trolley ended 27 m off with the load swinging); after `MAX_HOLD` the controller
        // restarts from the measurements instead.
        let measured = reading.is_some_and(|r| r.trolley_speed.is_finite());
        let reference = reading
            .and_then(|r| r.speed_reference)
            .filter(|_| measured || !self.positioning);
        if let Some(r) = reference {
            if self.held_reference.is_some() {
                self.held_reference = Some(r);
            }
        } else {
            self.held_for += dt;
        }
        if self.held_for > MAX_HOLD {
            return;
        }
        if measured || reading.is_some_and(|r| r.sway_angle.is_some()) {
            self.blind_for = 0.0;
        } else {
            self.blind_for += dt;
        }
        let reading = reading.map(|r| (r.trolley_speed, r.sway_angle));
        let ramp_settings = self.settings.operator_ramp;
        let intent = match (self.held_reference, self.ramp.as_mut()) {
            (Some(r), Some(ramp)) => {
                let demand = ramp.step(&ramp_settings, r, dt);
                let bypass = self.plc_ramp.step(&ramp_settings, r, dt);
                Intent {
                    demand,
                    speed: Some(ramp.velocity),
                    deflected: r.abs() > JOYSTICK_DEADBAND,
                    bypass,
                }
            }
            (Some(_), None) => return,
            (None, _) => Intent {
                demand: self.held_demand,
                speed: None,
                deflected: self.held_demand.abs()
                    > crate::control::feedback::ssc::REST_DEMAND_DEADBAND,
                bypass: self.held_demand,
            },
        };
        self.driving = false;
        // What the read still had, else the trolley as the PLC drives it.
        let (v, sway) = reading
            .filter(|(v, _)| v.is_finite())
            .unwrap_or((self.last_speed + intent.bypass * dt, None));
        self.last_speed = v;
        // The sway monitor keeps its clock (and judges what the read still had), so the
        // first reading after the gap is not taken for a jump.
        let max_angle = self.settings.observer.max_sensor_angle;
        let estimate = self.sway_estimate();
        self.sway_monitor.set_estimate(estimate);
        let sway = match self.last_mode {
            Some(mode) => self.sway_monitor.check(
                sway.filter(|y| y.is_finite() && y.abs() <= max_angle),
                v,
                mode.omega,
                mode.coupling,
                dt,
            ),
            None => None,
        };
        self.law
            .advance_path(intent.demand, intent.speed, (v, sway), dt);
    }

    /// After an I/O gap that [`Controller::hold_path`] carried the operator's path
    /// through: like [`Controller::reset`] (the next valid cycle restarts the observer and
    /// the modes from the measurements), but the operator's own motion, the PLC's ramp
    /// and the reference path go on, so the return to ACTIVE converges on where the
    /// operator's motion goes instead of on whatever speed the trolley has after the
    /// bypass (which, integrated on, was a runaway).
    pub fn interrupt(&mut self) {
        if self.held_for > MAX_HOLD {
            self.reset();
            return;
        }
        self.held_for = 0.0;
        // The path went on (the joystick's reference was read all along), but the observer
        // ran on the PLC's ramp alone for longer than `MAX_HOLD`: an undamped model, whose
        // error after that long is a phantom swing the law would act on (a velocity lie
        // whose fault lasted 39 s: the parked trolley driven 4 m at up to 1.3 m/s on its
        // return). It restarts from the measurements; the path does not.
        let blind = std::mem::take(&mut self.blind_for) > MAX_HOLD;
        self.modes.reset();
        self.limiter.reset(0.0);
        self.law.interrupt(blind);
    }

    /// The sway angle the controller's observer estimates now [rad] (NaN before it started).
    pub(super) fn sway_estimate(&self) -> f64 {
        self.law.sway_estimate()
    }

    /// The operator's intent this cycle: the PLC's ramp advanced on the speed reference
    /// when the PLC gives one (seeded from the trolley's speed the first time, as the PLC's
    /// own ramp starts from where the trolley is), else the acceleration demand.
    pub(super) fn intent(&mut self, inputs: &ControllerInputs, dt: f64) -> Intent {
        let amax = self.settings.limits.max_acceleration;
        let v = inputs.trolley_velocity;
        let v = if v.is_finite() { v } else { self.last_speed };
        let ramp_settings = self.settings.operator_ramp;
        let stepping = dt.is_finite() && dt > 0.0;
        // The PLC's own ramp follows the trolley while the daemon drives it.
        if self.driving {
            self.plc_ramp = RampState::from_speed(v);
        }
        self.last_speed = v;
        match inputs.operator_speed_reference.filter(|r| r.is_finite()) {
            Some(r) => {
                let first = self.ramp.is_none();
                let ramp = self.ramp.get_or_insert_with(|| RampState::from_speed(v));
                if first {
                    self.plc_ramp = *ramp;
                }
                let (demand, bypass) = if stepping {
                    (
                        ramp.step(&ramp_settings, r, dt),
                        self.plc_ramp.step(&ramp_settings, r, dt),
                    )
                } else {
                    (0.0, 0.0)
                };
                self.held_reference = Some(r);
                Intent {
                    demand: demand.clamp(-amax, amax),
                    speed: Some(ramp.velocity),
                    deflected: r.abs() > JOYSTICK_DEADBAND,
                    bypass: bypass.clamp(-amax, amax),
                }
            }
            None => {
                let a = inputs.operator_acceleration;
                // A PLC that switches to the acceleration demand: the ramp restarts from
                // the trolley's speed if the reference comes back.
                self.ramp = None;
                self.held_reference = None;
                self.held_demand = if a.is_finite() { a } else { 0.0 };
                Intent {
                    demand: a,
                    speed: None,
                    deflected: a.abs() > crate::control::feedback::ssc::REST_DEMAND_DEADBAND,
                    bypass: a,
                }
            }
        }
    }
}
