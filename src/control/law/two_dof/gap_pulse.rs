//! The speed pulse that closes the gap a mid-move interruption leaves between the trolley
//! and the operator's shaped path.
//!
//! After a fault mid-move the PLC's bypass ramp has taken the trolley to the operator's
//! speed unshaped, so at the return to ACTIVE it is off the shaped path (1 m ahead after a
//! 2 s fault in the acceleration of a 3 m/s move) with a swing the ramp excited. Left to
//! the feedback, whose position term saturates at `authority.position_error`, the gap grew
//! while the feedback damped that swing (1.0 -> 1.9 m) and closed at the saturated creep
//! speed (8 cm/s) only long after the operator's stop: the trolley passed the operator's end
//! point by 1.45 m. Instead the path is put on the trolley and the gap is given back to it
//! as a speed pulse of its own (ramped at [`PULSE_ACCELERATION`] to at most
//! [`PULSE_SPEED`]) fed through the same shaper as the operator's speed changes: the
//! shaped path is linear in its input, so the sum is as sway-free as each part, and it
//! ends exactly where the operator's shaped path ends.
//!
//! Pure: no clock, no I/O.

/// Largest speed of the pulse [m/s]: a tenth of a typical cruise speed; the gap is at most
/// `authority.rejoin_distance` (2 m by default), given back within about 8 s.
pub const PULSE_SPEED: f64 = 0.3;

/// Ramp of the pulse's speed [m/s^2]: with the operator's ramp (0.5 m/s^2 by default)
/// within `limits.max_acceleration` (1 m/s^2).
pub const PULSE_ACCELERATION: f64 = 0.25;

/// Below this remaining displacement [m] the pulse is over.
const DONE: f64 = 1e-4;

/// The pulse: the displacement still to give back and the (unshaped) speed it runs at.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GapPulse {
    /// Displacement the pulse still has to run [m] (the unshaped speed's integral to come).
    remaining: f64,
    /// The pulse's unshaped speed now [m/s].
    speed: f64,
    /// Largest |speed| of this pulse [m/s].
    top: f64,
}

impl GapPulse {
    /// A pulse that runs `displacement` [m] at speeds up to `top` [m/s] (at most
    /// [`PULSE_SPEED`]); none when either is not finite or `top` is not positive.
    pub fn new(displacement: f64, top: f64) -> Self {
        if displacement.is_finite() && top.is_finite() && top > 0.0 {
            let top = top.min(PULSE_SPEED);
            Self {
                remaining: displacement,
                speed: 0.0,
                top,
            }
        } else {
            Self::default()
        }
    }

    /// `displacement` [m] more to run, at speeds up to `top` [m/s] from now (a second
    /// interruption during a pulse: the speed it runs at is kept, the shaper has it).
    pub fn add(&mut self, displacement: f64, top: f64) {
        let next = Self::new(self.remaining + displacement, top);
        if next.active() {
            self.remaining = next.remaining;
            self.top = next.top;
        }
    }

    /// Whether the pulse still has speed or displacement to run.
    pub fn active(&self) -> bool {
        self.speed != 0.0 || self.remaining != 0.0
    }

    /// The pulse's unshaped speed now [m/s] (its share of the speed the path is heading for).
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Forgets the pulse (the path restarts elsewhere).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// One cycle of `dt` [s]: the change of the pulse's unshaped speed this cycle [m/s],
    /// for the shaper. The speed follows the fastest profile that stops on the remaining
    /// displacement at [`PULSE_ACCELERATION`], so it ends at rest with nothing left.
    pub fn step(&mut self, dt: f64) -> f64 {
        if !self.active() {
            return 0.0;
        }
        if !(dt.is_finite() && dt > 0.0) {
            return 0.0;
        }
        let a = PULSE_ACCELERATION;
        let step = a * dt;
        let before = self.speed;
        let rem = self.remaining;
        let wanted = if rem.abs() <= DONE {
            0.0
        } else {
            rem.signum() * self.top.min((2.0 * a * rem.abs()).sqrt())
        };
        let speed = before + (wanted - before).clamp(-step, step);
        self.remaining -= 0.5 * (before + speed) * dt;
        self.speed = speed;
        if self.remaining.abs() <= DONE && speed.abs() <= step {
            // the last cycle: the speed back to zero, the few tenths of a millimetre left
            // are not worth another ramp
            self.speed = 0.0;
            self.remaining = 0.0;
        }
        if !(self.speed.is_finite() && self.remaining.is_finite()) {
            let back = -before;
            self.clear();
            return back;
        }
        self.speed - before
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs the pulse to its end; returns (displacement run, largest |speed|, cycles).
    fn run(p: &mut GapPulse, dt: f64) -> (f64, f64, usize) {
        let (mut x, mut v, mut top, mut n) = (0.0, 0.0, 0.0_f64, 0);
        while p.active() && n < 1_000_000 {
            let dv = p.step(dt);
            x += (v + 0.5 * dv) * dt;
            v += dv;
            top = top.max(v.abs());
            n += 1;
        }
        (x, top, n)
    }

    #[test]
    fn a_pulse_runs_its_displacement_within_its_speed_and_ends_at_rest() {
        for (d, top) in [(-1.5, 0.3), (2.0, 0.3), (0.05, 0.3), (-0.8, 0.1)] {
            let mut p = GapPulse::new(d, top);
            let (x, peak, n) = run(&mut p, 0.01);
            assert!((x - d).abs() <= 2e-3, "{d}: ran {x}");
            assert!(peak <= top + 1e-9, "{d}: {peak} m/s");
            assert!(!p.active() && p.speed() == 0.0, "{d}: {p:?}");
            // about the trapezoid's time
            let t = d.abs() / top + top / PULSE_ACCELERATION;
            assert!(n as f64 * 0.01 <= t + 1.0, "{d}: {n} cycles");
        }
    }

    #[test]
    fn no_pulse_from_values_that_are_not_finite() {
        assert!(!GapPulse::new(f64::NAN, 0.3).active());
        assert!(!GapPulse::new(1.0, f64::NAN).active());
        assert!(!GapPulse::new(1.0, 0.0).active());
        let mut p = GapPulse::new(1.0, 0.3);
        assert_eq!(p.step(f64::NAN), 0.0);
        assert!(p.active());
    }
}
