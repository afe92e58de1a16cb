//! The period-following input shaper of joystick mode: ZV, UM-ZV, ZVD or EI on the
//! operator's motion, with impulse times that follow the sway period while it changes.
//!
//! A shaper cancels the sway its first impulse excites with the later ones, which must
//! arrive at the right *phase* of the swing: half a cycle later for ZV. With a fixed period
//! that is a fixed delay; while hoisting the period changes during the move (7.6 s -> 11.8 s
//! lowering 15 -> 35 m), and a delay computed from the period *now* is wrong by the change.
//!
//! Here every change of the operator's speed is split, when it happens, into the shaper's
//! impulses of velocity, each scheduled for the time at which the swing will have run
//! through the impulse's phase with the period predicted for then (Eq. 47 along the rope
//! length forecast: see [`SwayForecast`]):
//!
//! ```text
//! Phi(t_i) - Phi(t_0) = phase_i,   Phi(t) = integral of 2 pi / T(t) dt
//! ```
//!
//! The impulses of a change sum to the change, so the shaped move reaches exactly the
//! operator's speeds (no creep, ever). A held *mean delay* (the whole train shifted so that
//! sum A_i t_i is the same for every change) makes it also end exactly where the operator's
//! move ends. For a constant period this is the textbook shaper. Impulses (undamped sway: the
//! open-loop mode has no damping worth using):
//!
//! | kind  | amplitudes                         | phases          | duration |
//! |-------|------------------------------------|-----------------|----------|
//! | ZV    | 1/2, 1/2                           | 0, pi           | T/2      |
//! | UM-ZV | 1, -1, 1                           | 0, pi/3, 2 pi/3 | T/3      |
//! | ZVD   | 1/4, 1/2, 1/4                      | 0, pi, 2 pi     | T        |
//! | EI    | (1+V)/4, (1-V)/2, (1+V)/4, V = 5 % | 0, pi, 2 pi     | T        |
//!
//! UM-ZV (unity magnitude) never commands more than the operator does and uses a third of
//! a period instead of ZV's half: it leaves T/6 of the tender's 0.5 T time allowance for the
//! drive lag and the feedback.
//!
use std::f64::consts::PI;

use super::shaper::EI_TOLERANCE;
use crate::control::settings::ShaperKind;
use crate::model::SwayMode;

/// Amplitudes and phases [rad] of one shaper (at most three impulses).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseImpulses {
    pub amplitudes: [f64; 3],
    pub phases: [f64; 3],
    pub count: usize,
}

/// The impulses of `kind` in phase terms.
pub fn phase_impulses(kind: ShaperKind) -> PhaseImpulses {
    let v = EI_TOLERANCE;
    let (amplitudes, phases, count) = match kind {
        ShaperKind::None => ([1.0, 0.0, 0.0], [0.0; 3], 1),
        ShaperKind::Zv => ([0.5, 0.5, 0.0], [0.0, PI, 0.0], 2),
        ShaperKind::UmZv => ([1.0, -1.0, 1.0], [0.0, PI / 3.0, 2.0 * PI / 3.0], 3),
        ShaperKind::Zvd => ([0.25, 0.5, 0.25], [0.0, PI, 2.0 * PI], 3),
        ShaperKind::Ei => (
            [(1.0 + v) / 4.0, (1.0 - v) / 2.0, (1.0 + v) / 4.0],
            [0.0, PI, 2.0 * PI],
            3,
        ),
    };
    PhaseImpulses {
        amplitudes,
        phases,
        count,
    }
}

/// The sway frequency expected over the next period or so: the period ramps linearly,
/// T(t) = T0 + k min(t, t_end), while the rope length ramps toward the hoist target at the
/// hoist speed, then stays (T is close to linear in time for a rope paid out at constant
/// speed: T ~ sqrt(L) bends less over one move than w ~ 1 / sqrt(L)); ln c likewise. The
/// phase then has a closed form and so has its inverse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwayForecast {
    period0: f64,
    period_rate: f64,
    ramp_end: f64,
    /// The mode's [`excitation_gain`] along the ramp, relative to now's: 1 + gain_rate t.
    gain_rate: f64,
}

