//! The plan: a fixed-size, `Copy` acceleration command profile (a release ramp and up to
//! four jerk-limited pulses), evaluated by the controller every cycle.

use crate::control::modal::Oscillator;

/// Most pulses a plan holds: two for the speed change to cruise, two for the stop; a
/// replan that finishes the previous stop first and then moves on holds six.
pub const MAX_PULSES: usize = 6;

/// One jerk-limited acceleration pulse: a ramp up over `rise`, a plateau of `flat`, a ramp
/// down over `rise`. Its area (the speed it adds) is `amplitude * (rise + flat)` and its
/// centroid is at `start + rise + flat / 2`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pulse {
    /// Start time since the plan start [s].
    pub start: f64,
    /// Signed plateau (peak) acceleration [m/s^2].
    pub amplitude: f64,
    /// Ramp time, up and down alike [s].
    pub rise: f64,
    /// Plateau time [s].
    pub flat: f64,
}

impl Pulse {
    /// The pulse of area `sign * level * width` (width: the plateau time a pulse without
    /// ramps would need) at jerk `jerk`: a trapezoid with ramps level / jerk when
    /// width >= level / jerk, otherwise a triangle of peak sqrt(level width jerk), whose
    /// ramps are then shorter and within the jerk limit too. Width <= 0 gives no pulse.
    pub fn jerk_limited(start: f64, sign: f64, level: f64, jerk: f64, width: f64) -> Self {
        if !(width > 0.0 && level > 0.0) {
            return Self {
                start,
                ..Self::default()
            };
        }
        let ramp = if jerk.is_finite() { level / jerk } else { 0.0 };
        if width >= ramp {
            Self {
                start,
                amplitude: sign * level,
                rise: ramp,
                flat: width - ramp,
            }
        } else {
            let peak = (level * width * jerk).sqrt();
            Self {
                start,
                amplitude: sign * peak,
                rise: peak / jerk,
                flat: 0.0,
            }
        }
    }

    /// End time [s].
    pub fn end(&self) -> f64 {
        self.start + 2.0 * self.rise + self.flat
    }

    /// Duration [s].
    pub fn duration(&self) -> f64 {
        2.0 * self.rise + self.flat
    }

    /// Speed the pulse adds [m/s].
    pub fn area(&self) -> f64 {
        self.amplitude * (self.rise + self.flat)
    }

    /// Centroid time [s] (the pulse is symmetric).
    pub fn centroid(&self) -> f64 {
        self.start + self.rise + 0.5 * self.flat
    }

    fn is_empty(&self) -> bool {
        self.amplitude == 0.0
    }

    /// Command at time `t` [m/s^2].
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        let tau = t - self.start;
        if tau <= 0.0 || self.is_empty() {
            return 0.0;
        }
        let (r, f) = (self.rise, self.flat);
        if tau < r {
            self.amplitude * tau / r
        } else if tau <= r + f {
            self.amplitude
        } else if tau < 2.0 * r + f {
            self.amplitude * (2.0 * r + f - tau) / r
        } else {
            0.0
        }
    }

    /// Integral of the command from the pulse start to `t` [m/s].
    #[inline]
    pub fn integral(&self, t: f64) -> f64 {
        let tau = t - self.start;
        if tau <= 0.0 || self.is_empty() {
            return 0.0;
        }
        let (a, r, f) = (self.amplitude, self.rise, self.flat);
        if tau < r {
            a * tau * tau / (2.0 * r)
        } else if tau <= r + f {
            a * (0.5 * r + (tau - r))
        } else if tau < 2.0 * r + f {
            let left = 2.0 * r + f - tau;
            a * (r + f) - a * left * left / (2.0 * r)
        } else {
            a * (r + f)
        }
    }

    /// Integral of the command and of time x command over [t0, inf): (speed added, first
    /// moment) [m/s, m]. Exact (the pulse is piecewise linear).
    pub fn moments_from(&self, t0: f64) -> (f64, f64) {
        if self.is_empty() {
            return (0.0, 0.0);
        }
        let c = self.corners();
        let a = self.amplitude;
        let mut acc = (0.0, 0.0);
        for (lo, hi, u_lo, u_hi) in [
            (c[0], c[1], 0.0, a),
            (c[1], c[2], a, a),
            (c[2], c[3], a, 0.0),
        ] {
            let seg = linear_moments(lo, hi, u_lo, u_hi, t0);
            acc.0 += seg.0;
            acc.1 += seg.1;
        }
        acc
    }

    /// Its corner times, in order.
    pub(crate) fn corners(&self) -> [f64; 4] {
        let s = self.start;
        [
            s,
            s + self.rise,
            s + self.rise + self.flat,
            s + 2.0 * self.rise + self.flat,
        ]
    }
}

