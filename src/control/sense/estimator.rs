//! The sway observer: a model-based estimate of the centre-line sway angle phi and its rate,
//! corrected by the sway sensor when one is used.
//!
//! Model (single sway mode, see `model::sway_mode`):
//!
//! ```text
//! phi'' + w^2 phi = -b a_trolley
//! ```
//!
//! Written with z = phi' + b v_trolley it needs the measured trolley VELOCITY, not an
//! acceleration (no differentiation of a noisy signal):
//!
//! ```text
//! phi' = z - b v,    z' = -w^2 phi
//! ```
//!
//! For a velocity varying linearly over the step the mean velocity makes this a pure rotation
//! in (phi, (z - b v_mean) / w), integrated exactly. When b changes (hoisting, mass), z is
//! shifted by Delta b * v so that phi' stays continuous.
//!
//! Sensorless (no measurement) this is an open-loop simulation of the sway driven by the
//! measured trolley motion: exact for a payload that starts at rest, with errors from the
//! frequency model (Eq. 47 vs the true sway: about 1%), the coupling b, the unmodelled
//! payload-rotation mode, sway that the trolley did not cause (wind, a swinging pick-up) and
//! sway present at start-up or after a fault. With a measurement y the estimate is corrected,
//! phi += L1 dt (y - phi), z += L2 dt (y - phi), with error dynamics
//! s^2 + L1 s + (w^2 + L2) = s^2 + 2 zeta_o w_o s + w_o^2. Switching sensor <-> estimate
//! just turns the correction on or off: the state is continuous, so the command does not kick.

/// Observer state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SwayObserver {
    phi: f64,
    /// z = phi' + b v.
    z: f64,
    /// Coupling used for z.
    b: f64,
    /// Trolley velocity at the last update [m/s].
    v: f64,
    initialised: bool,
}

/// Observer correction gains as functions of the sway frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverGains {
    /// w_o / w.
    pub bandwidth_ratio: f64,
    /// zeta_o.
    pub damping: f64,
}

impl SwayObserver {
    /// Starts from a payload at rest below the trolley (phi = phi' = 0) moving at `v`, or at
    /// `phi0` if a measurement is available.
    pub fn start(&mut self, phi0: f64, v: f64, b: f64) {
        self.phi = phi0;
        self.z = b * v;
        self.b = b;
        self.v = v;
        self.initialised = true;
    }

    /// Whether [`SwayObserver::start`] has been called since the last reset.
    pub fn is_started(&self) -> bool {
        self.initialised
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Estimated sway angle [rad].
    pub fn angle(&self) -> f64 {
        self.phi
    }

    /// Estimated sway rate [rad/s].
    pub fn rate(&self) -> f64 {
        self.z - self.b * self.v
    }

    /// Advances by `dt` with the trolley velocity going from the last value to `v`, the sway
    /// frequency `omega` and coupling `b` of this cycle, and an optional sensor reading.
    pub fn update(
        &mut self,
        v: f64,
        omega: f64,
        b: f64,
        dt: f64,
        measurement: Option<f64>,
        gains: ObserverGains,
    ) {
        // Keep phi' continuous across a change of b.
        self.z += (b - self.b) * self.v;
        self.b = b;
        let v_mean = 0.5 * (self.v + v);
        let (s, c) = (omega * dt).sin_cos();
        let q = (self.z - b * v_mean) / omega;
        let phi = self.phi * c + q * s;
        let q1 = -self.phi * s + q * c;
        self.phi = phi;
        self.z = q1 * omega + b * v_mean;
        self.v = v;
        if let Some(y) = measurement {
            let wo = gains.bandwidth_ratio * omega;
            let l1 = (2.0 * gains.damping * wo * dt).min(0.5);
            let l2 = ((wo * wo - omega * omega) * dt).max(0.0);
            let e = y - self.phi;
            self.phi += l1 * e;
            // l2 carries 1/s: z is a rate.
            self.z += l2 * e;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::sway_mode;
    use crate::model::{CraneParams, FrequencyModel, Hoist, NonlinearModel, Trolley};

    const GAINS: ObserverGains = ObserverGains {
        bandwidth_ratio: 3.0,
        damping: 0.7,
    };

    /// Runs the nonlinear model through an accelerate-cruise-brake move (0.5 m/s^2, 3 m/s,
    /// stop at 18 s) and returns the largest |phi_true - phi_est| up to `until` [s] and the
    /// largest |phi_true|.
    fn move_error(lo: f64, m: f64, sensor: bool, until: f64) -> (f64, f64) {
        let p = CraneParams::default();
        let plant = NonlinearModel::new(p, m).unwrap();
        let mut s = plant.equilibrium(0.0, lo);
        // The published Eq. 47 (at lo): the drift bounds below are about its frequency error.
        let mode = sway_mode(&p, FrequencyModel::ElasticUnstretched, lo, m);
        let mut obs = SwayObserver::default();
        obs.start(0.0, 0.0, mode.coupling);
        let mut tr = Trolley::at_rest(0.0);
        let (mut worst, mut peak) = (0.0f64, 0.0f64);
        for k in 0..4000 {
            let t = k as f64 * 0.01;
            let a = if t < 6.0 {
                0.5
            } else if t < 12.0 {
                0.0
            } else if t < 18.0 {
                -0.5
            } else {
                0.0
            };
            tr.acceleration = a;
            for _ in 0..10 {
                plant.step(&mut s, tr, Hoist::fixed(lo), 1e-3);
                tr = tr.advanced(1e-3);
            }
            let truth = plant.sway_angle(&s, tr.position);
            obs.update(
                tr.velocity,
                mode.omega,
                mode.coupling,
                0.01,
                sensor.then_some(truth),
                GAINS,
            );
            if t <= until {
                worst = worst.max((truth - obs.angle()).abs());
            }
            peak = peak.max(truth.abs());
        }
        (worst, peak)
    }

    #[test]
    fn sensorless_estimate_follows_the_nonlinear_model() {
        // During the move the estimate is within 10% of the peak sway. After it, the error
        // grows by the phase drift of the Eq. 47 frequency error (about 1.7% at 15 m / 80 t,
        // mostly the static cable stretch m g / 2k that the linear model leaves out).
        for (lo, m) in [(15.0, 80e3), (35.0, 20e3), (25.0, 50e3)] {
            let (err, peak) = move_error(lo, m, false, 18.0);
            assert!(peak > 0.05, "the move must sway: {peak}");
            assert!(
                err < 0.1 * peak,
                "lo {lo} m {m}: error {err} of peak {peak}"
            );
        }
        let (err, peak) = move_error(15.0, 80e3, false, 40.0);
        assert!(
            err > 0.15 * peak && err < 0.4 * peak,
            "drift after the move: {err} / {peak}"
        );
    }

    #[test]
    fn with_a_sensor_the_estimate_locks_on() {
        let (err, peak) = move_error(25.0, 50e3, true, 40.0);
        assert!(err < 0.02 * peak, "error {err} of peak {peak}");
    }

    #[test]
    fn free_swing_is_a_rotation() {
        let mut o = SwayObserver::default();
        o.start(0.1, 0.0, 0.04);
        let w = 0.6;
        for _ in 0..1000 {
            o.update(0.0, w, 0.04, 0.01, None, GAINS);
        }
        let expected = 0.1 * (w * 10.0f64).cos();
        assert!((o.angle() - expected).abs() < 1e-9);
    }
}
