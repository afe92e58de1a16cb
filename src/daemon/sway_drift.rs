//! The sway sensor against the pendulum: a real payload's sway **rate** cannot jump. Pure:
//! the caller passes the time; no clock, no I/O.
//!
//! The single-mode model (the controller's, this cycle's w, b and rope length L) is
//! `phi'' = -w^2 phi - b a - (2 L'/L) phi' + d`, `a` the trolley's acceleration, `d` what
//! the model does not know (wind, a snag, model error). Integrated twice over a window from
//! its start `t0`, with the reading `y` in place of `phi`,
//!
//! ```text
//! P(t) = y(t) + int_t0^t [ w^2 int_t0^s y + b (v(s) - v(t0)) + 2 (L'/L) (y(s) - y(t0)) ] ds
//! ```
//!
//! is, for a real pendulum, `y(t0) + y'(t0) (t - t0) + int int d`: a straight line bent only
//! by `d` (`P'' = d`). No trolley acceleration is differentiated (`b v` enters, not `b a`).
//! A sensor that starts to drift at a rate `r` (a drifting inclinometer, a camera whose
//! target creeps) puts a **kink** of `r` into `P`: the reading's rate steps from one sample to
//! the next, which only an impulse on the payload could do. The residual is that kink:
//! the least-squares slope of `P` over the last `H` seconds less its slope over the `H`
//! before, for `H` in [`HALF_WINDOWS`] (a short window sees a fast drift early, a long one a
//! slower drift through more noise). A real pendulum's kink is at most
//!
//! - **`K x` its standard error** ([`CONFIDENCE`]): the noise the window itself shows (the
//!   scatter of `P` about the two lines, at least [`NOISE_FLOOR`]), the samples counted as
//!   independent at most every [`SENSOR_SAMPLE`] s and only where the reading changed (a
//!   value held for several reads is one reading);
//! - plus **the wind**: `|d| <= w^2 x control::sway_monitor::MAX_BIAS` (a force that would
//!   hold the payload 0.03 rad off the vertical, the largest plausible mean offset the
//!   sway monitor allows), which bends the slope by at most `|d| H` between the windows'
//!   centres;
//! - plus **the timing**: a read sampled up to its skew off its stamp (a late cycle, a
//!   time-scaled simulator) moves `P` by its slope times that: `2 x skew x` the two
//!   slopes over `H`;
//! - plus **the model error**: [`MODEL_ERROR`] of the model's own curvature `w^2 |y|` over
//!   `H` (a sway period 2 % off is 4 % on w^2), and the sensor's latency
//!   ([`SENSOR_LATENCY`]): a reading that lags the velocity by it moves the kink by `b`
//!   x latency x the change of the mean trolley acceleration between the windows.
//!
//! A jump faster than `control::sway_monitor::MAX_RATE` is not judged here: the sway
//! monitor rejects that reading (sensorless, no FAULT) and the window starts afresh.
//!
//! Past that for [`super::consistency::CONFIRM_CYCLES`] reads in a row the sway sensor is
//! named (FAULT `inconsistent_input`, signal `sway_angle`). A steady drift is a kink only
//! where it starts (and where it stops); after the episode the daemon withholds the
//! reading from the controller (sensorless, status bit 8) until it agrees with the
//! sensorless estimate within [`AGREE_TOLERANCE`] for [`AGREE_TIME`]: a drift that goes on
//! stays withheld, the reading that comes back to the truth is used again.
//!
//! What it cannot see: a drift that starts more slowly than wind could bend the payload's
//! rate within the longest window, `w^2 x MAX_BIAS x 1 s` (10 mrad/s on 30 m of rope; with
//! the noise allowance about 12 mrad/s at 0.5 mrad of sensor noise, 18 mrad/s at 2 mrad),
//! is what a wind load building up at that rate looks like, and a drift that ramps in
//! smoothly is no kink. Those are left to the sway monitor's bias check.

use std::collections::VecDeque;

use crate::control::notch::Notch;
use crate::control::sway_monitor::{MAX_BIAS, MAX_RATE};

