//! The single sway mode as a linear oscillator, the one model the observer, the reference
//! and the planner share:
//!
//! ```text
//! phi'' + w^2 phi = -b a        (a = trolley acceleration)
//! ```
//!
//! with w, the coupling b and the modal mass mu of Eq. 44's sway mode at the current
//! (stretched) rope length and the model mass: the mode is the record `model::SwayMode`
//! (from `model::sway_mode`); what is here is the oscillator's state and its step, which
//! only the controller runs. Stepping is exact for an acceleration held constant over the
//! step (a rotation about the particular solution -b a / w^2), so the step size never
//! changes the answer for a held command.
//!
//! While hoisting, w, b and mu change. The oscillator keeps the *modal momentum* mu phi'
//! continuous across such a change (phi' <- phi' mu_old / mu_new): lowering a payload slows
//! and enlarges its swing, raising it speeds it up, which is what the rope does to the
//! angular momentum of a pendulum whose length changes. Keeping phi' itself continuous
//! instead (the older observer form) was 25-40 % off in amplitude after hoisting 15 -> 35 m.

use crate::model::SwayMode;

/// Sway angle and rate of the single mode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Oscillator {
    /// Centre-line sway angle phi [rad].
    pub phi: f64,
    /// phi' [rad/s].
    pub rate: f64,
}

impl Oscillator {
    /// At rest, at angle 0.
    pub const REST: Oscillator = Oscillator {
        phi: 0.0,
        rate: 0.0,
    };

    /// Advances by `dt` [s] with the trolley acceleration `a` [m/s^2] held over the step
    /// (pass the step's mean acceleration when it varies). Exact.
    pub fn step(&mut self, mode: &SwayMode, a: f64, dt: f64) {
        let w = mode.omega;
        let particular = -mode.coupling * a / (w * w);
        let (s, c) = (w * dt).sin_cos();
        let d = self.phi - particular;
        let q = self.rate / w;
        self.phi = particular + d * c + q * s;
        self.rate = w * (q * c - d * s);
    }

    /// [`Oscillator::step`] with sin(w dt) and cos(w dt) supplied by the caller (`sin_wdt`,
    /// `cos_wdt`), for loops that step many times with the same mode and step: the same
    /// arithmetic, so the same result as `step` bit for bit.
    #[inline]
    pub fn step_rotated(&mut self, mode: &SwayMode, a: f64, sin_wdt: f64, cos_wdt: f64) {
        let w = mode.omega;
        let particular = -mode.coupling * a / (w * w);
        let (s, c) = (sin_wdt, cos_wdt);
        let d = self.phi - particular;
        let q = self.rate / w;
        self.phi = particular + d * c + q * s;
        self.rate = w * (q * c - d * s);
    }

    /// The mode changed from `from` to `to` (hoisting, or a new model mass): keep the modal
    /// momentum mu phi' continuous. The angle is continuous anyway.
    pub fn remode(&mut self, from: &SwayMode, to: &SwayMode) {
        if from.modal_mass > 0.0 && to.modal_mass > 0.0 {
            self.rate *= from.modal_mass / to.modal_mass;
        }
    }

    /// Sway amplitude sqrt(phi^2 + (phi'/w)^2) [rad] about the rest position of a trolley
    /// at constant speed.
    pub fn amplitude(&self, omega: f64) -> f64 {
        self.phi.hypot(self.rate / omega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODE: SwayMode = SwayMode::from_oscillator(0.63, 0.04, 3.1e7);

    #[test]
    fn step_is_exact_whatever_the_step_size() {
        // A held acceleration: 1 step of 2 s equals 2000 steps of 1 ms.
        let mut one = Oscillator {
            phi: 0.01,
            rate: -0.002,
        };
        let mut many = one;
        one.step(&MODE, 0.5, 2.0);
        for _ in 0..2000 {
            many.step(&MODE, 0.5, 1e-3);
        }
        assert!((one.phi - many.phi).abs() < 1e-12, "{one:?} {many:?}");
        assert!((one.rate - many.rate).abs() < 1e-12);
    }

    #[test]
    fn held_acceleration_swings_about_the_particular_solution() {
        // From rest, a constant a swings phi between 0 and -2 b a / w^2, period 2 pi / w.
        let mut o = Oscillator::REST;
        let a = 0.5;
        let peak = -2.0 * MODE.coupling * a / (MODE.omega * MODE.omega);
        o.step(&MODE, a, 0.5 * MODE.period);
        assert!((o.phi - peak).abs() < 1e-12, "{} vs {peak}", o.phi);
        o.step(&MODE, a, 0.5 * MODE.period);
        assert!(o.phi.abs() < 1e-12 && o.rate.abs() < 1e-12);
    }

    #[test]
    fn step_rotated_is_step_bit_for_bit() {
        let mut a = Oscillator {
            phi: 0.013,
            rate: -0.004,
        };
        let mut b = a;
        let (s, c) = (MODE.omega * 0.025).sin_cos();
        for k in 0..100 {
            let acc = 0.45 * (k as f64 * 0.1).sin();
            a.step(&MODE, acc, 0.025);
            b.step_rotated(&MODE, acc, s, c);
        }
        assert_eq!(a, b);
    }

    #[test]
    fn energy_is_kept_without_forcing_and_momentum_across_a_remode() {
        let mut o = Oscillator {
            phi: 0.02,
            rate: 0.0,
        };
        let e0 = o.amplitude(MODE.omega);
        for _ in 0..10_000 {
            o.step(&MODE, 0.0, 0.01);
        }
        assert!((o.amplitude(MODE.omega) - e0).abs() < 1e-12);
        let longer = SwayMode::from_oscillator(0.5, 0.03, 4.0e7);
        let before = o.rate * MODE.modal_mass;
        o.remode(&MODE, &longer);
        assert!((o.rate * longer.modal_mass - before).abs() < 1e-9 * before.abs().max(1.0));
    }
}