/// Moments of a command linear from (lo, u_lo) to (hi, u_hi), over the part after t0.
fn linear_moments(lo: f64, hi: f64, u_lo: f64, u_hi: f64, t0: f64) -> (f64, f64) {
    if hi.is_nan() || lo.is_nan() || hi <= lo || hi <= t0 {
        return (0.0, 0.0);
    }
    let (a, ua) = if lo < t0 {
        (t0, u_lo + (u_hi - u_lo) * (t0 - lo) / (hi - lo))
    } else {
        (lo, u_lo)
    };
    let w = hi - a;
    // integral of u and of t u for u linear on [a, hi]
    (
        0.5 * w * (ua + u_hi),
        w / 6.0 * (a * (2.0 * ua + u_hi) + hi * (ua + 2.0 * u_hi)),
    )
}

/// What made a plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlanKind {
    /// Nothing to do: at rest at the target with no sway to cancel (the command only
    /// releases to zero).
    #[default]
    Hold,
    /// A target move: speed change to cruise, cruise, stop at the target, each speed change
    /// two pulses solved for zero sway at its end.
    Target,
    /// A stop with the two pulses solved for zero sway; the position is free.
    ShapedStop,
    /// A stop shaped in closed form (ZV: two half-amplitude pulses half a period apart),
    /// when the solved stop was not possible. The sway already present is not cancelled.
    ZvStop,
}

/// A planned feedforward acceleration command u(t) (what is sent to the drive; the trolley
/// follows it through the drive lag). Small and `Copy`: no heap.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Plan {
    pub(crate) release_from: f64,
    pub(crate) release_time: f64,
    pub(crate) pulses: [Pulse; MAX_PULSES],
    pub(crate) count: usize,
    pub(crate) limit: f64,
    pub(crate) duration: f64,
    pub(crate) end_position: f64,
    pub(crate) end_sway: Oscillator,
    pub(crate) cruise_speed: f64,
    pub(crate) iterations: u32,
    pub(crate) kind: PlanKind,
    /// Index of the first pulse of the stop (`count` when the plan has no separate stop).
    pub(crate) stop_from: usize,
    /// The move also ends sway-free at the detuned frequency (`frequency_robustness`).
    pub(crate) robust: bool,
}

impl Plan {
    /// A plan of just the release ramp: the current command `u0` ramped to zero at `jerk`.
    pub(crate) fn releasing(u0: f64, jerk: f64, limit: f64) -> Self {
        let u0 = if u0.is_finite() {
            u0.clamp(-limit, limit)
        } else {
            0.0
        };
        let release_time = if u0 != 0.0 && jerk.is_finite() && jerk > 0.0 {
            u0.abs() / jerk
        } else {
            0.0
        };
        let u0 = if release_time > 0.0 { u0 } else { 0.0 };
        Self {
            release_from: u0,
            release_time,
            limit,
            duration: release_time,
            ..Self::default()
        }
    }

    pub(crate) fn set_pulses(&mut self, pulses: &[Pulse]) {
        self.count = 0;
        self.pulses = [Pulse::default(); MAX_PULSES];
        for p in pulses.iter().filter(|p| !p.is_empty()).take(MAX_PULSES) {
            self.pulses[self.count] = *p;
            self.count += 1;
        }
        self.duration = self
            .pulses()
            .iter()
            .map(Pulse::end)
            .fold(self.release_time, f64::max)
            .max(0.0);
        self.stop_from = self.count;
    }

    /// Moments of the command over [0, inf): (integral of u, integral of t u).
    pub(crate) fn moments(&self) -> (f64, f64) {
        let mut acc = linear_moments(0.0, self.release_time, self.release_from, 0.0, 0.0);
        for p in self.pulses() {
            let m = p.moments_from(0.0);
            acc.0 += m.0;
            acc.1 += m.1;
        }
        acc
    }

