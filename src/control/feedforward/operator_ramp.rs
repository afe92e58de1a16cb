//! The PLC's own speed ramp: how a crane drive turns the joystick's speed reference into
//! trolley motion, and so where the operator's own motion goes.
//!
//! A quay crane's trolley joystick (master switch) gives a SPEED reference; the drive's ramp
//! generator moves the speed setpoint toward it at a set acceleration (and, on S-ramps, a
//! set jerk), and the drive's speed loop makes the trolley follow the setpoint. "Joystick
//! released" therefore means "ramp to rest", whatever happened before. The daemon runs the
//! same ramp on the same reference (`[plc.drive]`), so it knows the operator's own motion
//! exactly, and the simulated PLC runs it as its fallback when it does not forward the
//! daemon's command.
//!
//! Pure: no clocks; time is the `dt` passed in.

use serde::{Deserialize, Serialize};

/// `[plc.drive]`: the PLC's ramp generator on the joystick speed reference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriveRamp {
    /// Ramp acceleration (and deceleration) [m/s^2], > 0.
    pub acceleration: f64,
    /// Ramp jerk [m/s^3], >= 0; 0 = a linear ramp (no S-curve).
    pub jerk: f64,
}

impl Default for DriveRamp {
    fn default() -> Self {
        Self {
            acceleration: 0.5,
            jerk: 0.0,
        }
    }
}

impl DriveRamp {
    /// The first key that is out of range, with its requirement and value.
    pub fn check(&self) -> Result<(), (&'static str, &'static str, f64)> {
        let a = self.acceleration;
        if !(a.is_finite() && a > 0.0 && a <= 10.0) {
            return Err(("plc.drive.acceleration", "in (0, 10] m/s^2", a));
        }
        let j = self.jerk;
        if !(j.is_finite() && (0.0..=100.0).contains(&j)) {
            return Err(("plc.drive.jerk", "in [0, 100] m/s^3 (0 = linear ramp)", j));
        }
        Ok(())
    }

    /// The time the ramp takes from rest to `speed` (or back) [s].
    pub fn time_to(&self, speed: f64) -> f64 {
        let a = self.acceleration;
        let extra = if self.jerk > 0.0 { a / self.jerk } else { 0.0 };
        speed.abs() / a + extra
    }
}

/// How a PLC's joystick talks to the drive and to the daemon: through this ramp (a speed
/// reference) or as a bare acceleration demand. The simulated PLC is built either way
/// (a scenario's `operator.interface`, overridden by `sim.operator_interface`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OperatorInterface {
    /// A speed reference (m/s) through the PLC's ramp; "released" = ramp to rest.
    #[default]
    SpeedReference,
    /// An acceleration demand (m/s^2) only.
    Acceleration,
}

/// The ramp's state: the speed setpoint and its rate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RampState {
    /// Speed setpoint [m/s].
    pub velocity: f64,
    /// Its rate of change over the last step [m/s^2].
    pub acceleration: f64,
}

/// Speeds this close [m/s] count as reached (the ramp lands exactly on the reference).
const REACHED: f64 = 1e-9;

impl RampState {
    /// At rest.
    pub const REST: RampState = RampState {
        velocity: 0.0,
        acceleration: 0.0,
    };

    /// A ramp whose setpoint starts at `velocity` (a hand-over: the PLC's ramp starts from
    /// where the trolley is).
    pub fn from_speed(velocity: f64) -> Self {
        Self {
            velocity: if velocity.is_finite() { velocity } else { 0.0 },
            acceleration: 0.0,
        }
    }

    /// At rest with nothing left to do.
    pub fn at_rest(&self) -> bool {
        self.velocity == 0.0 && self.acceleration == 0.0
    }