/// Half-windows `H` of the kink test [s]: the slope over the last `H` against the slope
/// over the `H` before.
pub const HALF_WINDOWS: [f64; 3] = [0.25, 0.5, 1.0];
/// Samples closer than this [s] are not stored (a faster cycle adds nothing the sensor
/// resolves).
pub const SAMPLE_SPACING: f64 = 0.01;
/// A gap between two reads longer than this [s] restarts the window.
pub const MAX_SAMPLE_GAP: f64 = 0.05;
/// A sway sensor's readings count as independent at most this often [s] (50 Hz; a sensor
/// sampled faster is counted at 50 Hz, a PLC that holds a reading for two cycles is).
pub const SENSOR_SAMPLE: f64 = 0.02;
/// Least noise [rad] the standard error assumes: the quantisation of a reading with the
/// register resolution `settings::cross::SWAY_RESOLUTION` (1 mrad), 1 mrad / sqrt(12).
pub const NOISE_FLOOR: f64 = 2.9e-4;
/// Standard errors a real pendulum's kink stays within (6 sigma: a false alarm is rarer
/// than once in 10^8 independent windows).
pub const CONFIDENCE: f64 = 6.0;
/// The model's relative error on its curvature w^2 phi (a period 2 % off is 4 % on w^2;
/// the rest is the single-mode model of an elastic two-rope pendulum).
pub const MODEL_ERROR: f64 = 0.1;
/// The sway sensor's latency against the trolley velocity allowed for [s] (the daemon is
/// specified for up to 60 ms).
pub const SENSOR_LATENCY: f64 = 0.06;
/// A named episode ends once the kink is back below this fraction of its bound (the
/// windows that see one kink dip below the bound now and then as it passes through them:
/// one kink, one episode).
pub const RELEASE_RATIO: f64 = 0.5;
/// After a drift episode, the reading is used again once it agrees with the sensorless
/// estimate within this [rad] (the wind allowance `MAX_BIAS`: a real gust moves the
/// payload that far from what the trolley alone explains)...
pub const AGREE_TOLERANCE: f64 = MAX_BIAS;
/// ... for this long [s] in a row.
pub const AGREE_TIME: f64 = 2.0;
/// Quality of the notch at the payload-rotation frequency (its width w_r / Q covers the
/// model's rotation frequency 25 % off either way): a sway sensor on the headblock sees the
/// payload's rotation mode (1.2-1.6 Hz) as well as the sway, which the single-mode model
/// has not; within a window a fraction of its cycle long it reads as a slope. The reading
/// and the velocity pass the same notch, so the model's equation holds for what is fitted
/// (a linear filter commutes with it); a drift passes it delayed by 1 / (Q w_r), about
/// 0.06 s.
pub const ROTATION_NOTCH_Q: f64 = 2.0;
/// Room for the longest window at [`SAMPLE_SPACING`], with margin.
const CAPACITY: usize = 256;
const _: () = assert!(2.0 * HALF_WINDOWS[2] / (0.9 * SAMPLE_SPACING) < CAPACITY as f64);

/// What the check needs of the sway mode this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwayModel {
    /// Angular frequency w [rad/s].
    pub omega: f64,
    /// Coupling b of `phi'' = -w^2 phi - b a` [1/m].
    pub coupling: f64,
    /// Pendulum length L [m] (the hoist's rate over it is the `2 L'/L` term).
    pub length: f64,
    /// The payload-rotation mode's angular frequency [rad/s] (`model::rotation_omega_sq`),
    /// notched out of the reading and the velocity alike; NaN: no notch.
    pub rotation_omega: f64,
}

impl SwayModel {
    fn usable(&self) -> bool {
        self.omega.is_finite()
            && self.omega > 0.0
            && self.coupling.is_finite()
            && self.length.is_finite()
            && self.length > 0.0
    }
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    y: f64,
    v: f64,
    /// Cable length [m] (its rate is the `L'` of the model).
    cable: f64,
    model: SwayModel,
    /// The raw reading changed since the previous one (a PLC or a sensor that holds a value
    /// for several reads gives one independent reading, not several).
    fresh: bool,
    /// How far the read's sampling may lie from its time stamp [s].
    skew: f64,
}

/// The kink and its bound over the last judged window (for tests and the docs' tables).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kink {
    /// Slope change of `P` [rad/s] of the window with the largest ratio to its bound.
    pub kink: f64,
    /// Its bound [rad/s].
    pub bound: f64,
    /// The half-window [s].
    pub half_window: f64,
}

/// See the module docs.
#[derive(Debug, Clone)]
pub struct SwayDrift {
    samples: VecDeque<Sample>,
    /// The last raw reading stored and its time (the jump test), and the notches.
    raw: Option<(f64, f64)>,
    notch_y: Notch,
    notch_v: Notch,
    /// Scratch for `P` over the window (reserved once).
    p: Vec<f64>,
    last: Kink,
}

impl Default for SwayDrift {
    fn default() -> Self {
        Self::new()
    }
}