    /// The rest of this plan seen from `elapsed` seconds after its start (t = 0 of the
    /// result is then): pulses already under way keep a negative start.
    pub(crate) fn shifted(&self, elapsed: f64) -> Plan {
        let e = elapsed.max(0.0);
        let mut p = *self;
        if e < self.release_time {
            p.release_from = self.release_from * (1.0 - e / self.release_time);
            p.release_time = self.release_time - e;
        } else {
            p.release_from = 0.0;
            p.release_time = 0.0;
        }
        let mut kept = [Pulse::default(); MAX_PULSES];
        let mut n = 0;
        let mut stop_from = None;
        for (i, q) in self.pulses().iter().enumerate() {
            if q.end() - e > 0.0 {
                if i >= self.stop_from && stop_from.is_none() {
                    stop_from = Some(n);
                }
                kept[n] = Pulse {
                    start: q.start - e,
                    ..*q
                };
                n += 1;
            }
        }
        p.set_pulses(&kept[..n]);
        p.stop_from = stop_from.unwrap_or(p.count);
        p
    }

    /// Start of the stop pair [s] (infinite when the plan has none).
    pub(crate) fn stop_start(&self) -> f64 {
        self.pulses()
            .get(self.stop_from)
            .map_or(f64::INFINITY, |p| p.start)
    }

    /// The acceleration command at `t` [s] since the plan start [m/s^2]: 0 after the end
    /// (and for t < 0 or a non-finite t, the command at 0).
    pub fn command(&self, t: f64) -> f64 {
        let t = if t.is_finite() { t.max(0.0) } else { 0.0 };
        let mut u = if t < self.release_time {
            self.release_from * (1.0 - t / self.release_time)
        } else {
            0.0
        };
        for p in self.pulses() {
            u += p.value(t);
        }
        u.clamp(-self.limit, self.limit)
    }

    /// Integral of the command from 0 to `t` [m/s] (the speed the plan has added by then,
    /// before the drive lag).
    pub fn command_integral(&self, t: f64) -> f64 {
        if !t.is_finite() || t <= 0.0 {
            return 0.0;
        }
        let mut f = if t < self.release_time {
            self.release_from * (t - 0.5 * t * t / self.release_time)
        } else {
            0.5 * self.release_from * self.release_time
        };
        // Pulses under way at t = 0 (a replan's) count from 0 only.
        for p in self.pulses() {
            f += p.integral(t) - p.integral(0.0);
        }
        f
    }

    /// The mean command over [t, t + dt] [m/s^2]: what a controller with cycle dt should
    /// hold over the cycle starting at t, so that the speed it adds per cycle is exactly the
    /// plan's. The planner predicts with the command held at such means on its own grid.
    pub fn command_mean(&self, t: f64, dt: f64) -> f64 {
        if !(dt > 0.0 && dt.is_finite()) {
            return self.command(t);
        }
        let m = (self.command_integral(t + dt) - self.command_integral(t)) / dt;
        if m.is_finite() {
            m.clamp(-self.limit, self.limit)
        } else {
            0.0
        }
    }

    /// Time at which the command has returned to zero for good [s].
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Where the model trolley comes to rest [m].
    pub fn end_position(&self) -> f64 {
        self.end_position
    }

    /// The model sway (phi, phi') when the trolley has come to rest (zero within the
    /// solver's tolerance for `Target` and `ShapedStop` plans).
    pub fn end_sway(&self) -> Oscillator {
        self.end_sway
    }

    /// Cruise speed [m/s] (0 for stops).
    pub fn cruise_speed(&self) -> f64 {
        self.cruise_speed
    }

    /// Newton iterations used, all phases together.
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// Whether the move is insensitive to a sway-frequency error (it also ends sway-free
    /// at w (1 + `frequency_robustness`); see `planner/robust.rs`).
    pub fn is_robust(&self) -> bool {
        self.robust
    }

    /// What made this plan.
    pub fn kind(&self) -> PlanKind {
        self.kind
    }

    /// The pulses, in time order.
    pub fn pulses(&self) -> &[Pulse] {
        &self.pulses[..self.count]
    }

    /// The initial command ramped to zero at the start [m/s^2] and the ramp's length [s].
    pub fn release(&self) -> (f64, f64) {
        (self.release_from, self.release_time)
    }

    /// Every corner of the command (release end, pulse corners), in time order, and how
    /// many there are.
    pub(crate) fn corners(&self) -> ([f64; 4 * MAX_PULSES + 1], usize) {
        let mut out = [f64::INFINITY; 4 * MAX_PULSES + 1];
        let mut n = 0;
        if self.release_time > 0.0 {
            out[n] = self.release_time;
            n += 1;
        }
        for p in self.pulses() {
            for c in p.corners() {
                out[n] = c;
                n += 1;
            }
        }
        out[..n].sort_unstable_by(f64::total_cmp);
        (out, n)
    }
}
