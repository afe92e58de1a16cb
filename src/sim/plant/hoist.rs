//! The hoist drive: moves the unstretched cable length toward the operator's target at the
//! demanded speed, ramping the speed within its acceleration limit and stopping on target.

use crate::model::Hoist;

/// Hoist drive state and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoistDrive {
    /// Unstretched cable length [m].
    pub length: f64,
    /// Current rate [m/s], + = lowering.
    pub rate: f64,
    max_speed: f64,
    max_acceleration: f64,
    /// Share of the asked speed the drive delivers (`truth.hoist_gain`; 1: it follows).
    gain: f64,
}

impl HoistDrive {
    pub fn new(length: f64, max_speed: f64, max_acceleration: f64) -> Self {
        Self {
            length,
            rate: 0.0,
            max_speed,
            max_acceleration,
            gain: 1.0,
        }
    }

    /// From now on the drive delivers `gain` x the speed it is asked for (`truth.hoist_gain`).
    pub fn set_gain(&mut self, gain: f64) {
        self.gain = if gain.is_finite() { gain.max(0.0) } else { 1.0 };
    }

    /// Runs the hoist for `h` seconds toward `target` at up to `speed`; returns the hoist
    /// motion over the interval (constant rate, for the integrator).
    pub fn step(&mut self, target: f64, speed: f64, h: f64) -> Hoist {
        let remaining = target - self.length;
        // Fastest speed from which a stop at the target is still possible.
        let braking = (2.0 * self.max_acceleration * remaining.abs()).sqrt();
        let wanted = remaining.signum()
            * (self.gain * speed.min(self.max_speed).min(braking))
                .min(self.max_speed)
                .max(0.0);
        let dv = self.max_acceleration * h;
        let mut rate = wanted.clamp(self.rate - dv, self.rate + dv);
        // Do not overshoot within the step.
        if remaining.abs() < rate.abs() * h || remaining == 0.0 {
            rate = remaining / h;
        }
        let segment = Hoist {
            length: self.length,
            rate,
        };
        self.length += rate * h;
        self.rate = rate;
        segment
    }
}

impl HoistDrive {
    /// Runs the hoist for `h` seconds following the speed command `command` [m/s, + =
    /// lowering] (path mode: the daemon's hoist speed output), within the speed and
    /// acceleration limits; returns the motion over the interval.
    pub fn step_speed(&mut self, command: f64, h: f64) -> Hoist {
        let wanted = if command.is_finite() {
            (self.gain * command).clamp(-self.max_speed, self.max_speed)
        } else {
            0.0
        };
        let dv = self.max_acceleration * h;
        let rate = wanted.clamp(self.rate - dv, self.rate + dv);
        let segment = Hoist {
            length: self.length,
            rate,
        };
        self.length += rate * h;
        self.rate = rate;
        segment
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lowers_15_to_35_m_within_speed_and_stops_on_target() {
        let mut d = HoistDrive::new(15.0, 2.0, 1.0);
        let mut t = 0.0;
        let mut max_rate: f64 = 0.0;
        while t < 30.0 {
            let s = d.step(35.0, 1.5, 1e-3);
            max_rate = max_rate.max(s.rate.abs());
            t += 1e-3;
        }
        assert!((d.length - 35.0).abs() < 1e-9, "{}", d.length);
        assert!(d.rate.abs() < 1e-6);
        assert!((max_rate - 1.5).abs() < 1e-9, "{max_rate}");
        // 20 m at 1.5 m/s with 1 m/s^2 ramps: 13.33 + 1.5 s.
        let mut d = HoistDrive::new(15.0, 2.0, 1.0);
        let mut n = 0;
        while (d.length - 35.0).abs() > 1e-6 && n < 100_000 {
            d.step(35.0, 1.5, 1e-3);
            n += 1;
        }
        let time = n as f64 * 1e-3;
        assert!((time - 14.83).abs() < 0.1, "{time}");
    }

    #[test]
    fn a_slow_or_stuck_drive_delivers_its_share_of_the_command() {
        for (gain, rate) in [(0.5, -0.75), (0.0, 0.0), (1.5, -2.0)] {
            let mut d = HoistDrive::new(30.0, 2.0, 1.0);
            d.set_gain(gain);
            for _ in 0..5000 {
                d.step_speed(-1.5, 1e-3);
            }
            assert!((d.rate - rate).abs() < 1e-9, "{gain}: {}", d.rate);
        }
        let mut d = HoistDrive::new(30.0, 2.0, 1.0);
        d.set_gain(0.0);
        for _ in 0..5000 {
            d.step(15.0, 1.5, 1e-3);
        }
        assert_eq!(d.length, 30.0);
    }

    #[test]
    fn speed_limit_caps_the_demand() {
        let mut d = HoistDrive::new(30.0, 1.0, 1.0);
        for _ in 0..5000 {
            d.step(15.0, 3.0, 1e-3);
        }
        assert!((d.rate + 1.0).abs() < 1e-9, "{}", d.rate);
    }
}
