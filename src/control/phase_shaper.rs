//! The period-following input shaper of joystick mode: ZV, UM-ZV, ZVD or EI on the
//! operator's motion, with impulse times that follow the sway period while it changes.
//!
//! A shaper cancels the sway its first impulse excites with the later ones, which must
//! arrive at the right *phase* of the swing: half a cycle later for ZV. With a fixed period
//! that is a fixed delay; while hoisting the period changes during the move (7.6 s -> 11.8 s
//! lowering 15 -> 35 m), and a delay computed from the period *now* is wrong by the change.
//! Here the history carries the accumulated sway phase Phi(t) = integral of w dt next to the
//! operator's [position, velocity, acceleration], and impulse i is read at the delay d_i with
//!
//! ```text
//! Phi(now) - Phi(now - d_i) = phase_i
//! ```
//!
//! i.e. at the phase the swing has really advanced since, with the frequency of every cycle
//! in between (Eq. 47 at the rope length of that cycle). For a constant period this is the
//! textbook shaper. Impulses (undamped sway: the open-loop mode has no damping worth using):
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
//! Shaping the position and velocity channels too (not only the acceleration) makes a
//! finished move end exactly where the operator's own move ends, at rest, even while the
//! delays change: every channel of a finished move is constant, and the amplitudes sum to 1.

use std::f64::consts::PI;

use super::delay_line::DelayLine;
use super::modal::ModeParams;
use super::settings::ShaperKind;
use super::shaper::EI_TOLERANCE;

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

/// ln c of the sway mode: an acceleration step of 1 m/s^2 starts a swing of amplitude
/// b / w^2 [rad]; as the mode changes slowly afterwards the swing keeps its adiabatic
/// invariant (amplitude^2 mu w), so in invariant units the step's excitation is
/// c = b sqrt(mu w) / w^2. Impulses issued at different times cancel when their
/// excitations do, so the later impulses of a shaper are scaled by c(then) / c(now).
pub fn excitation(mode: &ModeParams) -> f64 {
    let c = mode.coupling * (mode.modal_mass * mode.omega).sqrt() / (mode.omega * mode.omega);
    if c.is_finite() && c > 0.0 {
        c.ln()
    } else {
        0.0
    }
}

/// Newton iterations per impulse and cycle when solving for its delay (each starts from the
/// previous cycle's delay, which is already close: the period changes slowly).
const DELAY_ITERATIONS: usize = 4;

/// The shaper with its history.
#[derive(Debug, Clone)]
pub struct PhaseShaper {
    kind: ShaperKind,
    impulses: PhaseImpulses,
    /// [position, velocity, acceleration, Phi, ln c] (c: see [`excitation`]).
    history: DelayLine<5>,
    phase: f64,
    /// Time since the last [`PhaseShaper::fill`] [s] (capped): beyond it the history is
    /// the filled constant, at the frequency of the fill.
    since_fill: f64,
    fill_omega: f64,
    delays: [f64; 3],
    max_delay: f64,
}

impl PhaseShaper {
    /// A shaper whose longest delay can be `max_delay` [s] (the longest period the settings
    /// allow, for ZVD and EI) on a grid of `h` [s].
    pub fn new(kind: ShaperKind, max_delay: f64, h: f64) -> Self {
        let len = if kind == ShaperKind::None {
            h
        } else {
            max_delay
        };
        Self {
            kind,
            impulses: phase_impulses(kind),
            history: DelayLine::new(len, h, [0.0; 5]),
            phase: 0.0,
            since_fill: 0.0,
            fill_omega: 1.0,
            delays: [0.0; 3],
            max_delay: len,
        }
    }

    /// The shaper kind.
    pub fn kind(&self) -> ShaperKind {
        self.kind
    }

    /// Forgets the history: the shaper behaves as if `sample` had been its input for ever,
    /// with the sway at frequency `omega` [rad/s].
    pub fn fill(&mut self, sample: [f64; 3], mode: &ModeParams) {
        let omega = mode.omega;
        self.phase = 0.0;
        self.history
            .fill([sample[0], sample[1], sample[2], 0.0, excitation(mode)]);
        self.since_fill = 0.0;
        self.fill_omega = if omega.is_finite() && omega > 0.0 {
            omega
        } else {
            1.0
        };
        self.delays = [0.0; 3];
    }

    /// The delays [s] of the impulses in use after the last step (for tests and plots).
    pub fn delays(&self) -> [f64; 3] {
        self.delays
    }

    /// Phi(now) - Phi(now - d).
    fn phase_back(&self, d: f64) -> f64 {
        if d <= self.since_fill {
            self.phase - self.history.read(d)[3]
        } else {
            // Beyond the fill: the history is flat in value; its phase advanced at the
            // fill's frequency.
            let at_fill = self.phase - self.history.read(self.since_fill)[3];
            at_fill + (d - self.since_fill) * self.fill_omega
        }
    }

