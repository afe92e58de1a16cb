//! The trolley drive: follows an acceleration command through a first-order lag, within its
//! acceleration and speed limits. A real drive never reaches a commanded acceleration
//! instantly, and it will not overspeed whatever the command: both matter for a feedback
//! law that acts through the drive.

use crate::model::Trolley;

/// Trolley drive state and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrolleyDrive {
    /// Position [m].
    pub position: f64,
    /// Velocity [m/s].
    pub velocity: f64,
    /// Acceleration the drive currently delivers [m/s^2] (lagged command, before limits).
    lagged: f64,
    /// Acceleration actually applied over the last step [m/s^2].
    pub acceleration: f64,
    max_acceleration: f64,
    max_speed: f64,
    lag: f64,
}

impl TrolleyDrive {
    /// A drive at rest at `position`. Limits and lag as in the scenario's `[trolley]`.
    pub fn new(position: f64, max_acceleration: f64, max_speed: f64, lag: f64) -> Self {
        Self {
            position,
            velocity: 0.0,
            lagged: 0.0,
            acceleration: 0.0,
            max_acceleration,
            max_speed,
            lag,
        }
    }

    /// Runs the drive for `h` seconds with acceleration command `command` and returns the
    /// trolley motion over that interval (constant acceleration, for the integrator). A
    /// non-finite command is treated as zero: the drive holds its speed rather than
    /// passing garbage to the motor.
    pub fn step(&mut self, command: f64, h: f64) -> Trolley {
        let command = if command.is_finite() { command } else { 0.0 };
        let command = command.clamp(-self.max_acceleration, self.max_acceleration);
        if self.lag > 0.0 {
            self.lagged += (command - self.lagged) * (1.0 - (-h / self.lag).exp());
        } else {
            self.lagged = command;
        }
        let mut a = self
            .lagged
            .clamp(-self.max_acceleration, self.max_acceleration);
        // Never overspeed: the speed at the end of the step stays within +-max_speed.
        let lo = (-self.max_speed - self.velocity) / h;
        let hi = (self.max_speed - self.velocity) / h;
        a = a.clamp(lo.min(hi), hi.max(lo));
        let segment = Trolley {
            position: self.position,
            velocity: self.velocity,
            acceleration: a,
        };
        let next = segment.advanced(h);
        self.position = next.position;
        self.velocity = next.velocity;
        self.acceleration = a;
        segment
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_reaches_63_percent_after_one_time_constant() {
        let mut d = TrolleyDrive::new(0.0, 1.0, 3.5, 0.05);
        for _ in 0..50 {
            d.step(0.5, 1e-3);
        }
        let frac = d.acceleration / 0.5;
        assert!((frac - (1.0 - (-1.0f64).exp())).abs() < 1e-3, "{frac}");
        let mut ideal = TrolleyDrive::new(0.0, 1.0, 3.5, 0.0);
        ideal.step(0.5, 1e-3);
        assert_eq!(ideal.acceleration, 0.5);
    }

    #[test]
    fn acceleration_and_speed_limits_hold() {
        let mut d = TrolleyDrive::new(0.0, 1.0, 3.5, 0.0);
        d.step(5.0, 1e-3);
        assert_eq!(d.acceleration, 1.0);
        for _ in 0..10_000 {
            d.step(5.0, 1e-3);
            assert!(d.velocity <= 3.5 + 1e-12);
        }
        assert!((d.velocity - 3.5).abs() < 1e-12);
        // 3.5 s at 1 m/s^2 then 6.5 s at 3.5 m/s: 6.125 + 22.75 m
        assert!(
            (d.position - (6.125 + 22.75)).abs() < 0.01,
            "{}",
            d.position
        );
        d.step(f64::NAN, 1e-3);
        assert!(d.position.is_finite() && d.acceleration == 0.0);
    }

    #[test]
    fn lagged_drive_still_ends_where_the_command_says() {
        // A linear lag delays the motion but keeps the distance: 1 s at +0.5 then 1 s at -0.5.
        let mut d = TrolleyDrive::new(0.0, 1.0, 3.5, 0.2);
        for k in 0..10_000 {
            let a = if k < 1000 {
                0.5
            } else if k < 2000 {
                -0.5
            } else {
                0.0
            };
            d.step(a, 1e-3);
        }
        assert!((d.position - 0.5).abs() < 1e-3, "{}", d.position);
        assert!(d.velocity.abs() < 1e-6);
    }
}
