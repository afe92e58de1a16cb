//! Plausibility of the sway sensor against the pendulum model: a reading that the model
//! says cannot be true is rejected and the controller falls back to its sensorless estimate
//! (status bit 8). Pure: time is the `dt` argument.
//!
//! The model of one sway mode: phi'' = -w^2 phi - b a_trolley. Three checks:
//! - **Stuck** (too constant while the model says it moves): over a window of
//!   [`STUCK_WINDOW`] seconds, a real pendulum whose model acceleration averages |phi''|
//!   moves by at least about |phi''| T^2 / 8 (a sine around its turning point). A reading
//!   whose range stays below a quarter of that, while that expected motion is above
//!   [`NOISE_FLOOR`], is stuck: a sensor frozen at 0.1 rad on a parked crane (the model
//!   pulls it back at 0.04 rad/s^2) is caught in one window. A sensor stuck at 0 on a still
//!   load is indistinguishable from the truth and harmless.
//! - **Biased** (too large for too long): over a full sway period a real pendulum's model
//!   acceleration averages zero; its low-pass over [`BIAS_PERIODS`] periods staying above
//!   w^2 x [`MAX_BIAS`] means an offset of more than that.
//! - **Frozen**: the very same value for [`FROZEN_TIME`] while the model expects it to
//!   move by more than [`FROZEN_MIN`] in that time (a sensor or a PLC register that stopped
//!   updating; caught long before the stuck window). A sensor slower than about 3 Hz, or
//!   one quantised coarsely at a turning point of the swing, can trip it: the controller
//!   then runs sensorless for one window, which is safe.
//! - **Rate**: a reading changing faster than [`MAX_RATE`] since the last reading (a gap
//!   without readings included) is not a swinging load.
//!
//! A rejected sensor stays rejected until its readings pass every check again for one
//! window ([`STUCK_WINDOW`]) **and agree with the sensorless estimate** (the controller's
//! observer, which runs on the model alone while the sensor is rejected;
//! [`SwayMonitor::set_estimate`]) within [`MAX_BIAS`] all that window: a reading that
//! jumped to an offset and stays there passes every check once the jump is past, so
//! without the agreement it was taken back 2 s later with its offset, and the law drove
//! the trolley after it (a +0.1 rad step held 10 s in the standard joystick move: 13 m
//! from where the operator stopped, until the authority envelope cut it off).

use std::collections::VecDeque;

/// Window of the stuck check [s].
pub const STUCK_WINDOW: f64 = 2.0;
/// Most samples the stuck-check window reserves room for.
const MAX_WINDOW_SAMPLES: usize = 20_000;
/// Smallest expected motion over the window the stuck check acts on [rad].
pub const NOISE_FLOOR: f64 = 0.004;
/// Largest plausible offset of the reading's mean [rad].
pub const MAX_BIAS: f64 = 0.03;
/// Low-pass time constant of the bias check [sway periods].
pub const BIAS_PERIODS: f64 = 2.0;
/// Largest plausible |d phi / dt| between two readings [rad/s].
pub const MAX_RATE: f64 = 1.0;
/// The same value this long [s] is a frozen reading (if the model expects motion).
pub const FROZEN_TIME: f64 = 0.3;
/// Smallest expected motion over [`FROZEN_TIME`] the frozen check acts on [rad].
pub const FROZEN_MIN: f64 = 2e-4;
/// Time constant of the trolley-acceleration filter on the velocity differences [s].
const ACCEL_TAU: f64 = 0.2;

/// Why the sensor is rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    Frozen,
    Stuck,
    Biased,
    Rate,
}

/// See the module docs.
#[derive(Debug, Clone, Default)]
pub struct SwayMonitor {
    /// (time, reading, |model phi''|) over the last window.
    window: VecDeque<(f64, f64, f64)>,
    t: f64,
    /// The last reading and its time.
    previous: Option<(f64, f64)>,
    /// Since when the reading has kept exactly its value.
    same_since: f64,
    previous_velocity: Option<f64>,
    acceleration: f64,
    /// Low-pass of the model phi'' (signed) for the bias check, and its settled time.
    bias: f64,
    bias_time: f64,
    rejected: Option<Rejection>,
    /// Time the readings have passed every check since the rejection.
    clean_for: f64,
    /// The sensorless estimate of the angle for the next check [rad] (NaN: none).
    estimate: Option<f64>,
}

impl SwayMonitor {
    pub fn new() -> Self {
        Self::default()
    }

    /// Forget everything (controller restart).
    pub fn reset(&mut self) {
        // Keep the window's allocation: a restart after a fault allocates nothing.
        let mut window = std::mem::take(&mut self.window);
        window.clear();
        *self = Self::default();
        self.window = window;
    }

