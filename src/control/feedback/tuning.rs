//! Root analysis of the SSC loop with ideal tracking: phi'' + w^2 phi + kc phi''(t - tau) = 0,
//! characteristic equation s^2 (1 + kc e^(-s tau)) + w^2 = 0.
//!
//! Scaling s = w sigma and tau = c T (T = 2 pi / w) removes w: the roots in units of w depend
//! only on (kc, c):
//!
//! ```text
//! f(sigma) = sigma^2 (1 + kc e^(-theta sigma)) + 1 = 0,   theta = 2 pi c.
//! ```
//!
//! That is why a delay recomputed every cycle as a fixed fraction of the current period gives
//! the same relative damping at every cable length and mass.
//!
//! Two families of roots:
//! - the pendulum (dominant) root, continued from sigma = i at kc = 0 by Newton steps in kc;
//!   for small kc, sigma ~ i - (kc/2) (sin theta + i cos theta), damping (kc/2) sin(theta);
//! - the neutral chain, from 1 + kc e^(-theta sigma) ~ 0: sigma_n ~ (ln kc + i (2n + 1) pi) /
//!   theta, real parts tending to ln(kc) / theta < 0 for 0 < kc < 1 (why |kc| < 1 is needed).
//!
//! [`count_roots`] (argument principle) checks that no root was missed.

use nalgebra::Complex;

type C = Complex<f64>;

/// f(sigma) and f'(sigma).
fn f_and_df(kc: f64, theta: f64, s: C) -> (C, C) {
    let e = (-s * theta).exp() * kc;
    let f = s * s * (e + 1.0) + 1.0;
    let df = s * 2.0 * (e + 1.0) - s * s * e * theta;
    (f, df)
}

/// Newton from `start`; `None` if it does not converge.
fn newton(kc: f64, theta: f64, start: C) -> Option<C> {
    let mut s = start;
    for _ in 0..60 {
        let (f, df) = f_and_df(kc, theta, s);
        if df.norm().is_nan() || df.norm() == 0.0 {
            return None;
        }
        let step = f / df;
        s -= step;
        if !(s.re.is_finite() && s.im.is_finite()) {
            return None;
        }
        if step.norm() < 1e-13 * (1.0 + s.norm()) {
            return Some(s);
        }
    }
    None
}

/// The pendulum root (upper half plane) of the normalised equation for gain `kc` and delay
/// fraction `c`, in units of the open-loop frequency w. `None` if the continuation fails.
pub fn dominant_root(kc: f64, c: f64) -> Option<C> {
    let theta = std::f64::consts::TAU * c;
    let mut s = C::new(0.0, 1.0);
    let steps = 200;
    for i in 1..=steps {
        let k = kc * f64::from(i) / f64::from(steps);
        // first-order predictor from the small-kc formula's direction is unnecessary: the
        // root moves little per step, so the previous root is a good start.
        s = newton(k, theta, s)?;
    }
    Some(s)
}

/// Roots of the neutral chain with imaginary part up to about `n_max` chain periods.
pub fn chain_roots(kc: f64, c: f64, n_max: usize) -> impl Iterator<Item = C> {
    let theta = std::f64::consts::TAU * c;
    let lnk = kc.ln();
    (0..n_max).filter_map(move |n| {
        let start = C::new(
            lnk / theta,
            (2.0 * n as f64 + 1.0) * std::f64::consts::PI / theta,
        );
        newton(kc, theta, start)
    })
}

/// The root analysis at one (kc, c).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootSummary {
    /// The pendulum root, sigma = s / w.
    pub dominant: C,
    /// Damping ratio of the pendulum root, -Re / |sigma|.
    pub damping: f64,
    /// Largest real part over the pendulum root and the neutral chain (units of w).
    pub abscissa: f64,
    /// Asymptotic real part of the neutral chain, ln(kc) / theta (units of w).
    pub chain_limit: f64,
}

