//! Command limits: acceleration, jerk and trolley speed, applied last so that no code path
//! can put an out-of-limit command on the wire.
//!
//! Speed: the command may accelerate towards +max_speed only as much as the jerk limit can
//! still take back before the speed is reached: a <= sqrt(2 J (v_max - v)), and never so much
//! that one cycle passes v_max: a <= (v_max - v) / dt. Beyond v_max (a measured overspeed) the
//! command brakes with the same profile. The same holds mirrored for -max_speed.
//! Precedence when they conflict: acceleration > speed > jerk.

use super::settings::Limits;

/// The limiter; remembers the previous command for the jerk limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limiter {
    limits: Limits,
    previous: f64,
}

/// The range of accelerations allowed at measured velocity `v` by the speed limit.
pub fn speed_window(limits: &Limits, v: f64, dt: f64) -> (f64, f64) {
    let amax = limits.max_acceleration;
    if !v.is_finite() {
        return (-amax, amax);
    }
    let vmax = limits.max_speed;
    let dt = if dt.is_finite() && dt > 0.0 { dt } else { 1e-3 };
    let bound = |room: f64| -> f64 {
        // room = v_max - v (positive: may still accelerate)
        if room >= 0.0 {
            (2.0 * limits.max_jerk * room)
                .sqrt()
                .min(room / dt)
                .min(amax)
        } else {
            -(2.0 * limits.max_jerk * -room)
                .sqrt()
                .min(-room / dt)
                .min(amax)
        }
    };
    let hi = bound(vmax - v);
    let lo = -bound(vmax + v);
    (lo.min(hi), hi.max(lo))
}

impl Limiter {
    pub fn new(limits: Limits) -> Self {
        Self {
            limits,
            previous: 0.0,
        }
    }

    /// The limits in force.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Sets the previous command (bumpless start of the jerk limit).
    pub fn reset(&mut self, previous: f64) {
        self.previous = if previous.is_finite() {
            previous.clamp(-self.limits.max_acceleration, self.limits.max_acceleration)
        } else {
            0.0
        };
    }

    /// Limits `desired` [m/s^2] at measured velocity `v` [m/s] for a cycle of `dt` [s]; returns
    /// the command and whether any limit changed it. `jerk` false skips the jerk limit (bypass).
    pub fn apply(&mut self, desired: f64, v: f64, dt: f64, jerk: bool) -> (f64, bool) {
        let amax = self.limits.max_acceleration;
        let want = if desired.is_finite() { desired } else { 0.0 };
        let mut a = want;
        if jerk {
            let step = if dt.is_finite() && dt > 0.0 {
                self.limits.max_jerk * dt
            } else {
                0.0
            };
            a = a.clamp(self.previous - step, self.previous + step);
        }
        let (lo, hi) = speed_window(&self.limits, v, dt);
        a = a.clamp(lo, hi).clamp(-amax, amax);
        self.previous = a;
        (a, a != desired)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jerk_and_acceleration_are_limited() {
        let mut l = Limiter::new(Limits::default());
        let (a, lim) = l.apply(5.0, 0.0, 0.01, true);
        assert!((a - 0.04).abs() < 1e-12 && lim, "{a}");
        for _ in 0..1000 {
            l.apply(5.0, 0.0, 0.01, true);
        }
        assert_eq!(l.apply(5.0, 0.0, 0.01, true).0, 1.0);
        let (a, _) = l.apply(f64::NAN, 0.0, 0.01, false);
        assert_eq!(a, 0.0);
    }

    #[test]
    fn never_accelerates_past_max_speed() {
        let lim = Limits::default();
        let mut l = Limiter::new(lim);
        // Integrate v with a constant full demand: v must approach but never pass v_max.
        let mut v = 0.0;
        let mut peak: f64 = 0.0;
        for _ in 0..3000 {
            let (a, _) = l.apply(1.0, v, 0.01, true);
            v += a * 0.01;
            peak = peak.max(v);
        }
        assert!(peak <= lim.max_speed + 1e-9, "{peak}");
        assert!(peak > lim.max_speed - 0.01, "{peak}");
        // Overspeed measured: the command brakes.
        let (a, _) = l.apply(1.0, 4.0, 0.01, false);
        assert!(a < 0.0, "{a}");
        let (a, _) = l.apply(-1.0, -4.0, 0.01, false);
        assert!(a > 0.0, "{a}");
    }
}