/// How much sway a velocity impulse excites in `mode`, as it is seen later in another mode:
/// c = b sqrt(mu / w).
///
/// A velocity impulse dv kicks phi' by -b dv: amplitude b dv / w, action
/// J = mu w A^2 / 2 = dv^2 b^2 mu / (2 w). While the rope is hoisted slowly against the
/// period the action is (adiabatically) kept, so the amplitude that impulse leaves in the mode
/// of a later instant is dv c / sqrt(mu w) there: two impulses cancel later when their
/// dv c cancel, not their dv. (A pendulum: c ~ L^(1/4); lowering 15 -> 19.5 m during a
/// UM-ZV train changes it by 7 %.)
pub fn excitation_gain(mode: &SwayMode) -> f64 {
    mode.coupling * mode.action_scale()
}

impl SwayForecast {
    /// The mode stays as it is.
    pub fn constant(mode: &SwayMode) -> Self {
        Self {
            period0: mode.period,
            period_rate: 0.0,
            ramp_end: 0.0,
            gain_rate: 0.0,
        }
    }

    /// The mode moves from `now` to `then` over `duration` [s] and stays there.
    pub fn ramp(now: &SwayMode, then: &SwayMode, duration: f64) -> Self {
        if !(duration.is_finite() && duration > 1e-3 && then.is_valid() && now.is_valid()) {
            return Self::constant(now);
        }
        let gain_rate = (excitation_gain(then) / excitation_gain(now) - 1.0) / duration;
        Self {
            period0: now.period,
            period_rate: (then.period - now.period) / duration,
            ramp_end: duration,
            gain_rate: if gain_rate.is_finite() {
                gain_rate
            } else {
                0.0
            },
        }
    }

    /// The impulse amplitudes of `imp` for impulses released at `times` [s from now]: each
    /// divided by the excitation gain expected at its time, scaled back to the same sum, so
    /// that the sway the impulses leave cancels while the mode changes (see
    /// [`excitation_gain`]). A constant mode gives `imp`'s own amplitudes.
    fn amplitudes(&self, imp: &PhaseImpulses, times: &[f64; 3]) -> [f64; 3] {
        if self.gain_rate == 0.0 {
            return imp.amplitudes;
        }
        let mut a = [0.0; 3];
        let mut sum = 0.0;
        let mut weighted = 0.0;
        for ((out, &ai), &t) in a.iter_mut().zip(&imp.amplitudes).zip(times).take(imp.count) {
            let g = 1.0 + self.gain_rate * t.clamp(0.0, self.ramp_end);
            if !(g.is_finite() && g > 0.0) {
                return imp.amplitudes;
            }
            *out = ai / g;
            sum += ai;
            weighted += *out;
        }
        let scale = sum / weighted;
        if !(scale.is_finite() && scale > 0.0) {
            return imp.amplitudes;
        }
        a.iter_mut().for_each(|x| *x *= scale);
        a
    }

    /// The period expected `t` [s] from now.
    pub fn period(&self, t: f64) -> f64 {
        self.period0 + self.period_rate * t.clamp(0.0, self.ramp_end)
    }

    /// Phase the swing runs through from now to `t` [s] from now [rad].
    fn phase_to(&self, t: f64) -> f64 {
        let tau = std::f64::consts::TAU;
        let t = t.max(0.0);
        let r = t.min(self.ramp_end);
        let on_ramp = if self.period_rate.abs() > 1e-9 && r > 0.0 {
            tau / self.period_rate * (self.period(r) / self.period0).ln()
        } else {
            tau * r / self.period0
        };
        let rest = (t - r) * tau / self.period(r);
        if (on_ramp + rest).is_finite() {
            on_ramp + rest
        } else {
            0.0
        }
    }

