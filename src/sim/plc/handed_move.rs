//! The simulated PLC's positioning when the daemon hands a move back mid-way: a move to
//! the target from the state the PLC is handed, as a real PLC's positioning does.
//!
//! The PLC's own positioning move is the operator program's acceleration schedule, timed
//! from the travel's start (open loop): right while the PLC drives the whole move, wrong
//! when it takes the drive back from the daemon mid-move. Handed a trolley at another
//! place and speed, the rest of the schedule would leave the difference as speed (a
//! trolley coasting away from the target at 0.8 m/s). A crane PLC's positioning closes
//! the loop on the position instead: a speed reference on the braking curve to the
//! target, `v = sqrt(2 a |e|)` capped at the travel's speed, through the drive's ramp and
//! speed loop, with a linear end (`v = k |e|`) so that it settles on the target instead of
//! chattering across it. No anti-sway: it leaves whatever swing the move makes.
//!
//! Pure: time is the `dt` passed in.

use crate::control::feedforward::operator_ramp::{DriveRamp, RampState};

/// Share of the travel's acceleration the braking curve plans with: the rest is margin
/// for the ramp's jerk and the speed loop's lag.
const BRAKING_SHARE: f64 = 0.9;

/// The linear end's gain [1/s]: within `BRAKING_SHARE * a / END_GAIN^2` of the target
/// (0.45 m at 0.5 m/s^2) the speed reference is `END_GAIN` times the distance left.
const END_GAIN: f64 = 1.0;

/// A move to `target` handed to the PLC: the target it was handed with, the limits the
/// travel runs at, and the PLC's speed setpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandedMove {
    /// The target [m] (PLC coordinates).
    pub target: f64,
    /// The travel's cruise speed [m/s] and acceleration [m/s^2].
    speed: f64,
    acceleration: f64,
    ramp: RampState,
}

impl HandedMove {
    /// A move to `target` at up to `speed` and `acceleration`, the trolley moving at
    /// `velocity` when the PLC takes it. `None` for limits that are not positive and
    /// finite or a target that is not finite (the PLC then keeps its schedule).
    pub fn new(target: f64, speed: f64, acceleration: f64, velocity: f64) -> Option<Self> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        (target.is_finite() && ok(speed) && ok(acceleration)).then_some(Self {
            target,
            speed,
            acceleration,
            ramp: RampState::from_speed(velocity),
        })
    }

    /// The speed reference at `position` [m/s]: on the braking curve to the target.
    pub fn speed_reference(&self, position: f64) -> f64 {
        let e = self.target - position;
        if !e.is_finite() {
            return 0.0;
        }
        let braking = (2.0 * BRAKING_SHARE * self.acceleration * e.abs()).sqrt();
        e.signum() * self.speed.min(braking).min(END_GAIN * e.abs())
    }

    /// The drive demand [m/s^2] for the scan of `dt` [s] with the trolley at `position`
    /// and `velocity`: the ramp (at the travel's acceleration, the drive's jerk) on the
    /// speed reference plus the speed loop of `gain` [1/s].
    pub fn demand(
        &mut self,
        drive: &DriveRamp,
        gain: f64,
        position: f64,
        velocity: f64,
        dt: f64,
    ) -> f64 {
        let ramp = DriveRamp {
            acceleration: self.acceleration,
            jerk: drive.jerk,
        };
        let a = self.ramp.step(&ramp, self.speed_reference(position), dt);
        let v = if velocity.is_finite() {
            velocity
        } else {
            self.ramp.velocity
        };
        a + gain * (self.ramp.velocity - v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An ideal drive (the demand is the acceleration) handed the trolley 10 m short of
    /// the target moving away from it at 0.8 m/s: it turns, comes to the target and
    /// stays, never faster than the travel's speed (within the speed loop's overshoot).
    #[test]
    fn a_trolley_handed_moving_away_comes_to_rest_on_the_target() {
        let drive = DriveRamp::default();
        let (mut x, mut v) = (20.0, -0.8);
        let mut m = HandedMove::new(30.0, 2.0, 0.5, v).unwrap();
        let dt = 0.01;
        let mut fastest: f64 = 0.0;
        let mut furthest: f64 = 0.0;
        for _ in 0..6000 {
            let a = m.demand(&drive, 2.0, x, v, dt).clamp(-0.6, 0.6);
            v += a * dt;
            x += v * dt;
            fastest = fastest.max(v.abs());
            furthest = furthest.max(x - 30.0);
        }
        assert!((x - 30.0).abs() <= 0.005, "ended at {x}");
        assert!(v.abs() <= 0.005, "still moving at {v}");
        // (the speed loop passes the ramp's setpoint by 5 mm/s as the ramp ends)
        assert!(fastest <= 2.01, "{fastest}");
        assert!(furthest <= 0.05, "passed the target by {furthest} m");
    }

    #[test]
    fn limits_that_are_not_positive_or_a_target_that_is_not_finite_give_no_move() {
        assert!(HandedMove::new(f64::NAN, 2.0, 0.5, 0.0).is_none());
        assert!(HandedMove::new(1.0, 0.0, 0.5, 0.0).is_none());
        assert!(HandedMove::new(1.0, 2.0, f64::INFINITY, 0.0).is_none());
    }

    #[test]
    fn the_speed_reference_follows_the_braking_curve_and_its_linear_end() {
        let m = HandedMove::new(0.0, 2.0, 0.5, 0.0).unwrap();
        assert_eq!(m.speed_reference(-100.0), 2.0);
        // 2 m from the target: sqrt(2 * 0.9 * 0.5 * 2) = 1.342 m/s
        assert!((m.speed_reference(-2.0) - 1.8f64.sqrt()).abs() <= 1e-12);
        assert!((m.speed_reference(0.1) + 0.1).abs() <= 1e-12);
        assert_eq!(m.speed_reference(0.0), 0.0);
    }
}