impl RootSummary {
    /// Whether every root found lies in the open left half plane.
    pub fn stable(&self) -> bool {
        self.abscissa < 0.0
    }
}

/// Root summary for gain `kc` in (0, 1) and delay fraction `c` in (0, 1).
pub fn analyse(kc: f64, c: f64) -> Option<RootSummary> {
    let d = dominant_root(kc, c)?;
    let theta = std::f64::consts::TAU * c;
    let chain_limit = kc.ln() / theta;
    let chain_max = chain_roots(kc, c, 40)
        .map(|s| s.re)
        .fold(f64::NEG_INFINITY, f64::max);
    Some(RootSummary {
        dominant: d,
        damping: -d.re / d.norm(),
        abscissa: d.re.max(chain_max).max(chain_limit),
        chain_limit,
    })
}

/// Number of roots of the normalised equation inside the rectangle
/// [re_min, re_max] x [im_min, im_max] (argument principle: winding of f around 0).
pub fn count_roots(
    kc: f64,
    c: f64,
    re: (f64, f64),
    im: (f64, f64),
    samples_per_side: usize,
) -> i64 {
    let theta = std::f64::consts::TAU * c;
    let corners = [
        C::new(re.0, im.0),
        C::new(re.1, im.0),
        C::new(re.1, im.1),
        C::new(re.0, im.1),
    ];
    let mut total = 0.0;
    let mut prev = f_and_df(kc, theta, corners[0]).0.arg();
    for side in 0..4 {
        let a = corners[side];
        let b = corners[(side + 1) % 4];
        for i in 1..=samples_per_side {
            let p = a + (b - a) * (i as f64 / samples_per_side as f64);
            let arg = f_and_df(kc, theta, p).0.arg();
            let mut d = arg - prev;
            while d > std::f64::consts::PI {
                d -= std::f64::consts::TAU;
            }
            while d < -std::f64::consts::PI {
                d += std::f64::consts::TAU;
            }
            total += d;
            prev = arg;
        }
    }
    (total / std::f64::consts::TAU).round() as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_gain_matches_the_perturbation_formula() {
        for c in [0.1, 0.25, 0.4] {
            let kc = 0.02;
            let r = analyse(kc, c).unwrap();
            let approx = 0.5 * kc * (std::f64::consts::TAU * c).sin();
            assert!(
                (r.damping - approx).abs() < 0.05 * approx,
                "c {c}: {} vs {approx}",
                r.damping
            );
        }
    }

    #[test]
    fn roots_satisfy_the_equation() {
        let d = dominant_root(0.4, 0.25).unwrap();
        let (f, _) = f_and_df(0.4, std::f64::consts::FRAC_PI_2, d);
        assert!(f.norm() < 1e-10);
        for s in chain_roots(0.4, 0.25, 5) {
            let (f, _) = f_and_df(0.4, std::f64::consts::FRAC_PI_2, s);
            assert!(f.norm() < 1e-8 * (1.0 + s.norm_sqr()), "{s}");
        }
    }

    #[test]
    fn no_root_is_missed_right_of_the_reported_abscissa() {
        for (kc, c) in [(0.4, 0.25), (0.7, 0.2), (0.2, 0.45)] {
            let r = analyse(kc, c).unwrap();
            let n = count_roots(kc, c, (r.abscissa + 1e-3, 5.0), (-60.0, 60.0), 20_000);
            assert_eq!(n, 0, "kc {kc} c {c}: {r:?}");
            // ... and the box just left of it does contain the rightmost root(s).
            let n = count_roots(kc, c, (r.abscissa - 0.05, 5.0), (-60.0, 60.0), 20_000);
            assert!(n >= 1, "kc {kc} c {c}");
        }
    }

    #[test]
    fn delay_beyond_half_a_period_destabilises() {
        let r = analyse(0.3, 0.6).unwrap();
        assert!(!r.stable(), "{r:?}");
        let r = analyse(0.3, 0.25).unwrap();
        assert!(r.stable() && r.damping > 0.1, "{r:?}");
    }
}