    /// The time D after `from` [s] at which the swing has run through `dphi` [rad] more.
    fn time_for_phase(&self, from: f64, dphi: f64) -> f64 {
        let tau = std::f64::consts::TAU;
        let mut t = from.max(0.0);
        let mut left = dphi;
        if t < self.ramp_end && self.period_rate.abs() > 1e-9 {
            // On the ramp: phase from t to t + D = (2 pi / k) ln(T(t + D) / T(t)).
            let k = self.period_rate;
            let p = self.period(t);
            let end_phase = tau / k * (self.period(self.ramp_end) / p).ln();
            if end_phase >= left {
                let d = p * ((k * left / tau).exp() - 1.0) / k;
                return if d.is_finite() { d.max(0.0) } else { 0.0 };
            }
            left -= end_phase;
            t = self.ramp_end;
        }
        let d = (t - from.max(0.0)) + left * self.period(t) / tau;
        if d.is_finite() {
            d.max(0.0)
        } else {
            0.0
        }
    }
}

/// Rounds of the mean-delay shift (each re-solves the impulse times from the new start).
const SHIFT_ROUNDS: usize = 3;

/// One scheduled impulse: a velocity change due when the swing's phase reaches `due`,
/// expected (by the forecast it was scheduled with) at time `expected` [s].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Pending {
    due: f64,
    dv: f64,
    expected: f64,
}

/// A fixed-capacity FIFO of pending impulses (one per cycle at most: no allocation after
/// construction).
#[derive(Debug, Clone)]
struct Queue {
    items: Vec<Pending>,
    head: usize,
    len: usize,
}

impl Queue {
    fn new(capacity: usize) -> Self {
        Self {
            items: vec![Pending::default(); capacity.max(1)],
            head: 0,
            len: 0,
        }
    }

    fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// Becomes a copy of `other`, reusing this queue's storage when the capacities match
    /// (they do for two shapers built alike: no allocation then).
    fn copy_from(&mut self, other: &Queue) {
        if self.items.len() == other.items.len() {
            self.items.copy_from_slice(&other.items);
        } else {
            self.items.clone_from(&other.items);
        }
        self.head = other.head;
        self.len = other.len;
    }

    /// Appends; when full (a cycle far shorter than the configured one), the new impulse
    /// merges into the newest so no speed is ever lost.
    fn push(&mut self, p: Pending) {
        let cap = self.items.len();
        if self.len == cap {
            let last = (self.head + self.len - 1) % cap;
            if let Some(it) = self.items.get_mut(last) {
                it.dv += p.dv;
            }
            return;
        }
        let at = (self.head + self.len) % cap;
        if let Some(it) = self.items.get_mut(at) {
            *it = p;
            self.len += 1;
        }
    }

    /// Removes every impulse at the front that is due by `phase`; returns their sum and
    /// the sum of dv (t_expected) over them.
    fn pop_due(&mut self, phase: f64) -> (f64, f64) {
        let cap = self.items.len();
        let mut sum = 0.0;
        let mut moment = 0.0;
        while self.len > 0 {
            let Some(front) = self.items.get(self.head).copied() else {
                break;
            };
            if front.due > phase {
                break;
            }
            sum += front.dv;
            moment += front.dv * front.expected;
            self.head = (self.head + 1) % cap;
            self.len -= 1;
        }
        (sum, moment)
    }
}

/// The shaper: the pending impulses of every speed change not yet fully applied.
#[derive(Debug, Clone)]
pub struct PhaseShaper {
    kind: ShaperKind,
    impulses: PhaseImpulses,
    /// One queue per impulse index (each is in due order).
    queues: [Queue; 3],
    /// The swing's accumulated phase [rad], from the frequency of every cycle.
    phase: f64,
    delays: [f64; 3],
    /// Time since the last clear [s] (the impulses' expected and actual times).
    time: f64,
    /// The operator's speed: the sum of every change so far [m/s].
    speed: f64,
    /// Lead of the shaped move over the operator's: sum over changes of dv t_change minus
    /// sum over impulses of dv t_release (released ones at their actual time, pending ones
    /// where the forecast put them) [m]. At rest it is how far the shaped move ends from
    /// the operator's; with every mean delay D it is -D x speed.
    lead: f64,
}

