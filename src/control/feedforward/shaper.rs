//! Input shapers on the operator's acceleration demand (Singhose): ZV, ZVD and EI, retuned
//! every cycle from the sway frequency in use.
//!
//! A shaper convolves the demand with impulses A_i at times t_i (sum A_i = 1, so the final
//! speed and position of a finished move are unchanged):
//!
//! - ZV:  A = [1, K] / (1 + K) at [0, Td/2]
//! - ZVD: A = [1, 2K, K^2] / (1 + K)^2 at [0, Td/2, Td]
//! - EI (5% tolerance V): A = [(1 + V)/4, (1 - V)/2 K, (1 + V)/4 K^2] / sum at [0, Td/2, Td]
//!   (the undamped EI amplitudes with the same damping weighting as ZVD: an approximation
//!   for zeta > 0, exact for zeta = 0)
//!
//! with K = exp(-zeta pi / sqrt(1 - zeta^2)), Td = 2 pi / (w sqrt(1 - zeta^2)).
//! The demand history lives in a [`DelayLine`]: the impulse times move with the period.

use crate::control::feedback::delay_line::DelayLine;
use crate::control::settings::ShaperKind;

/// EI residual vibration tolerance.
pub const EI_TOLERANCE: f64 = 0.05;

/// Impulse amplitudes and times of one shaper at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Impulses {
    pub amplitudes: [f64; 3],
    pub times: [f64; 3],
    /// How many of the three are used.
    pub count: usize,
}

/// Impulses of `kind` for natural frequency `omega` [rad/s] and damping ratio `zeta`.
pub fn impulses(kind: ShaperKind, omega: f64, zeta: f64) -> Impulses {
    let zeta = zeta.clamp(0.0, 0.9);
    let root = (1.0 - zeta * zeta).sqrt();
    let k = (-zeta * std::f64::consts::PI / root).exp();
    let td = std::f64::consts::TAU / (omega * root);
    let times = [0.0, 0.5 * td, td];
    match kind {
        ShaperKind::None => Impulses {
            amplitudes: [1.0, 0.0, 0.0],
            times,
            count: 1,
        },
        ShaperKind::Zv => Impulses {
            amplitudes: [1.0 / (1.0 + k), k / (1.0 + k), 0.0],
            times,
            count: 2,
        },
        ShaperKind::UmZv => Impulses {
            // Undamped unity-magnitude ZV: +1, -1, +1 at 0, T/6, T/3.
            amplitudes: [1.0, -1.0, 1.0],
            times: [0.0, td / 6.0, td / 3.0],
            count: 3,
        },
        ShaperKind::Zvd => {
            let d = (1.0 + k) * (1.0 + k);
            Impulses {
                amplitudes: [1.0 / d, 2.0 * k / d, k * k / d],
                times,
                count: 3,
            }
        }
        ShaperKind::Ei => {
            let v = EI_TOLERANCE;
            let a = [
                (1.0 + v) / 4.0,
                (1.0 - v) / 2.0 * k,
                (1.0 + v) / 4.0 * k * k,
            ];
            let s = a[0] + a[1] + a[2];
            Impulses {
                amplitudes: [a[0] / s, a[1] / s, a[2] / s],
                times,
                count: 3,
            }
        }
    }
}

/// The shaper with its demand history.
#[derive(Debug, Clone)]
pub struct Shaper {
    kind: ShaperKind,
    history: DelayLine<3>,
    unit: Impulses,
    unit_zeta: f64,
}

impl Shaper {
    /// A shaper that can delay by up to `max_duration` [s] (the longest damped period the
    /// settings allow) on a grid of `h` [s].
    pub fn new(kind: ShaperKind, max_duration: f64, h: f64) -> Self {
        let len = if kind == ShaperKind::None {
            h
        } else {
            max_duration
        };
        Self {
            kind,
            history: DelayLine::new(len, h, [0.0; 3]),
            unit: impulses(kind, 1.0, 0.0),
            unit_zeta: 0.0,
        }
    }

    /// Fills the history with `sample` (a shaper that has seen `sample` forever).
    pub fn fill(&mut self, sample: [f64; 3]) {
        self.history.fill(sample);
    }

