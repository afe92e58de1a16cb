//! The sway observer of the two-degree-of-freedom controller: the single-mode model of
//! [`super::modal`] driven by the measured trolley motion, corrected by the sway sensor when
//! one is used.
//!
//! Per cycle: the mode of this cycle (w, b, mu at the current rope length and the model
//! mass) replaces the last one with the modal momentum kept (`Oscillator::remode`); the
//! oscillator is stepped exactly with the step's mean trolley acceleration
//! (v_now - v_last) / dt (equivalent to integrating with the velocity ramp, no derivative
//! filter needed); a sensor reading y then corrects it,
//!
//! ```text
//! phi  += L1 dt (y - phi),   L1 = 2 zeta_o w_o
//! phi' += L2 dt (y - phi),   L2 = w_o^2 - w^2,   w_o = bandwidth_ratio * w
//! ```
//!
//! (error dynamics s^2 + L1 s + w^2 + L2 = s^2 + 2 zeta_o w_o s + w_o^2; defaults w_o = 3 w,
//! zeta_o = 0.7). Sensorless it is an open-loop simulation of the sway the trolley motion
//! caused: exact for a payload that started at rest, blind to wind.

use super::estimator::ObserverGains;
use super::modal::{ModeParams, Oscillator};

/// Observer state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModalObserver {
    sway: Oscillator,
    mode: Option<ModeParams>,
    velocity: f64,
    acceleration: f64,
}

impl ModalObserver {
    /// Starts at angle `phi0` at rest relative to a trolley moving at `v`.
    pub fn start(&mut self, phi0: f64, v: f64, mode: ModeParams) {
        self.sway = Oscillator {
            phi: if phi0.is_finite() { phi0 } else { 0.0 },
            rate: 0.0,
        };
        self.mode = Some(mode);
        self.velocity = v;
        self.acceleration = 0.0;
    }

    /// Whether [`ModalObserver::start`] ran since the last reset.
    pub fn is_started(&self) -> bool {
        self.mode.is_some()
    }

    /// Forgets everything.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Sway angle and rate.
    pub fn sway(&self) -> Oscillator {
        self.sway
    }

    /// The trolley acceleration over the last step [m/s^2] (from the measured velocity).
    pub fn trolley_acceleration(&self) -> f64 {
        self.acceleration
    }

    /// Advances by `dt` [s] to the measured trolley velocity `v` with this cycle's mode and an
    /// optional sensor reading [rad].
    pub fn update(
        &mut self,
        v: f64,
        mode: ModeParams,
        dt: f64,
        measurement: Option<f64>,
        gains: ObserverGains,
    ) {
        if let Some(old) = self.mode {
            if old != mode {
                self.sway.remode(&old, &mode);
            }
        }
        self.mode = Some(mode);
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let a = (v - self.velocity) / dt;
        self.acceleration = if a.is_finite() { a } else { 0.0 };
        self.velocity = v;
        self.sway.step(&mode, self.acceleration, dt);
        if let Some(y) = measurement {
            let w = mode.omega;
            let wo = gains.bandwidth_ratio * w;
            let l1 = (2.0 * gains.damping * wo * dt).min(0.5);
            let l2 = ((wo * wo - w * w) * dt).max(0.0);
            let e = y - self.sway.phi;
            self.sway.phi += l1 * e;
            self.sway.rate += l2 * e;
        }
        if !(self.sway.phi.is_finite() && self.sway.rate.is_finite()) {
            self.sway = Oscillator::REST;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODE: ModeParams = ModeParams {
        omega: 0.63,
        coupling: 0.04,
        modal_mass: 3.1e7,
    };

    #[test]
    fn sensorless_matches_the_model_driven_by_the_same_motion() {
        let gains = ObserverGains {
            bandwidth_ratio: 3.0,
            damping: 0.7,
        };
        let mut obs = ModalObserver::default();
        obs.start(0.0, 0.0, MODE);
        let mut truth = Oscillator::REST;
        let mut v = 0.0;
        for k in 0..2000 {
            let a = if k < 600 { 0.5 } else { 0.0 };
            truth.step(&MODE, a, 0.01);
            v += a * 0.01;
            obs.update(v, MODE, 0.01, None, gains);
        }
        assert!((obs.sway().phi - truth.phi).abs() < 1e-9);
    }

    #[test]
    fn sensor_pulls_a_wrong_start_onto_the_swing() {
        let gains = ObserverGains {
            bandwidth_ratio: 3.0,
            damping: 0.7,
        };
        let mut obs = ModalObserver::default();
        obs.start(0.0, 0.0, MODE);
        let mut truth = Oscillator {
            phi: 0.05,
            rate: 0.0,
        };
        for _ in 0..1500 {
            truth.step(&MODE, 0.0, 0.01);
            obs.update(0.0, MODE, 0.01, Some(truth.phi), gains);
        }
        assert!(
            (obs.sway().phi - truth.phi).abs() < 1e-4,
            "{:?} {truth:?}",
            obs.sway()
        );
        assert!((obs.sway().rate - truth.rate).abs() < 1e-4);
    }
}