    /// Pushes this cycle's raw operator motion [position, velocity, acceleration], `dt` [s]
    /// after the previous one, with this cycle's sway frequency `omega` [rad/s], and returns
    /// the shaped motion.
    pub fn step(&mut self, sample: [f64; 3], dt: f64, mode: &ModeParams) -> [f64; 3] {
        if self.kind == ShaperKind::None {
            return sample;
        }
        let omega = mode.omega;
        let ln_c = excitation(mode);
        let omega = if omega.is_finite() && omega > 0.0 {
            omega
        } else {
            self.fill_omega
        };
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        self.phase += omega * dt;
        self.since_fill = (self.since_fill + dt).min(self.max_delay);
        self.history
            .push([sample[0], sample[1], sample[2], self.phase, ln_c], dt);
        let imp = self.impulses;
        let mut out = [0.0; 3];
        let mut weight = 0.0;
        for i in 0..imp.count {
            let target = imp.phases[i];
            let mut d = if target == 0.0 {
                0.0
            } else {
                let mut d = self.delays[i].max(target / omega * 0.5);
                for _ in 0..DELAY_ITERATIONS {
                    let err = target - self.phase_back(d);
                    d = (d + err / omega).clamp(0.0, self.max_delay);
                }
                d
            };
            if !d.is_finite() {
                d = target / omega;
            }
            self.delays[i] = d;
            let past = self.history.read(d);
            // The impulse excites the sway in proportion to c now; the first impulse of the
            // same input change excited it with c then: scale so they still cancel.
            let r = (past[4] - ln_c).clamp(-1.0, 1.0).exp();
            let a = imp.amplitudes[i] * r;
            weight += a;
            for (o, x) in out.iter_mut().zip(past.iter()) {
                *o += a * x;
            }
        }
        // Renormalise: the amplitudes sum to 1, so a finished move ends where the operator's
        // does, and the ratios that cancel the sway are kept.
        if weight.abs() > 1e-6 {
            for o in &mut out {
                *o /= weight;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn mode_at(period: f64) -> crate::control::modal::ModeParams {
        let w = std::f64::consts::TAU / period;
        crate::control::modal::ModeParams {
            omega: w,
            coupling: w * w / 9.81,
            modal_mass: 50e3 * (9.81 / (w * w)).powi(2),
        }
    }

    fn residual(kind: ShaperKind, ratio: f64) -> f64 {
        let imp = phase_impulses(kind);
        let (mut c, mut s) = (0.0, 0.0);
        for i in 0..imp.count {
            c += imp.amplitudes[i] * (ratio * imp.phases[i]).cos();
            s += imp.amplitudes[i] * (ratio * imp.phases[i]).sin();
        }
        c.hypot(s)
    }

    #[test]
    fn every_shaper_cancels_at_its_frequency_and_sums_to_one() {
        for k in [ShaperKind::Zv, ShaperKind::UmZv, ShaperKind::Zvd] {
            assert!(residual(k, 1.0) < 1e-12, "{k:?}");
            let imp = phase_impulses(k);
            let sum: f64 = imp.amplitudes.iter().take(imp.count).sum();
            assert!((sum - 1.0).abs() < 1e-12);
        }
        assert!((residual(ShaperKind::Ei, 1.0) - EI_TOLERANCE).abs() < 1e-12);
        // 10 % frequency error: ZVD is the robust one.
        assert!(residual(ShaperKind::Zvd, 1.1) < 0.03);
        assert!(residual(ShaperKind::UmZv, 1.1) < 0.2);
    }

    /// An undamped oscillator phi'' + w(t)^2 phi = -b a driven by the shaped acceleration of
    /// a 40 m move: returns the residual amplitude relative to the unshaped one.
    fn shaped_move(kind: ShaperKind, period: impl Fn(f64) -> f64) -> (f64, [f64; 3]) {
        use crate::control::modal::{ModeParams, Oscillator};
        let dt = 0.01;
        let mut sh = PhaseShaper::new(kind, 14.0, dt);
        sh.fill([0.0, 0.0, 0.0], &mode_at(period(0.0)));
        let (mut shaped, mut raw) = (Oscillator::REST, Oscillator::REST);
        let (mut x, mut v) = (0.0f64, 0.0f64);
        let mut out = [0.0; 3];
        let mut last_mode = None;
        for k in 0..8000 {
            let t = k as f64 * dt;
            let a = if t < 6.0 {
                0.5
            } else if (13.33..19.33).contains(&t) {
                -0.5
            } else {
                0.0
            };
            let w = std::f64::consts::TAU / period(t);
            let mode = ModeParams {
                omega: w,
                coupling: w * w / 9.81,
                modal_mass: 50e3 * (9.81 / (w * w)).powi(2),
            };
            if let Some(old) = last_mode {
                shaped.remode(&old, &mode);
                raw.remode(&old, &mode);
            }
            last_mode = Some(mode);
            out = sh.step([x, v, a], dt, &mode);
            shaped.step(&mode, out[2], dt);
            raw.step(&mode, a, dt);
            x += v * dt + 0.5 * a * dt * dt;
            v += a * dt;
        }
        let w = std::f64::consts::TAU / period(80.0);
        let r = shaped.amplitude(w) / raw.amplitude(w);
        assert!(
            (out[0] - x).abs() < 1e-9,
            "{kind:?}: ends at {} vs {x}",
            out[0]
        );
        assert!(out[1].abs() < 1e-9 && out[2].abs() < 1e-12);
        (r, sh.delays())
    }

    #[test]
    fn constant_period_textbook_delays_and_no_residual() {
        for kind in [ShaperKind::Zv, ShaperKind::UmZv, ShaperKind::Zvd] {
            let (r, d) = shaped_move(kind, |_| 9.0);
            assert!(r < 2e-3, "{kind:?}: {r}");
            let expect = match kind {
                ShaperKind::Zv => 4.5,
                ShaperKind::UmZv => 3.0,
                _ => 9.0,
            };
            let last = d.iter().copied().fold(0.0, f64::max);
            assert!((last - expect).abs() < 1e-6, "{kind:?}: {d:?}");
        }
    }

    #[test]
    fn following_the_period_beats_the_period_now_while_hoisting() {
        // Lowering 15 -> 35 m during the move: the period grows 7.6 -> 11.8 s.
        let period = |t: f64| 7.6 + (11.8 - 7.6) * (t / 19.33).min(1.0);
        let (r, _) = shaped_move(ShaperKind::UmZv, period);
        assert!(
            r < 0.03,
            "UM-ZV following the period leaves {r} of the unshaped sway"
        );
        let (rz, _) = shaped_move(ShaperKind::Zv, period);
        assert!(rz < 0.03, "ZV: {rz}");
    }
}
/// Lowering 15 -> 35 m and raising 35 -> 15 m during a 40 m move (period 7.6 <-> 11.8 s):
/// the period-following shaper against the same shaper tuned to the period now.
#[cfg(test)]
mod hoisting {
    use super::tests::mode_at;
    use super::*;
    use crate::control::modal::{ModeParams, Oscillator};
    #[test]
    fn phase_following_cuts_the_hoisting_residual_tenfold() {
        for kind in [ShaperKind::Zv, ShaperKind::UmZv, ShaperKind::Zvd] {
            for hoist in [true, false] {
                let period = |t: f64| {
                    if hoist {
                        7.6 + (11.8 - 7.6) * (t / 19.33).min(1.0)
                    } else {
                        11.8 - (11.8 - 7.6) * (t / 19.33).min(1.0)
                    }
                };
                let dt = 0.01;
                let mut sh = PhaseShaper::new(kind, 14.0, dt);
                sh.fill([0.0; 3], &mode_at(period(0.0)));
                let mut cl = crate::control::shaper::Shaper::new(kind, 14.0, dt);
                let (mut a1, mut a2, mut raw) =
                    (Oscillator::REST, Oscillator::REST, Oscillator::REST);
                let (mut x, mut v) = (0.0f64, 0.0f64);
                let mut last: Option<ModeParams> = None;
                for k in 0..8000 {
                    let t = k as f64 * dt;
                    let a = if t < 6.0 {
                        0.5
                    } else if (13.33..19.33).contains(&t) {
                        -0.5
                    } else {
                        0.0
                    };
                    let w = std::f64::consts::TAU / period(t);
                    let mode = ModeParams {
                        omega: w,
                        coupling: w * w / 9.81,
                        modal_mass: 50e3 * (9.81 / (w * w)).powi(2),
                    };
                    if let Some(o) = last {
                        a1.remode(&o, &mode);
                        a2.remode(&o, &mode);
                        raw.remode(&o, &mode);
                    }
                    last = Some(mode);
                    let o1 = sh.step([x, v, a], dt, &mode);
                    let o2 = cl.step([x, v, a], dt, w, 0.0);
                    a1.step(&mode, o1[2], dt);
                    a2.step(&mode, o2[2], dt);
                    raw.step(&mode, a, dt);
                    x += v * dt + 0.5 * a * dt * dt;
                    v += a * dt;
                }
                let w = std::f64::consts::TAU / period(80.0);
                let follow = a1.amplitude(w) / raw.amplitude(w);
                let now = a2.amplitude(w) / raw.amplitude(w);
                // Measured: following 0.75-1.2 % of the unshaped sway, period-now 3.2-9.6 %.
                assert!(
                    follow < 0.015 && follow < 0.4 * now,
                    "{kind:?} lowering={hoist}: {follow} vs {now}"
                );
            }
        }
    }
}
