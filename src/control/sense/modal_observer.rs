//! The sway observer of the two-degree-of-freedom controller: the single-mode model of
//! [`crate::control::modal`] driven by the measured trolley motion, corrected by the sway sensor when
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
//! zeta_o = 0.7). A reading that is tau old (`controller.observer.sensor_delay`: the
//! sensor's latency and half its sample period) is compared with the model's angle then,
//! phi - tau phi', not with the angle now: a fast swing otherwise shows the lag as a sway
//! error that the feedback acts on. Sensorless it is an open-loop simulation of the sway the trolley motion
//! caused: exact for a payload that started at rest, blind to wind.
//!
//! With a rotation notch (`controller.observer.rotation_notch_q` > 0) the innovation y - phi
//! passes [`Notch`] at the payload-rotation frequency first: the sensor sees that mode, the
//! single-mode model does not (see [`super::notch`]).

use super::estimator::ObserverGains;
use super::notch::Notch;
use crate::control::modal::Oscillator;
use crate::model::SwayMode;

/// Where the observer's innovation notch sits: the payload-rotation frequency [rad/s] and
/// the notch's quality.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationNotch {
    pub omega: f64,
    pub q: f64,
}

/// Observer state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModalObserver {
    sway: Oscillator,
    mode: Option<SwayMode>,
    velocity: f64,
    acceleration: f64,
    notch: Notch,
}

impl ModalObserver {
    /// Starts at angle `phi0` at rest relative to a trolley moving at `v`.
    pub fn start(&mut self, phi0: f64, v: f64, mode: SwayMode) {
        self.sway = Oscillator {
            phi: if phi0.is_finite() { phi0 } else { 0.0 },
            rate: 0.0,
        };
        self.mode = Some(mode);
        self.velocity = v;
        self.acceleration = 0.0;
        self.notch.reset();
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
    /// optional sensor reading [rad], taken `sensor_delay` [s] before it arrives; `notch`
    /// filters the reading's innovation.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        v: f64,
        mode: SwayMode,
        dt: f64,
        measurement: Option<f64>,
        sensor_delay: f64,
        gains: ObserverGains,
        notch: Option<RotationNotch>,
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
            // The reading is `sensor_delay` old: it is compared with the model's angle
            // then (to first order in the delay).
            let e = y - (self.sway.phi - sensor_delay * self.sway.rate);
            let e = match notch {
                Some(n) => self.notch.filter(e, n.omega, n.q, dt),
                None => e,
            };
            self.sway.phi += l1 * e;
            self.sway.rate += l2 * e;
        }
        if notch.is_none() {
            self.notch.reset();
        }
        // A cycle without a reading (a coast, a dropped sample) keeps the notch's history:
        // restarting it would put a step into the next innovations.
        if !(self.sway.phi.is_finite() && self.sway.rate.is_finite()) {
            self.sway = Oscillator::REST;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODE: SwayMode = SwayMode::from_oscillator(0.63, 0.04, 3.1e7);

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
            obs.update(v, MODE, 0.01, None, 0.0, gains, None);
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
            obs.update(0.0, MODE, 0.01, Some(truth.phi), 0.0, gains, None);
        }
        assert!(
            (obs.sway().phi - truth.phi).abs() < 1e-4,
            "{:?} {truth:?}",
            obs.sway()
        );
        assert!((obs.sway().rate - truth.rate).abs() < 1e-4);
    }

    #[test]
    fn a_delayed_reading_is_compared_with_the_model_then() {
        // The reading is the swing 30 ms ago (a sensor's latency). Compared with the angle
        // now, the observer drags its estimate back by the lag, which the feedback would
        // take for sway; compared with phi - tau phi', it tracks the swing now.
        let gains = ObserverGains {
            bandwidth_ratio: 2.0,
            damping: 0.7,
        };
        let (dt, lag_steps) = (0.01, 3);
        let run = |delay: f64| {
            let mut obs = ModalObserver::default();
            let mut truth = Oscillator {
                phi: 0.05,
                rate: 0.0,
            };
            obs.start(truth.phi, 0.0, MODE);
            let mut past = std::collections::VecDeque::from(vec![truth.phi; lag_steps]);
            let mut worst: f64 = 0.0;
            for k in 0..3000 {
                truth.step(&MODE, 0.0, dt);
                past.push_back(truth.phi);
                let y = past.pop_front().unwrap();
                obs.update(0.0, MODE, dt, Some(y), delay, gains, None);
                if k >= 2000 {
                    worst = worst.max((obs.sway().phi - truth.phi).abs());
                }
            }
            worst
        };
        let (plain, compensated) = (run(0.0), run(0.03));
        // 0.05 rad at 0.63 rad/s, 30 ms old: about 1 mrad behind at the fastest.
        assert!(plain >= 5e-4, "{plain}");
        assert!(compensated <= 0.1 * plain, "{compensated} vs {plain}");
    }

    #[test]
    fn the_rotation_notch_keeps_the_second_mode_out_of_the_observed_rate() {
        // A reading = the sway + 3 mrad of the rotation mode at 8.03 rad/s (50 t): the rate
        // the feedback acts on carries the second mode without the notch, hardly with it,
        // and the sway itself is tracked either way.
        let gains = ObserverGains {
            bandwidth_ratio: 2.0,
            damping: 0.7,
        };
        let notch = RotationNotch {
            omega: 8.03,
            q: 1.0,
        };
        let run = |notch: Option<RotationNotch>| {
            let mut obs = ModalObserver::default();
            obs.start(0.0, 0.0, MODE);
            let mut truth = Oscillator {
                phi: 0.05,
                rate: 0.0,
            };
            let (mut worst_rate, mut worst_phi) = (0.0_f64, 0.0_f64);
            for k in 0..6000 {
                truth.step(&MODE, 0.0, 0.01);
                let y = truth.phi + 0.003 * (8.03 * k as f64 * 0.01).sin();
                obs.update(0.0, MODE, 0.01, Some(y), 0.0, gains, notch);
                if k >= 3000 {
                    worst_rate = worst_rate.max((obs.sway().rate - truth.rate).abs());
                    worst_phi = worst_phi.max((obs.sway().phi - truth.phi).abs());
                }
            }
            (worst_rate, worst_phi)
        };
        let (rate_plain, phi_plain) = run(None);
        let (rate_notched, phi_notched) = run(Some(notch));
        // A notch 10 % off the mode (the model mass wrong).
        let (rate_off, phi_off) = run(Some(RotationNotch {
            omega: 0.9 * 8.03,
            q: 1.0,
        }));
        eprintln!(
            "rate error {rate_plain:.2e} -> {rate_notched:.2e} ({rate_off:.2e} 10 % off), \
             angle error {phi_plain:.2e} -> {phi_notched:.2e} ({phi_off:.2e})"
        );
        // Without it about a fifth of the 3 mrad comes through into the observed angle.
        assert!(
            phi_plain > 4e-4 && rate_plain > 3e-4,
            "{phi_plain} {rate_plain}"
        );
        assert!(phi_notched < 1e-6 && rate_notched < 1e-6);
        assert!(phi_off < 0.3 * phi_plain && rate_off < 0.3 * rate_plain);
    }
}
