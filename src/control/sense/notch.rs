//! A tracking notch filter for the sway observer's innovation: it removes the payload's
//! rotation mode from what the sensor tells the observer.
//!
//! A sway sensor on the headblock sees the rope angle, and that carries the payload's second
//! (rotation) mode of the two-rope suspension as well as the sway: the larger root of the
//! same (phi, theta) eigenproblem whose smaller root is Eq. 47 ([`crate::model::rotation_omega_sq`];
//! about 1.28 Hz at 50 t, 1.17 Hz at 80 t, 1.6 Hz at 20 t, almost independent of the rope
//! length). The controller's model has only the sway mode, so the rotation mode arrives as
//! innovation, the observer passes part of it into the observed sway rate, and the feedback
//! turns that into a 1.3 Hz command chatter (after raising 50 t from 35 to 15 m the trolley
//! kept moving at +-2 cm/s for 8 s).
//!
//! The notch filters the innovation y - phi_hat, not the reading: when the observer tracks
//! the sway the innovation is small at the sway frequency, so the notch's phase lag there
//! (about atan(w / (Q w_r)), 6 degrees at Q = 1 for w_r = 10 w) does not delay the observed
//! sway; it only enters the observer's error dynamics.
//!
//! Bilinear transform of H(s) = (s^2 + w_r^2) / (s^2 + (w_r / Q) s + w_r^2) with the centre
//! prewarped (the biquad of R. Bristow-Johnson's "Audio EQ cookbook", notch section),
//! coefficients recomputed when the centre or the step changes, direct form I.

/// The notch's state and its current coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Notch {
    /// [b0, b1, b2, a1, a2] normalised by a0; `None` before the first sample.
    coefficients: Option<[f64; 5]>,
    /// The centre [rad/s], the Q and the step [s] the coefficients are for.
    design: (f64, f64, f64),
    /// Last two inputs and outputs.
    x: [f64; 2],
    y: [f64; 2],
}

impl Notch {
    /// Forgets the history: the next sample starts it again (as a steady input).
    pub fn reset(&mut self) {
        self.coefficients = None;
    }

    /// Filters one sample `x` taken `dt` [s] after the last one, with the notch centred at
    /// `omega` [rad/s] and quality `q` (width omega / q). A centre at or above the Nyquist
    /// frequency, or unusable arguments, pass `x` through and restart the history.
    pub fn filter(&mut self, x: f64, omega: f64, q: f64, dt: f64) -> f64 {
        let w0 = omega * dt;
        let usable = x.is_finite()
            && w0.is_finite()
            && w0 > 0.0
            && w0 < 0.9 * std::f64::consts::PI
            && q.is_finite()
            && q > 0.0;
        if !usable {
            self.coefficients = None;
            return x;
        }
        let c = match self.coefficients {
            Some(c) if self.design == (omega, q, dt) => c,
            previous => {
                let alpha = w0.sin() / (2.0 * q);
                let cos = w0.cos();
                let a0 = 1.0 + alpha;
                let c = [
                    1.0 / a0,
                    -2.0 * cos / a0,
                    1.0 / a0,
                    -2.0 * cos / a0,
                    (1.0 - alpha) / a0,
                ];
                if previous.is_none() {
                    // A steady input is its own output (unit gain at DC).
                    self.x = [x; 2];
                    self.y = [x; 2];
                }
                self.design = (omega, q, dt);
                self.coefficients = Some(c);
                c
            }
        };
        let [b0, b1, b2, a1, a2] = c;
        let y = b0 * x + b1 * self.x[0] + b2 * self.x[1] - a1 * self.y[0] - a2 * self.y[1];
        if !y.is_finite() {
            self.coefficients = None;
            return x;
        }
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// Steady-state gain and phase of the notch for a sine at `w` [rad/s].
    fn response(w: f64, centre: f64, q: f64, dt: f64) -> (f64, f64) {
        let mut n = Notch::default();
        let (mut si, mut co, mut pi, mut pc) = (0.0, 0.0, 0.0, 0.0);
        let settle = (40.0 / (centre / q).min(w) / dt) as usize;
        let periods = (TAU / w / dt).round() as usize * 20;
        for k in 0..settle + periods {
            let t = k as f64 * dt;
            let y = n.filter((w * t).sin(), centre, q, dt);
            if k >= settle {
                si += y * (w * t).sin();
                co += y * (w * t).cos();
                pi += (w * t).sin().powi(2);
                pc += (w * t).cos().powi(2);
            }
        }
        let (a, b) = (si / pi, co / pc);
        ((a * a + b * b).sqrt(), b.atan2(a))
    }

    #[test]
    fn removes_the_rotation_mode_and_passes_the_sway() {
        // 50 t: rotation 8.03 rad/s, sway 0.82 rad/s at 15 m; controller at 100 Hz.
        let (centre, q, dt) = (8.03, 1.0, 0.01);
        let (g, _) = response(centre, centre, q, dt);
        assert!(g < 0.01, "gain at the centre {g}");
        // A notch 10 % off the mode (a load cell 20 % off moves it by about 6..10 %) still
        // takes about 80 % of it out (analog: 0.19 / 0.21 at 1.1 / 0.9).
        for r in [0.9, 1.1] {
            let (g, _) = response(r * centre, centre, q, dt);
            assert!(g < 0.22, "gain at {r} x centre {g}");
        }
        let (g, phase) = response(0.82, centre, q, dt);
        assert!((g - 1.0).abs() < 0.01, "gain at the sway {g}");
        // Analog phase -atan((w wr / Q) / (wr^2 - w^2)) = -5.9 degrees.
        let expected = -((0.82 * centre / q) / (centre * centre - 0.82 * 0.82)).atan();
        assert!(
            (phase - expected).abs() < 0.01,
            "phase {phase} expected {expected}"
        );
    }

    #[test]
    fn a_steady_input_passes_and_bad_arguments_pass_through() {
        let mut n = Notch::default();
        for _ in 0..100 {
            assert!((n.filter(0.02, 8.0, 1.0, 0.01) - 0.02).abs() < 1e-12);
        }
        // Above Nyquist, a NaN, a zero Q: the sample as it is.
        assert_eq!(n.filter(0.03, 400.0, 1.0, 0.01), 0.03);
        assert_eq!(n.filter(0.03, 8.0, 0.0, 0.01), 0.03);
        assert!(n.filter(f64::NAN, 8.0, 1.0, 0.01).is_nan());
        // And it restarts cleanly afterwards.
        assert!((n.filter(0.01, 8.0, 1.0, 0.01) - 0.01).abs() < 1e-12);
    }
}
