//! Measurement models: the sway sensor (noise, latency, sample-and-hold, absence) and the
//! load cell (gain error, noise). Noise comes from a seeded generator so that a scenario
//! file reproduces a run bit for bit.

use std::collections::VecDeque;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

/// Seeded source of standard normal numbers (Box-Muller on a portable generator).
#[derive(Debug, Clone)]
pub struct Gaussian {
    rng: Xoshiro256PlusPlus,
    spare: Option<f64>,
}

impl Gaussian {
    pub fn new(seed: u64) -> Self {
        Self {
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            spare: None,
        }
    }

    /// One N(0, 1) sample.
    pub fn sample(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // u1 in (0, 1]: ln(u1) is finite.
        let u1: f64 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// A sway-angle sensor with white noise, a transport delay and sample-and-hold.
#[derive(Debug, Clone)]
pub struct SwaySensor {
    present: bool,
    noise: f64,
    latency: f64,
    sample_period: f64,
    next_sample: f64,
    /// Samples (time taken, value) not yet older than the latency, plus the one in output.
    queue: VecDeque<(f64, f64)>,
    output: Option<f64>,
    gauss: Gaussian,
}

impl SwaySensor {
    /// A sensor that has been watching `initial_angle` for ever (no start-up gap).
    pub fn new(
        present: bool,
        noise: f64,
        latency: f64,
        sample_period: f64,
        seed: u64,
        initial_angle: f64,
    ) -> Self {
        let mut queue = VecDeque::new();
        queue.push_back((-latency, initial_angle));
        Self {
            present,
            noise,
            latency,
            sample_period,
            next_sample: 0.0,
            queue,
            output: present.then_some(initial_angle),
            gauss: Gaussian::new(seed),
        }
    }

    /// Feeds the true angle at time `t` (called once per physics step).
    pub fn observe(&mut self, t: f64, true_angle: f64) {
        if !self.present {
            return;
        }
        // Small tolerance so that a 20 ms period on a 1 ms grid samples every 20th step.
        if t + 1e-9 >= self.next_sample {
            let v = true_angle + self.noise * self.gauss.sample();
            self.queue.push_back((t, v));
            self.next_sample = if self.sample_period > 0.0 {
                self.next_sample.max(t - self.sample_period) + self.sample_period
            } else {
                t
            };
        }
        // Output the newest sample that is at least `latency` old.
        let due = t - self.latency + 1e-9;
        while let Some(&(ts, v)) = self.queue.front() {
            if ts <= due {
                self.output = Some(v);
                self.queue.pop_front();
            } else {
                break;
            }
        }
    }

    /// The reading now: `None` when no sensor is fitted.
    pub fn reading(&self) -> Option<f64> {
        if self.present {
            self.output
        } else {
            None
        }
    }
}

/// How long a pick-up or a set-down takes to reach the load cell [s]: the ropes take the
/// load up (or give it to the ground) through their stretch while the hoist creeps, and
/// the PLC filters the load cell. The plant's true mass steps when the step's event
/// begins (the container is locked on or released); the weighed mass follows it at
/// `|change| / LOAD_TRANSFER_TIME`, as a real crane's does: a mass that jumps within one
/// read while the load hangs is a broken load cell (`daemon::consistency`).
pub const LOAD_TRANSFER_TIME: f64 = 1.0;

/// A load cell with a calibration (gain) error and noise.
#[derive(Debug, Clone)]
pub struct LoadCell {
    gain: f64,
    noise: f64,
    reading: f64,
    gauss: Gaussian,
    /// The mass the ropes carry as weighed, moving toward the true mass [kg].
    weighed: f64,
    /// The true mass of the change in progress and the transfer rate [kg/s].
    target: f64,
    rate: f64,
}

impl LoadCell {
    pub fn new(gain_error_percent: f64, noise: f64, seed: u64, initial_mass: f64) -> Self {
        let gain = 1.0 + gain_error_percent / 100.0;
        Self {
            gain,
            noise,
            reading: initial_mass * gain,
            gauss: Gaussian::new(seed),
            weighed: initial_mass,
            target: initial_mass,
            rate: 0.0,
        }
    }

    /// Weighs `true_mass` after a physics step of `h` seconds (called once per step): a
    /// change of the true mass reaches the reading over [`LOAD_TRANSFER_TIME`].
    pub fn observe(&mut self, true_mass: f64, h: f64) {
        if true_mass.to_bits() != self.target.to_bits() {
            self.target = true_mass;
            self.rate = (true_mass - self.weighed).abs() / LOAD_TRANSFER_TIME;
        }
        let step = if h.is_finite() && h > 0.0 {
            self.rate * h
        } else {
            0.0
        };
        self.weighed += (self.target - self.weighed).clamp(-step, step);
        self.reading = self.weighed * self.gain + self.noise * self.gauss.sample();
    }

    /// Power-on with `mass` already on the ropes: the weighed mass is that mass, no
    /// transfer in progress (the first step's mass is not a pick-up).
    pub fn settle(&mut self, mass: f64) {
        self.weighed = mass;
        self.target = mass;
        self.rate = 0.0;
        self.reading = mass * self.gain;
    }

    /// The reading now [kg].
    pub fn reading(&self) -> f64 {
        self.reading
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_is_seeded_and_standard() {
        let mut a = Gaussian::new(7);
        let mut b = Gaussian::new(7);
        let mut c = Gaussian::new(8);
        let xs: Vec<f64> = (0..20_000).map(|_| a.sample()).collect();
        let ys: Vec<f64> = (0..20_000).map(|_| b.sample()).collect();
        let zs: Vec<f64> = (0..20_000).map(|_| c.sample()).collect();
        assert_eq!(xs, ys);
        assert_ne!(xs, zs);
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.03, "var {var}");
    }

    #[test]
    fn sensor_delays_by_its_latency() {
        // A ramp angle(t) = t observed every 1 ms with 50 ms latency reads t - 0.05.
        let mut s = SwaySensor::new(true, 0.0, 0.05, 0.0, 1, 0.0);
        for k in 0..=1000 {
            let t = k as f64 * 1e-3;
            s.observe(t, t);
        }
        let r = s.reading().unwrap();
        assert!((r - 0.95).abs() < 1e-9, "{r}");
    }

    #[test]
    fn sample_and_hold_and_absence() {
        let mut s = SwaySensor::new(true, 0.0, 0.0, 0.02, 1, 0.0);
        let mut readings = Vec::new();
        for k in 0..=100 {
            let t = k as f64 * 1e-3;
            s.observe(t, t);
            readings.push(s.reading().unwrap());
        }
        // Held for 20 ms at a time: reading at 0.035 s is the sample from 0.02 s.
        assert!((readings[35] - 0.02).abs() < 1e-9, "{}", readings[35]);
        assert!((readings[40] - 0.04).abs() < 1e-9, "{}", readings[40]);
        let mut none = SwaySensor::new(false, 0.0, 0.0, 0.0, 1, 0.0);
        none.observe(0.0, 0.1);
        assert_eq!(none.reading(), None);
    }

    #[test]
    fn sensor_noise_is_reproducible_and_sized() {
        let run = |seed| {
            let mut s = SwaySensor::new(true, 0.002, 0.0, 0.0, seed, 0.0);
            (0..5000)
                .map(|k| {
                    s.observe(k as f64 * 1e-3, 0.0);
                    s.reading().unwrap()
                })
                .collect::<Vec<_>>()
        };
        let a = run(3);
        assert_eq!(a, run(3));
        assert_ne!(a, run(4));
        let rms = (a.iter().map(|x| x * x).sum::<f64>() / a.len() as f64).sqrt();
        assert!((rms - 0.002).abs() < 0.0002, "{rms}");
    }

    #[test]
    fn load_cell_gain_error() {
        let mut c = LoadCell::new(20.0, 0.0, 1, 80e3);
        c.observe(80e3, 0.001);
        assert!((c.reading() - 96e3).abs() < 1e-6);
    }

    #[test]
    fn a_pick_up_reaches_the_load_cell_over_the_transfer_time() {
        let mut c = LoadCell::new(0.0, 0.0, 1, 10e3);
        let mut readings = Vec::new();
        for _ in 0..1500 {
            c.observe(40e3, 0.001);
            readings.push(c.reading());
        }
        // 30 t/s: half way after 0.5 s, all of it after 1 s, never faster
        assert!((readings[499] - 25e3).abs() < 1.0, "{}", readings[499]);
        assert!((readings[1499] - 40e3).abs() < 1e-6);
        let fastest = readings
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        assert!(fastest <= 30.0 + 1e-6, "{fastest} kg per ms");
    }
}