    /// Why the sensor is rejected now, if it is.
    /// A monitor whose window has room, from the start, for steps down to `min_dt` [s]:
    /// the window holds one sample per step over [`STUCK_WINDOW`], so a step shorter than
    /// any before (a read stamped when its request went out, right after a late one) would
    /// otherwise grow it on the cycle thread.
    pub fn for_min_step(min_dt: f64) -> Self {
        let mut m = Self::default();
        if min_dt.is_finite() && min_dt > 0.0 {
            let need = ((STUCK_WINDOW / min_dt).ceil() + 4.0).min(MAX_WINDOW_SAMPLES as f64);
            m.window.reserve(need as usize);
        }
        m
    }

    pub fn rejected(&self) -> Option<Rejection> {
        self.rejected
    }

    /// The controller's sensorless estimate of the angle [rad] for the next
    /// [`SwayMonitor::check`] (non-finite: none): while the sensor is rejected, its
    /// readings count as clean only where they agree with it within [`MAX_BIAS`].
    pub fn set_estimate(&mut self, phi: f64) {
        self.estimate = phi.is_finite().then_some(phi);
    }

    /// Judges one cycle's reading `y` [rad] (already finite and within the sensor's range;
    /// `None` = no reading) with the trolley velocity `v` [m/s], the mode's `omega`
    /// [rad/s] and coupling `b` [1/m], `dt` [s] after the previous call. Returns the reading
    /// to use: `y`, or `None` while the sensor is rejected.
    pub fn check(&mut self, y: Option<f64>, v: f64, omega: f64, b: f64, dt: f64) -> Option<f64> {
        if !(dt.is_finite() && dt > 0.0 && omega.is_finite() && omega > 0.0 && b.is_finite()) {
            return y.filter(|_| self.rejected.is_none());
        }
        self.t += dt;
        if let (Some(pv), true) = (self.previous_velocity, v.is_finite()) {
            let raw = (v - pv) / dt;
            let alpha = (dt / (ACCEL_TAU + dt)).clamp(0.0, 1.0);
            if raw.is_finite() {
                self.acceleration += alpha * (raw - self.acceleration);
            }
        }
        self.previous_velocity = v.is_finite().then_some(v);
        let Some(y) = y else {
            self.window.clear();
            return None;
        };
        let rate_bad = self
            .previous
            .is_some_and(|(p, tp)| ((y - p) / (self.t - tp).max(dt)).abs() > MAX_RATE);
        match self.previous {
            Some((p, _)) if p.to_bits() == y.to_bits() => {}
            _ => self.same_since = self.t,
        }
        self.previous = Some((y, self.t));
        let phi_dd = -omega * omega * y - b * self.acceleration;
        let frozen = self.t - self.same_since >= FROZEN_TIME
            && phi_dd.abs() * FROZEN_TIME * FROZEN_TIME / 2.0 > FROZEN_MIN;
        // Room for the whole window at this step (reserved once, during the first cycles; the
        // control cycle allocates nothing after warm-up). Capped: 2 s at 10 kHz.
        // Counted in f64 first: a dt of 1e-180 s must not overflow the sample count.
        let need = ((STUCK_WINDOW / dt).ceil() + 4.0).min(MAX_WINDOW_SAMPLES as f64) as usize;
        if self.window.capacity() < need {
            self.window.reserve(need - self.window.len().min(need));
        }
        self.window.push_back((self.t, y, phi_dd.abs()));
        while self
            .window
            .front()
            .is_some_and(|(t, _, _)| self.t - t > STUCK_WINDOW)
        {
            self.window.pop_front();
        }
        let full = self
            .window
            .front()
            .is_some_and(|(t, _, _)| self.t - t >= STUCK_WINDOW - 1.5 * dt);
        let stuck = full && {
            let (mut lo, mut hi, mut sum) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
            for &(_, r, a) in &self.window {
                lo = lo.min(r);
                hi = hi.max(r);
                sum += a;
            }
            let mean = sum / self.window.len() as f64;
            let expected = mean * STUCK_WINDOW * STUCK_WINDOW / 8.0;
            expected > NOISE_FLOOR && hi - lo < 0.25 * expected
        };
        let period = std::f64::consts::TAU / omega;
        let tau = BIAS_PERIODS * period;
        self.bias += (dt / (tau + dt)) * (phi_dd - self.bias);
        self.bias_time += dt;
        let biased = self.bias_time > 2.0 * tau && self.bias.abs() > omega * omega * MAX_BIAS;
        let verdict = if rate_bad {
            Some(Rejection::Rate)
        } else if frozen {
            Some(Rejection::Frozen)
        } else if stuck {
            Some(Rejection::Stuck)
        } else if biased {
            Some(Rejection::Biased)
        } else {
            None
        };
        match (self.rejected, verdict) {
            (_, Some(r)) => {
                self.rejected = Some(r);
                self.clean_for = 0.0;
            }
            (Some(_), None) => {
                let agrees = self.estimate.is_none_or(|e| (y - e).abs() <= MAX_BIAS);
                if agrees {
                    self.clean_for += dt;
                } else {
                    self.clean_for = 0.0;
                }
                if self.clean_for >= STUCK_WINDOW {
                    self.rejected = None;
                }
            }
            (None, None) => {}
        }
        if self.rejected.is_some() {
            None
        } else {
            Some(y)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;
    const W: f64 = 0.63; // 10 s period
    const B: f64 = 0.04; // ~1/L

    /// Steps as short as the monitor was built for never grow its window (the controller
    /// runs on the cycle thread, which must not allocate after warm-up).
    #[test]
    fn a_monitor_built_for_short_steps_never_grows_its_window() {
        let mut m = SwayMonitor::for_min_step(0.25 * DT);
        let cap = m.window.capacity();
        for k in 0..2_000 {
            let dt = if k % 3 == 0 { DT } else { 0.25 * DT };
            let _ = m.check(Some(0.01 * (k as f64 * 0.01).sin()), 0.0, W, B, dt);
        }
        assert_eq!(m.window.capacity(), cap);
    }

    /// A free pendulum swinging with amplitude `a` around `offset` for `secs`.
    fn swing(m: &mut SwayMonitor, t0: f64, secs: f64, a: f64, offset: f64) -> usize {
        let n = (secs / DT) as usize;
        (0..n)
            .filter(|k| {
                let t = t0 + *k as f64 * DT;
                m.check(Some(offset + a * (W * t).cos()), 0.0, W, B, DT)
                    .is_none()
            })
            .count()
    }

    /// The control proptest found this: a cycle of 7e-180 s overflowed the window's
    /// sample count (a panic in debug builds). Any positive dt is a valid call.
    #[test]
    fn a_vanishing_or_huge_cycle_time_is_judged_without_overflow() {
        for dt in [7.126_533_443_376_903e-180, f64::MIN_POSITIVE, 1e-12, 1e300] {
            let mut m = SwayMonitor::new();
            for _ in 0..3 {
                assert_eq!(m.check(Some(0.0), 0.0, W, B, dt), Some(0.0), "dt {dt}");
            }
            assert!(m.window.capacity() <= MAX_WINDOW_SAMPLES + 64, "dt {dt}");
        }
    }

    #[test]
    fn a_real_swing_or_a_still_load_is_never_rejected() {
        for a in [0.0, 0.001, 0.02, 0.2] {
            let mut m = SwayMonitor::new();
            assert_eq!(swing(&mut m, 0.0, 60.0, a, 0.0), 0, "amplitude {a}");
        }
    }

    #[test]
    fn a_sensor_frozen_off_zero_on_a_parked_crane_is_rejected_within_a_window() {
        for stuck in [0.1, 0.3, -0.05] {
            let mut m = SwayMonitor::new();
            swing(&mut m, 0.0, 10.0, 0.01, 0.0);
            let mut first = None;
            for k in 0..500 {
                if m.check(Some(stuck), 0.0, W, B, DT).is_none() && first.is_none() {
                    first = Some(k as f64 * DT);
                }
            }
            let t = first.expect("never rejected");
            assert!(t <= FROZEN_TIME + 0.05, "{stuck}: after {t} s");
            assert!(m.rejected().is_some());
            // the sensor comes back: accepted again after one clean window
            let rejected = swing(&mut m, 0.0, 10.0, 0.01, 0.0);
            assert!(rejected > 0 && m.rejected().is_none(), "{rejected}");
        }
    }

    #[test]
    fn a_noisy_stuck_sensor_is_rejected_within_the_window() {
        let mut m = SwayMonitor::new();
        swing(&mut m, 0.0, 10.0, 0.01, 0.0);
        // creeps to 0.1 rad (no jump), then sits there with 0.2 mrad of noise
        for k in 0..100 {
            m.check(Some(0.001 * k as f64), 0.0, W, B, DT);
        }
        let mut first = None;
        for k in 0..400 {
            let noise = if k % 2 == 0 { 1e-4 } else { -1e-4 };
            if m.check(Some(0.1 + noise), 0.0, W, B, DT).is_none() && first.is_none() {
                first = Some(k as f64 * DT);
            }
        }
        let t = first.expect("never rejected");
        assert!(t <= STUCK_WINDOW + 0.05, "after {t} s");
        assert_eq!(m.rejected(), Some(Rejection::Stuck));
    }

    #[test]
    fn a_biased_sensor_is_rejected() {
        let mut m = SwayMonitor::new();
        let rejected = swing(&mut m, 0.0, 90.0, 0.05, 0.1);
        assert!(rejected > 0);
        assert_eq!(m.rejected(), Some(Rejection::Biased));
    }

    #[test]
    fn a_jump_is_rejected() {
        let mut m = SwayMonitor::new();
        swing(&mut m, 0.0, 5.0, 0.02, 0.0);
        assert!(m.check(Some(0.5), 0.0, W, B, DT).is_none());
        assert_eq!(m.rejected(), Some(Rejection::Rate));
    }

    #[test]
    fn a_swing_held_by_a_constant_acceleration_is_plausible() {
        // trolley accelerating steadily: the load hangs at -b a / w^2 and does not move
        let mut m = SwayMonitor::new();
        let a = 0.3;
        let eq = -B * a / (W * W);
        let mut v = 0.0;
        for _ in 0..3000 {
            v += a * DT;
            assert!(m.check(Some(eq), v, W, B, DT).is_some());
        }
    }
}