impl PhaseShaper {
    /// A shaper whose longest delay can be `max_delay` [s] (the longest period the settings
    /// allow, for ZVD and EI, plus the mean-delay shift) for a cycle of `h` [s].
    pub fn new(kind: ShaperKind, max_delay: f64, h: f64) -> Self {
        let h = if h.is_finite() && h > 0.0 { h } else { 0.01 };
        let n = (max_delay / h).ceil() + 3.0;
        let n = if n.is_finite() && n > 3.0 {
            n.min(1e6) as usize
        } else {
            3
        };
        let n = if kind == ShaperKind::None { 1 } else { n };
        Self {
            kind,
            impulses: phase_impulses(kind),
            queues: [Queue::new(n), Queue::new(n), Queue::new(n)],
            phase: 0.0,
            delays: [0.0; 3],
            time: 0.0,
            speed: 0.0,
            lead: 0.0,
        }
    }

    /// Becomes a copy of `other` (the same state, pending impulses included) without
    /// allocating when both were built with the same [`PhaseShaper::new`] arguments: a
    /// scratch copy to run the pending impulses forward on.
    pub fn copy_from(&mut self, other: &PhaseShaper) {
        self.kind = other.kind;
        self.impulses = other.impulses;
        for (q, o) in self.queues.iter_mut().zip(&other.queues) {
            q.copy_from(o);
        }
        self.phase = other.phase;
        self.delays = other.delays;
        self.time = other.time;
        self.speed = other.speed;
        self.lead = other.lead;
    }

    /// The shaper kind.
    pub fn kind(&self) -> ShaperKind {
        self.kind
    }

    /// Forgets everything scheduled (a new start from a trolley at constant speed).
    pub fn clear(&mut self) {
        self.queues.iter_mut().for_each(Queue::clear);
        self.phase = 0.0;
        self.delays = [0.0; 3];
        self.time = 0.0;
        self.speed = 0.0;
        self.lead = 0.0;
    }

    /// How far the shaped move is off the operator's move delayed by `mean_delay` [m]
    /// (what the end position will be off by unless later changes make it up).
    pub fn position_debt(&self, mean_delay: f64) -> f64 {
        self.lead + mean_delay * self.speed
    }

    /// The speed change still to come from the pending impulses [m/s].
    pub fn pending_speed(&self) -> f64 {
        self.queues
            .iter()
            .flat_map(|q| {
                let cap = q.items.len().max(1);
                (0..q.len).filter_map(move |k| q.items.get((q.head + k) % cap))
            })
            .map(|p| p.dv)
            .sum()
    }

    /// Whether impulses are still pending (the shaped move is not finished).
    pub fn pending(&self) -> bool {
        self.queues.iter().any(|q| q.len > 0)
    }

    /// The planned delays [s] of the impulses of the last speed change (for tests).
    pub fn delays(&self) -> [f64; 3] {
        self.delays
    }

    /// The amplitude-weighted mean delay of this shaper at a sway frequency `omega` [s].
    pub fn mean_delay_at(&self, omega: f64) -> f64 {
        let imp = self.impulses;
        let m: f64 = (0..imp.count)
            .map(|i| imp.amplitudes[i] * imp.phases[i])
            .sum();
        if omega > 0.0 && omega.is_finite() {
            m / omega
        } else {
            0.0
        }
    }

