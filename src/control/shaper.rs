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

use super::delay_line::DelayLine;
use super::settings::ShaperKind;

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
    history: DelayLine<1>,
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
            history: DelayLine::new(len, h, [0.0]),
            unit: impulses(kind, 1.0, 0.0),
            unit_zeta: 0.0,
        }
    }

    /// Fills the history with `demand` (a shaper that has seen `demand` forever).
    pub fn fill(&mut self, demand: f64) {
        self.history.fill([demand]);
    }

    /// Pushes the raw demand for this cycle and returns the shaped demand.
    pub fn step(&mut self, demand: f64, dt: f64, omega: f64, zeta: f64) -> f64 {
        if self.kind == ShaperKind::None {
            return demand;
        }
        self.history.push([demand], dt);
        // Amplitudes depend on zeta only and times scale with 1 / omega: recompute the
        // unit-frequency impulses only when zeta changes (normally never).
        if zeta != self.unit_zeta {
            self.unit = impulses(self.kind, 1.0, zeta);
            self.unit_zeta = zeta;
        }
        let imp = self.unit;
        let inv = 1.0 / omega;
        imp.amplitudes
            .iter()
            .zip(imp.times.iter().map(|t| t * inv))
            .take(imp.count)
            .map(|(a, t)| a * self.history.read(t)[0])
            .sum()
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
        let mut out = 0.0;
        for _ in 0..801 {
            out = sh.step(0.5, 0.01, w, 0.0);
        }
        assert!((out - 0.5).abs() < 1e-12, "{out}");
        let mut sh = Shaper::new(ShaperKind::Zvd, 10.0, 0.01);
        let first = sh.step(0.5, 0.01, w, 0.0);
        assert!((first - 0.125).abs() < 1e-12, "{first}");
    }
}