    /// Moves the setpoint toward `reference` [m/s] over `dt` [s] within the ramp's limits;
    /// returns the mean acceleration over the step (what a drive following the setpoint is
    /// asked for). A non-finite reference is taken as 0 (joystick released); a non-finite or
    /// non-positive `dt` changes nothing.
    pub fn step(&mut self, ramp: &DriveRamp, reference: f64, dt: f64) -> f64 {
        if !(dt.is_finite() && dt > 0.0) {
            return 0.0;
        }
        let target = if reference.is_finite() {
            reference
        } else {
            0.0
        };
        let amax = ramp.acceleration;
        let gap = target - self.velocity;
        let a = if ramp.jerk > 0.0 {
            // S-ramp: raise the rate toward the reference at the jerk while the speed change
            // left is more than what ramping the rate down to zero (at the jerk) still adds;
            // ramp it down otherwise. The last step lands on the reference exactly.
            let jdt = ramp.jerk * dt;
            let a0 = self.acceleration;
            let still = a0 * a0.abs() / (2.0 * ramp.jerk);
            let a = if (gap - still - a0 * dt) * gap.signum() > 0.0 {
                a0 + gap.signum() * jdt
            } else if a0.abs() > jdt {
                a0 - a0.signum() * jdt
            } else {
                0.0
            };
            let a = a.clamp(-amax, amax);
            if (a * dt).abs() >= gap.abs() || a == 0.0 {
                (gap / dt).clamp(-amax, amax)
            } else {
                a
            }
        } else {
            (gap / dt).clamp(-amax, amax)
        };
        self.velocity += a * dt;
        if (target - self.velocity).abs() <= REACHED {
            self.velocity = target;
        }
        self.acceleration = a;
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(ramp: &DriveRamp, refs: &[(f64, f64)], dt: f64) -> (f64, f64, RampState) {
        let mut s = RampState::REST;
        let (mut x, mut t) = (0.0, 0.0);
        for &(until, r) in refs {
            while t < until - 1e-9 {
                let v0 = s.velocity;
                s.step(ramp, r, dt);
                x += 0.5 * (v0 + s.velocity) * dt;
                t += dt;
            }
        }
        (x, t, s)
    }

    /// A 3 m/s reference from 0 to 13.33 s on a 0.5 m/s^2 linear ramp: the trapezoid of the
    /// acceleration programs (6 s up, cruise, 6 s down) covers 3 x 13.33 = 40 m and rests.
    #[test]
    fn linear_ramp_turns_a_released_joystick_into_rest_at_the_trapezoid_end() {
        let ramp = DriveRamp::default();
        let (x, _, s) = run(&ramp, &[(13.33, 3.0), (25.0, 0.0)], 0.01);
        assert!((x - 39.99).abs() <= 1e-6, "x = {x}");
        assert!(s.at_rest() || s.velocity == 0.0, "{s:?}");
    }

    /// An S-ramp covers the same distance (speed x reference time: its two ends mirror each
    /// other) and never exceeds the acceleration or the reference; the jerk holds but for
    /// the step that lands on the reference (a rate step of at most 4 j dt, on a 10 ms
    /// cycle 0.04 m/s^2 at 1 m/s^3).
    #[test]
    fn s_ramp_keeps_the_distance_and_its_limits() {
        let ramp = DriveRamp {
            acceleration: 0.5,
            jerk: 1.0,
        };
        let mut s = RampState::REST;
        let (mut x, mut peak, mut jerk_peak) = (0.0_f64, 0.0_f64, 0.0_f64);
        let dt = 0.01;
        for k in 0..3000 {
            let r = if k < 1333 { 3.0 } else { 0.0 };
            let (v0, a0) = (s.velocity, s.acceleration);
            s.step(&ramp, r, dt);
            x += 0.5 * (v0 + s.velocity) * dt;
            peak = peak.max(s.velocity);
            jerk_peak = jerk_peak.max((s.acceleration - a0).abs() / dt);
            assert!(s.acceleration.abs() <= 0.5 + 1e-12, "{s:?}");
        }
        assert!(peak <= 3.0 + 1e-9, "{peak}");
        assert!(jerk_peak <= 4.0 + 1e-6, "{jerk_peak}");
        assert!((x - 39.99).abs() <= 0.01, "x = {x}");
        assert_eq!(s.velocity, 0.0);
        assert!((ramp.time_to(3.0) - 6.5).abs() < 1e-12);
    }

    /// A hand-over seeds the ramp at the trolley's speed: with the joystick released it ramps
    /// to rest from there, not from where the reference was.
    #[test]
    fn a_ramp_seeded_mid_move_brings_the_trolley_to_rest() {
        let ramp = DriveRamp::default();
        let mut s = RampState::from_speed(2.2);
        let mut n = 0;
        while s.velocity != 0.0 && n < 10_000 {
            s.step(&ramp, 0.0, 0.01);
            n += 1;
        }
        assert!((f64::from(n) * 0.01 - 4.4).abs() <= 0.011, "{n}");
        assert_eq!(s.step(&ramp, f64::NAN, 0.01), 0.0);
        assert!(DriveRamp {
            acceleration: 0.0,
            jerk: 0.0
        }
        .check()
        .is_err());
    }
}