    /// Pushes this cycle's raw operator motion [position, velocity, acceleration] and returns
    /// the shaped motion: sum A_i * motion(t - t_i), channel by channel. Shaping the position
    /// (not only the acceleration) makes a finished move end exactly at the raw end position
    /// and at rest even when the t_i change during the move; the three channels are then
    /// consistent to first order in the rate of change of the period.
    pub fn step(&mut self, sample: [f64; 3], dt: f64, omega: f64, zeta: f64) -> [f64; 3] {
        if self.kind == ShaperKind::None {
            return sample;
        }
        self.history.push(sample, dt);
        // Amplitudes depend on zeta only and times scale with 1 / omega: recompute the
        // unit-frequency impulses only when zeta changes (normally never).
        if zeta != self.unit_zeta {
            self.unit = impulses(self.kind, 1.0, zeta);
            self.unit_zeta = zeta;
        }
        let imp = self.unit;
        let inv = 1.0 / omega;
        let mut out = [0.0; 3];
        for (a, t) in imp
            .amplitudes
            .iter()
            .zip(imp.times.iter().map(|t| t * inv))
            .take(imp.count)
        {
            let d = self.history.read(t);
            for (o, x) in out.iter_mut().zip(d.iter()) {
                *o += a * x;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Residual vibration of an undamped oscillator after a unit step in acceleration
    /// shaped by `kind` tuned at `omega_tuned`, excited at `omega_true` (percent of unshaped).
    fn residual(kind: ShaperKind, omega_tuned: f64, omega_true: f64) -> f64 {
        let imp = impulses(kind, omega_tuned, 0.0);
        let (mut c, mut s) = (0.0, 0.0);
        for (a, t) in imp.amplitudes.iter().zip(imp.times.iter()).take(imp.count) {
            c += a * (omega_true * t).cos();
            s += a * (omega_true * t).sin();
        }
        (c * c + s * s).sqrt()
    }

    #[test]
    fn shapers_cancel_at_the_tuned_frequency_and_differ_in_robustness() {
        let w = 0.8;
        for k in [ShaperKind::Zv, ShaperKind::Zvd] {
            assert!(residual(k, w, w) < 1e-12, "{k:?}");
        }
        assert!((residual(ShaperKind::Ei, w, w) - EI_TOLERANCE).abs() < 1e-12);
        // 10% frequency error: ZV leaves ~16%, ZVD ~2.5%, EI below 5%.
        let zv = residual(ShaperKind::Zv, w, 1.1 * w);
        let zvd = residual(ShaperKind::Zvd, w, 1.1 * w);
        let ei = residual(ShaperKind::Ei, w, 1.1 * w);
        assert!(zv > 0.14 && zv < 0.17, "{zv}");
        assert!(zvd < 0.03, "{zvd}");
        assert!(ei < EI_TOLERANCE, "{ei}");
    }

    #[test]
    fn damped_zv_cancels_a_damped_mode() {
        let (w, z) = (1.0, 0.1);
        let imp = impulses(ShaperKind::Zv, w, z);
        let wd = w * (1.0 - z * z).sqrt();
        let (mut c, mut s) = (0.0, 0.0);
        for (a, t) in imp.amplitudes.iter().zip(imp.times.iter()).take(2) {
            let e = (z * w * t).exp();
            c += a * e * (wd * t).cos();
            s += a * e * (wd * t).sin();
        }
        assert!((c * c + s * s).sqrt() < 1e-12);
    }

    #[test]
    fn shaped_step_reaches_the_demand_after_one_period() {
        let w = std::f64::consts::TAU / 8.0;
        let mut sh = Shaper::new(ShaperKind::Zvd, 10.0, 0.01);
        let mut out = [0.0; 3];
        for _ in 0..801 {
            out = sh.step([0.0, 0.0, 0.5], 0.01, w, 0.0);
        }
        assert!((out[2] - 0.5).abs() < 1e-12, "{out:?}");
        let mut sh = Shaper::new(ShaperKind::Zvd, 10.0, 0.01);
        let first = sh.step([0.0, 0.0, 0.5], 0.01, w, 0.0);
        assert!((first[2] - 0.125).abs() < 1e-12, "{first:?}");
    }

    /// A 40 m move shaped while the period grows from 7.6 s to 11.8 s (hoisting): the shaped
    /// motion ends at the raw end position and at rest.
    #[test]
    fn shaped_move_ends_in_place_while_the_period_changes() {
        for kind in [ShaperKind::Zv, ShaperKind::Zvd, ShaperKind::Ei] {
            let mut sh = Shaper::new(kind, 13.0, 0.01);
            let (mut x, mut v) = (0.0f64, 0.0f64);
            let mut out = [0.0; 3];
            for k in 0..6000 {
                let t = k as f64 * 0.01;
                let a = if t < 6.0 {
                    0.5
                } else if (13.33..19.33).contains(&t) {
                    -0.5
                } else {
                    0.0
                };
                let period = 7.6 + (11.8 - 7.6) * (t / 19.33).min(1.0);
                out = sh.step([x, v, a], 0.01, std::f64::consts::TAU / period, 0.0);
                x += v * 0.01 + 0.5 * a * 1e-4;
                v += a * 0.01;
            }
            assert!((out[0] - x).abs() < 1e-9, "{kind:?}: {} vs {x}", out[0]);
            assert!(
                out[1].abs() < 1e-9 && out[2].abs() < 1e-12,
                "{kind:?}: {out:?}"
            );
        }
    }
}