impl SwayDrift {
    pub fn new() -> Self {
        Self {
            samples: VecDeque::with_capacity(CAPACITY),
            raw: None,
            notch_y: Notch::default(),
            notch_v: Notch::default(),
            p: Vec::with_capacity(CAPACITY),
            last: Kink::default(),
        }
    }

    /// Forgets the history (keeps the allocation).
    pub fn reset(&mut self) {
        self.samples.clear();
        self.raw = None;
        self.notch_y.reset();
        self.notch_v.reset();
        self.last = Kink::default();
    }

    /// The last judged window.
    pub fn last(&self) -> Kink {
        self.last
    }

    /// Takes the reading `y` [rad] at `t` [s] with the trolley velocity `v` [m/s], the
    /// cable length [m] and this cycle's model; `None` for any of them restarts the window.
    /// Returns the kink's ratio to its bound (> 1: past it; 0 while the window fills).
    pub fn feed(
        &mut self,
        t: f64,
        y: Option<f64>,
        v: f64,
        cable: f64,
        skew: f64,
        model: Option<SwayModel>,
    ) -> f64 {
        let (Some(y), Some(model)) = (y, model) else {
            self.reset();
            return 0.0;
        };
        if !(t.is_finite() && y.is_finite() && v.is_finite() && cable.is_finite() && model.usable())
        {
            self.reset();
            return 0.0;
        }
        if let Some((last_t, last_y)) = self.raw {
            let gap = t - last_t;
            // (both times are finite here)
            if !(0.0..=MAX_SAMPLE_GAP).contains(&gap)
                || (y - last_y).abs() > MAX_RATE * gap.max(SAMPLE_SPACING)
            {
                // time going backwards, a gap in the reads (a fault's, a late cycle's: the
                // trapezoids and the notch need the sensor's own rate), or a jump no
                // swinging load makes (the sway monitor's rate check rejects the reading
                // for it; the window starts afresh after it)
                self.reset();
            } else if gap < 0.9 * SAMPLE_SPACING {
                return self.ratio();
            }
        }
        let dt = self.raw.map_or(SAMPLE_SPACING, |(last_t, _)| t - last_t);
        let fresh = self
            .raw
            .is_none_or(|(_, last_y)| last_y.to_bits() != y.to_bits());
        self.raw = Some((t, y));
        let wr = model.rotation_omega;
        let (y, v) = (
            self.notch_y.filter(y, wr, ROTATION_NOTCH_Q, dt),
            self.notch_v.filter(v, wr, ROTATION_NOTCH_Q, dt),
        );
        let longest = 2.0 * HALF_WINDOWS[HALF_WINDOWS.len() - 1];
        while self.samples.len() >= CAPACITY
            || self
                .samples
                .front()
                .is_some_and(|s| t - s.t > longest + 1e-9)
        {
            self.samples.pop_front();
        }
        self.samples.push_back(Sample {
            t,
            y,
            v,
            fresh,
            skew: if skew.is_finite() { skew.abs() } else { 0.0 },
            cable,
            model,
        });
        let mut best = Kink::default();
        let mut best_ratio = 0.0;
        for h in HALF_WINDOWS {
            if let Some(k) = self.kink(t, h) {
                let ratio = if k.bound > 0.0 {
                    k.kink.abs() / k.bound
                } else {
                    f64::INFINITY
                };
                if ratio.is_nan() || ratio > best_ratio {
                    best_ratio = if ratio.is_nan() { f64::INFINITY } else { ratio };
                    best = k;
                }
            }
        }
        self.last = best;
        best_ratio
    }

    fn ratio(&self) -> f64 {
        if self.last.bound > 0.0 {
            self.last.kink.abs() / self.last.bound
        } else {
            0.0
        }
    }