    /// One cycle: the operator's raw velocity change `dv` [m/s] over this cycle of `dt` [s]
    /// goes in, with this cycle's sway frequency `omega` [rad/s] and the forecast of the
    /// coming ones; the shaped acceleration for this cycle [m/s^2] comes out.
    ///
    /// Each raw change is split into the shaper's impulses, each due when the swing's phase
    /// (accumulated from the frequency of every cycle since, so exact whatever the hoist
    /// does) has advanced by the impulse's phase. The impulses of a change sum to the change:
    /// the shaped move reaches exactly the operator's speeds. With `mean_delay` > 0 [s] the
    /// whole train is started later, as the `forecast` says, so that its mean delay is that
    /// value for every change: then the shaped move also ends where the operator's does
    /// while the period changes (a lowering move would otherwise decelerate later than it
    /// accelerated and overrun by V x the change of the mean delay).
    pub fn step(
        &mut self,
        dv: f64,
        dt: f64,
        omega: f64,
        forecast: &SwayForecast,
        mean_delay: f64,
    ) -> f64 {
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 1e-3 };
        if self.kind == ShaperKind::None {
            return if dv.is_finite() { dv / dt } else { 0.0 };
        }
        let dv = if dv.is_finite() { dv } else { 0.0 };
        let omega = if omega.is_finite() && omega > 0.0 {
            omega
        } else {
            1.0
        };
        if dv != 0.0 {
            self.schedule_change(dv, dt, forecast, mean_delay);
        }
        // Due by the middle of this cycle: applied over it.
        let now = self.phase + 0.5 * omega * dt;
        let released = self.time + 0.5 * dt;
        let mut out = 0.0;
        for q in &mut self.queues {
            let (sum, moment) = q.pop_due(now);
            out += sum;
            // Released now rather than when the forecast expected it.
            self.lead -= sum * released - moment;
        }
        self.phase += omega * dt;
        self.time += dt;
        if !self.pending() && self.speed.abs() < 1e-9 {
            // At rest with nothing to come: the move is over, what is left is its end.
            self.speed = 0.0;
            self.lead = 0.0;
            self.time = 0.0;
        }
        out / dt
    }

    fn schedule_change(&mut self, dv: f64, dt: f64, forecast: &SwayForecast, mean_delay: f64) {
        let imp = self.impulses;
        // A change toward rest pays back its share of the position debt (the forecast the
        // earlier impulses were timed by may have been wrong: a hoist that starts late):
        // its mean delay is moved by -debt / speed, so that the debt falls in proportion
        // to the speed and is zero when the operator's speed is.
        let v = self.speed;
        let slowing = v != 0.0 && (v + dv) * v >= 0.0 && (v + dv).abs() < v.abs();
        let mean_delay = if slowing && mean_delay > 0.0 {
            let shift = (-self.position_debt(mean_delay) / v).clamp(-mean_delay, mean_delay);
            mean_delay + shift
        } else {
            mean_delay
        };
        self.speed += dv;
        let mut shift = 0.0;
        let mut times = [0.0; 3];
        for _ in 0..SHIFT_ROUNDS {
            if mean_delay <= 0.0 {
                break;
            }
            for (t, phase) in times.iter_mut().zip(imp.phases).take(imp.count) {
                *t = shift + forecast.time_for_phase(shift, phase);
            }
            let amplitudes = forecast.amplitudes(&imp, &times);
            let sum_at: f64 = times
                .iter()
                .zip(amplitudes)
                .take(imp.count)
                .map(|(t, a)| a * t)
                .sum();
            shift = (shift + mean_delay - sum_at).max(0.0);
        }
        let start = self.phase + forecast.phase_to(shift);
        for (t, phase) in times.iter_mut().zip(imp.phases).take(imp.count) {
            *t = shift + forecast.time_for_phase(shift, phase);
        }
        let amplitudes = forecast.amplitudes(&imp, &times);
        for (((t, q), phase), a) in times
            .iter_mut()
            .zip(self.queues.iter_mut())
            .zip(imp.phases)
            .zip(amplitudes)
            .take(imp.count)
        {
            // Released in the first cycle whose middle the due phase has passed (see
            // `step`): expected there, so that only the forecast's error counts as debt.
            let released = ((*t / dt - 0.5).ceil().max(0.0) + 0.5) * dt;
            q.push(Pending {
                due: start + phase,
                dv: dv * a,
                expected: self.time + released,
            });
            self.lead -= dv * a * (released - 0.5 * dt);
        }
        self.delays = times;
    }
}

#[cfg(test)]
pub(super) mod tests;