    /// The kink over the window of half-width `h` ending at `t`, once the samples cover it.
    fn kink(&mut self, t: f64, h: f64) -> Option<Kink> {
        let start = t - 2.0 * h;
        // The window must be covered from its start (within one sample).
        if self.samples.front()?.t > start + 1.5 * SAMPLE_SPACING {
            return None;
        }
        let first = self.samples.iter().position(|s| s.t >= start - 1e-9)?;
        let s0 = self.samples[first];
        // P over the window, from its first sample.
        self.p.clear();
        let (mut int_y, mut g_prev, mut int_g) = (0.0, 0.0, 0.0);
        let mut prev = s0;
        self.p.push(s0.y);
        for s in self.samples.iter().skip(first + 1) {
            let dt = s.t - prev.t;
            int_y += 0.5 * (s.y + prev.y) * dt;
            let m = s.model;
            let hoist = 2.0 * (s.cable - prev.cable) / (dt * m.length);
            let g = m.omega * m.omega * int_y + m.coupling * (s.v - s0.v) + hoist * (s.y - s0.y);
            int_g += 0.5 * (g + g_prev) * dt;
            g_prev = g;
            prev = *s;
            self.p.push(s.y + int_g);
        }
        let window = self.samples.range(first..);
        let mid = t - h;
        let (pre, post) = (
            Fit::over(window.clone(), &self.p, |s| s.t < mid),
            Fit::over(window, &self.p, |s| s.t >= mid),
        );
        let (pre, post) = (pre?, post?);
        let kink = post.slope - pre.slope;
        // the noise the window itself shows, at least the quantisation
        let dof = (pre.n + post.n).saturating_sub(4).max(1) as f64;
        let sigma = ((pre.sse + post.sse) / dof).sqrt().max(NOISE_FLOOR);
        let se = |f: &Fit| {
            let independent = (f.span / SENSOR_SAMPLE)
                .min(f.distinct as f64)
                .min(f.n as f64)
                .max(1.0);
            // the slope's standard error with `independent` samples over the span
            sigma * (12.0 / (independent * f.span.max(SAMPLE_SPACING).powi(2))).sqrt()
        };
        let noise = (se(&pre).powi(2) + se(&post).powi(2)).sqrt();
        let m = self.samples.back().map(|s| s.model)?;
        let w2 = m.omega * m.omega;
        let wind = w2 * MAX_BIAS * h;
        let peak = self
            .samples
            .range(first..)
            .fold(0.0f64, |a, s| a.max(s.y.abs()));
        let model = MODEL_ERROR * w2 * peak * h;
        // a sample taken up to `skew` off its stamp moves P by its slope times that
        let skew = self
            .samples
            .range(first..)
            .fold(0.0f64, |a, s| a.max(s.skew));
        let timing = 2.0 * skew * (pre.slope.abs() + post.slope.abs()) / h;
        let latency =
            m.coupling.abs() * SENSOR_LATENCY * (post.acceleration - pre.acceleration).abs();
        Some(Kink {
            kink,
            bound: CONFIDENCE * noise + wind + model + latency + timing,
            half_window: h,
        })
    }
}

/// A least-squares line through part of the window.
#[derive(Debug, Clone, Copy)]
struct Fit {
    slope: f64,
    /// Sum of the squared residuals.
    sse: f64,
    n: usize,
    /// Time spanned [s].
    span: f64,
    /// Samples whose raw reading changed.
    distinct: usize,
    /// Mean trolley acceleration over the span [m/s^2].
    acceleration: f64,
}

impl Fit {
    fn over<'a>(
        samples: impl Iterator<Item = &'a Sample> + Clone,
        p: &[f64],
        keep: impl Fn(&Sample) -> bool,
    ) -> Option<Self> {
        let pts = || {
            samples
                .clone()
                .zip(p.iter())
                .filter(|(s, _)| keep(s))
                .map(|(s, &p)| (s.t, p, s.v, s.fresh))
        };
        let (mut n, mut distinct, mut st, mut sp) = (0usize, 0usize, 0.0, 0.0);
        let (mut t_lo, mut t_hi, mut v_lo, mut v_hi) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0);
        for (t, p, v, fresh) in pts() {
            n += 1;
            distinct += usize::from(fresh);
            st += t;
            sp += p;
            if t < t_lo {
                t_lo = t;
                v_lo = v;
            }
            if t > t_hi {
                t_hi = t;
                v_hi = v;
            }
        }
        if n < 3 {
            return None;
        }
        let (tm, pm) = (st / n as f64, sp / n as f64);
        let (mut stt, mut stp) = (0.0, 0.0);
        for (t, p, _, _) in pts() {
            stt += (t - tm) * (t - tm);
            stp += (t - tm) * (p - pm);
        }
        // (the times are finite)
        if stt <= 0.0 {
            return None;
        }
        let slope = stp / stt;
        let sse = pts()
            .map(|(t, p, _, _)| {
                let e = p - pm - slope * (t - tm);
                e * e
            })
            .sum();
        let span = t_hi - t_lo;
        Some(Self {
            slope,
            sse,
            n,
            span,
            distinct,
            acceleration: if span > 0.0 {
                (v_hi - v_lo) / span
            } else {
                0.0
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;
    const MODEL: SwayModel = SwayModel {
        omega: 0.57,
        coupling: 1.0 / 30.0,
        length: 30.0,
        rotation_omega: 8.0,
    };

    /// A deterministic noise in [-1, 1).
    fn noise(k: usize) -> f64 {
        let n = (k as u64)
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((n >> 33) as f64) / ((1u64 << 31) as f64) * 2.0 - 1.0
    }

    /// Feeds `secs` of `f(t)` (reading) held for 20 ms like a 50 Hz sensor; the first time
    /// the ratio passes 1.
    fn run(m: &mut SwayDrift, t0: f64, secs: f64, f: impl Fn(f64, usize) -> f64) -> Option<f64> {
        let mut first = None;
        let n = (secs / DT).round() as usize;
        for k in 0..n {
            let t = t0 + k as f64 * DT;
            let held = k - k % 2;
            let y = f(t0 + held as f64 * DT, held);
            if m.feed(t, Some(y), 0.0, 30.0, 0.001, Some(MODEL)) > 1.0 && first.is_none() {
                first = Some(t - t0);
            }
        }
        first
    }

    #[test]
    fn a_free_swing_with_noise_is_no_kink() {
        for (a, sigma) in [(0.0, 0.002), (0.05, 0.002), (0.3, 0.0005), (0.01, 0.0)] {
            let mut m = SwayDrift::new();
            let got = run(&mut m, 0.0, 60.0, |t, k| {
                a * (MODEL.omega * t).cos() + sigma * 1.7 * noise(k)
            });
            assert_eq!(got, None, "amplitude {a}, noise {sigma}");
        }
    }

    #[test]
    fn a_drift_is_a_kink_named_within_a_fraction_of_a_period() {
        for (rate, sigma, within) in [(0.02, 0.0005, 0.4), (0.02, 0.002, 1.0), (0.1, 0.002, 0.4)] {
            let mut m = SwayDrift::new();
            let swing = |t: f64| 0.003 * (MODEL.omega * t).cos();
            assert_eq!(
                run(&mut m, 0.0, 10.0, |t, k| swing(t) + sigma * 1.7 * noise(k)),
                None
            );
            let got = run(&mut m, 10.0, 3.0, |t, k| {
                swing(t) + rate * (t - 10.0) + sigma * 1.7 * noise(k)
            });
            assert!(
                got.is_some_and(|t| t <= within),
                "{rate} rad/s, {sigma} rad: {got:?}"
            );
        }
    }

    #[test]
    fn a_gust_bent_swing_is_no_kink() {
        // A force that would hold the payload 25 mrad off, as a 3 s half-sine: the
        // payload integrated exactly from the force, read with noise.
        let mut m = SwayDrift::new();
        let (mut phi, mut rate) = (0.0f64, 0.0f64);
        let w2 = MODEL.omega * MODEL.omega;
        let mut first = None;
        for k in 0..3000 {
            let t = k as f64 * DT;
            let d = if (2.0..5.0).contains(&t) {
                w2 * 0.025 * (std::f64::consts::PI * (t - 2.0) / 3.0).sin()
            } else {
                0.0
            };
            rate += (-w2 * phi + d) * DT;
            phi += rate * DT;
            let y = phi + 0.0005 * 1.7 * noise(k);
            if m.feed(t, Some(y), 0.0, 30.0, 0.001, Some(MODEL)) > 1.0 && first.is_none() {
                first = Some(t);
            }
        }
        assert_eq!(first, None);
    }

    #[test]
    fn no_reading_or_no_model_restarts_and_never_panics() {
        let mut m = SwayDrift::new();
        assert_eq!(m.feed(0.0, None, 0.0, 30.0, 0.001, Some(MODEL)), 0.0);
        assert_eq!(
            m.feed(0.01, Some(f64::NAN), 0.0, 30.0, 0.001, Some(MODEL)),
            0.0
        );
        assert_eq!(
            m.feed(0.02, Some(0.0), f64::INFINITY, 30.0, 0.001, Some(MODEL)),
            0.0
        );
        let bad = SwayModel {
            omega: 0.0,
            ..MODEL
        };
        assert_eq!(m.feed(0.03, Some(0.0), 0.0, 30.0, 0.001, Some(bad)), 0.0);
        for k in 0..500 {
            let r = m.feed(k as f64 * DT, Some(0.0), 0.0, 30.0, 0.001, Some(MODEL));
            assert!(r.is_finite() && r <= 1.0, "{k}: {r}");
        }
        assert!(m.samples.capacity() <= CAPACITY + 64);
    }
}
