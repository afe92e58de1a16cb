//! The period and damping of a free sway, measured from sampled angles.
//!
//! Method: remove the linear trend (a sensor bias or a slow drift would shift every zero
//! crossing), smooth with a centred moving average over a twentieth of the expected period
//! (symmetric, so it delays nothing), find the zero crossings by linear interpolation,
//! and fit `t_j = t_0 + j T / 2` by least squares over all crossings: the slope's standard
//! error falls as n^-1.5, so a minute of sway gives the period to a few 1e-4 even with a
//! camera's noise. The damping ratio comes from the decay of the half-cycle peaks
//! (log-linear fit of |peak| against time).

use thiserror::Error;

/// Why a stretch of samples gives no period.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PeriodError {
    #[error("only {got} samples (need at least {need})")]
    TooFewSamples { got: usize, need: usize },
    #[error(
        "sway amplitude {amplitude_mrad:.1} mrad is below the {min_mrad:.1} mrad needed to time it"
    )]
    TooSmall { amplitude_mrad: f64, min_mrad: f64 },
    #[error("only {got} zero crossings (need {need}: record longer free sway)")]
    TooFewCrossings { got: usize, need: usize },
    #[error("irregular zero crossings (a half period of {worst:.2} s against a median of {median:.2} s): not a free sway")]
    Irregular { worst: f64, median: f64 },
}

/// One measured free sway.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeSway {
    /// Period [s].
    pub period: f64,
    /// Standard error of the period [s].
    pub period_std: f64,
    /// Damping ratio [-] (NaN when the peaks do not allow a fit).
    pub damping: f64,
    /// Largest |angle| after detrending [rad].
    pub amplitude: f64,
    /// Zero crossings used.
    pub crossings: usize,
    /// Mean square of the sway's envelope over the segment [rad^2] (the fitted sinusoid's
    /// amplitude, decaying with the fitted damping): what lengthens a large swing's period.
    pub mean_square_amplitude: f64,
    /// The payload's rotation mode, when the sensor shows it clearly above its noise.
    pub rotation: Option<RotationMode>,
}

/// The payload-rotation mode seen in a free sway (the second mode of the two-rope
/// suspension, docs/model.md): what depends on the payload's inertia J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationMode {
    /// Period [s].
    pub period: f64,
    /// Standard error [s].
    pub period_std: f64,
    /// Amplitude in the sensor's angle [rad].
    pub amplitude: f64,
    /// Peak of the periodogram over the median of the searched band (how clearly it shows).
    pub prominence: f64,
}

/// What a measurement needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodOptions {
    /// The period expected (from the model) [s]: sets the smoothing window.
    pub expected_period: f64,
    /// Smallest amplitude worth timing [rad].
    pub min_amplitude: f64,
    /// Fewest zero crossings (5 = two full periods).
    pub min_crossings: usize,
    /// The rotation-mode period the model expects [s]: the search spans half to twice its
    /// frequency (NaN: not searched).
    pub expected_rotation_period: f64,
}

impl Default for PeriodOptions {
    fn default() -> Self {
        Self {
            expected_period: 10.0,
            min_amplitude: 0.005,
            min_crossings: 5,
            expected_rotation_period: f64::NAN,
        }
    }
}

/// Measures the free sway in `(t, angle)` (times increasing).
pub fn measure(t: &[f64], angle: &[f64], opts: &PeriodOptions) -> Result<FreeSway, PeriodError> {
    let n = t.len().min(angle.len());
    if n < 20 {
        return Err(PeriodError::TooFewSamples { got: n, need: 20 });
    }
    let (t, y) = (&t[..n], &angle[..n]);
    let (a, b) = linear_fit(t, y);
    let detrended: Vec<f64> = t.iter().zip(y).map(|(ti, yi)| yi - (a + b * ti)).collect();
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    let half = ((opts.expected_period / 20.0 / dt / 2.0).round() as usize).min(n / 4);
    let smooth = moving_average(&detrended, half);
    // The ends of the smoothed series use fewer samples; they are dropped.
    let lo = half;
    let hi = n - half;
    let amplitude = smooth[lo..hi].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if amplitude < opts.min_amplitude {
        return Err(PeriodError::TooSmall {
            amplitude_mrad: amplitude * 1e3,
            min_mrad: opts.min_amplitude * 1e3,
        });
    }
    // Zero crossings with hysteresis: a crossing counts only once the signal has been
    // beyond +-10 % of the amplitude on the other side, so noise near zero adds none.
    let band = 0.1 * amplitude;
    let mut crossings: Vec<f64> = Vec::new();
    let mut peaks: Vec<(f64, f64)> = Vec::new();
    let mut side = 0i8;
    let mut last_cross_idx: Option<usize> = None;
    for i in lo..hi {
        let v = smooth[i];
        let now = if v > band {
            1
        } else if v < -band {
            -1
        } else {
            0
        };
        if now != 0 && now != side {
            if side != 0 {
                // Find the sign change between the last sample beyond the band on the old
                // side and this one.
                let mut j = i;
                while j > lo && smooth[j - 1].signum() == v.signum() {
                    j -= 1;
                }
                if j > lo {
                    let (t0, t1, y0, y1) = (t[j - 1], t[j], smooth[j - 1], smooth[j]);
                    let tc = t0 + (t1 - t0) * y0 / (y0 - y1);
                    if let Some(k) = last_cross_idx {
                        let seg = &smooth[k..j];
                        if let Some((pi, pv)) = seg
                            .iter()
                            .enumerate()
                            .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))
                        {
                            peaks.push((t[k + pi], pv.abs()));
                        }
                    }
                    crossings.push(tc);
                    last_cross_idx = Some(j);
                }
            }
            side = now;
        }
    }
    let need = opts.min_crossings.max(3);
    if crossings.len() < need {
        return Err(PeriodError::TooFewCrossings {
            got: crossings.len(),
            need,
        });
    }
    let mut halves: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
    halves.sort_by(f64::total_cmp);
    let median = halves[halves.len() / 2];
    if let Some(worst) = halves
        .iter()
        .copied()
        .max_by(|x, y| (x - median).abs().total_cmp(&(y - median).abs()))
    {
        if (worst - median).abs() > 0.25 * median {
            return Err(PeriodError::Irregular { worst, median });
        }
    }
    let idx: Vec<f64> = (0..crossings.len()).map(|j| j as f64).collect();
    let (_, slope) = linear_fit(&idx, &crossings);
    let slope_std = slope_std_error(&idx, &crossings);
    let crossing_period = 2.0 * slope;
    let damping = if peaks.len() >= 3 {
        let pt: Vec<f64> = peaks.iter().map(|p| p.0).collect();
        let pl: Vec<f64> = peaks.iter().map(|p| p.1.ln()).collect();
        let (_, decay) = linear_fit(&pt, &pl);
        -decay * crossing_period / (2.0 * std::f64::consts::PI)
    } else {
        f64::NAN
    };
    // Refine on every sample: the crossings use a few points per half period, a sinusoid
    // fitted to the whole record uses all of them (its period error falls as N^-1/2 T^-1).
    let decay_rate = if damping.is_finite() && damping > 0.0 {
        damping * 2.0 * std::f64::consts::PI / crossing_period
    } else {
        0.0
    };
    let (period, period_std) = match refine(t, &detrended, crossing_period, decay_rate, 0.01) {
        Some((p, sd)) if (p - crossing_period).abs() < 0.02 * crossing_period => (p, sd),
        _ => (crossing_period, 2.0 * slope_std),
    };
    let w = 2.0 * std::f64::consts::PI / period;
    let fitted = sinusoid_fit(t, &detrended, w, decay_rate);
    let (mean_square_amplitude, residual) = match fitted {
        Some((_, c)) => {
            let t0 = t[0];
            let dur = t[n - 1] - t0;
            let a2 = c[0] * c[0] + c[1] * c[1];
            // Mean of a2 e^(-2 s tau) over the segment.
            let mean_decay = if decay_rate * dur > 1e-9 {
                (1.0 - (-2.0 * decay_rate * dur).exp()) / (2.0 * decay_rate * dur)
            } else {
                1.0
            };
            let residual: Vec<f64> = t
                .iter()
                .zip(&detrended)
                .map(|(ti, yi)| {
                    let tau = ti - t0;
                    let e = (-decay_rate * tau).exp();
                    yi - c[0] * e * (w * tau).cos() - c[1] * e * (w * tau).sin() - c[2]
                })
                .collect();
            (a2 * mean_decay, residual)
        }
        None => (0.5 * amplitude * amplitude, detrended.clone()),
    };
    let rotation =
        if opts.expected_rotation_period.is_finite() && opts.expected_rotation_period > 0.0 {
            rotation_mode(t, &residual, opts.expected_rotation_period, period)
        } else {
            None
        };
    Ok(FreeSway {
        period,
        period_std,
        damping,
        amplitude,
        crossings: crossings.len(),
        mean_square_amplitude,
        rotation,
    })
}

/// Smallest periodogram peak over the band's median that counts as the rotation mode.
pub const MIN_ROTATION_PROMINENCE: f64 = 30.0;

/// The rotation mode in `residual` (the sway's fitted sinusoid removed): the periodogram's
/// peak between half and twice the expected frequency (and above four times the sway's),
/// refined by a sinusoid fit; `None` when the peak does not stand
/// [`MIN_ROTATION_PROMINENCE`] times above the band's median.
pub fn rotation_mode(
    t: &[f64],
    residual: &[f64],
    expected_period: f64,
    sway_period: f64,
) -> Option<RotationMode> {
    use std::f64::consts::TAU;
    let n = t.len().min(residual.len());
    if n < 100 {
        return None;
    }
    let (t, y) = (&t[..n], &residual[..n]);
    let dur = t[n - 1] - t[0];
    let dt = dur / (n - 1) as f64;
    if !(dur > 0.0 && dt > 0.0) {
        return None;
    }
    let f0 = 1.0 / expected_period;
    let lo = (0.5 * f0).max(4.0 / sway_period);
    // Below the sampling's Nyquist frequency.
    let hi = (2.0 * f0).min(0.45 / dt);
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let df = 0.25 / dur;
    let steps = ((hi - lo) / df).ceil() as usize;
    if !(8..=200_000).contains(&steps) {
        return None;
    }
    let t0 = t[0];
    let mean = y.iter().sum::<f64>() / n as f64;
    let power: Vec<(f64, f64)> = (0..=steps)
        .map(|i| {
            let f = lo + i as f64 * df;
            let w = TAU * f;
            let (mut c, mut s) = (0.0, 0.0);
            for (ti, yi) in t.iter().zip(y) {
                let (sn, cs) = (w * (ti - t0)).sin_cos();
                c += (yi - mean) * cs;
                s += (yi - mean) * sn;
            }
            (f, c * c + s * s)
        })
        .collect();
    let mut sorted: Vec<f64> = power.iter().map(|p| p.1).collect();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let &(f_peak, p_peak) = power.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    let prominence = p_peak / median.max(f64::MIN_POSITIVE);
    if prominence.is_nan() || prominence < MIN_ROTATION_PROMINENCE {
        return None;
    }
    let span = 2.0 * df / f_peak;
    let (period, period_std) = refine(t, y, 1.0 / f_peak, 0.0, span)?;
    let (_, c) = sinusoid_fit(t, y, TAU / period, 0.0)?;
    Some(RotationMode {
        period,
        period_std,
        amplitude: (c[0] * c[0] + c[1] * c[1]).sqrt(),
        prominence,
    })
}

/// Residual sum of squares of the best `e^(-s t) (a cos w t + b sin w t) + c` for a given `w`
/// (linear least squares in a, b, c).
fn ssr_at(t: &[f64], y: &[f64], w: f64, s: f64) -> f64 {
    sinusoid_fit(t, y, w, s).map_or(f64::INFINITY, |(ssr, _)| ssr)
}

/// The best `e^(-s t) (a cos w t + b sin w t) + c` for a given `w`: (SSR, [a, b, c]).
fn sinusoid_fit(t: &[f64], y: &[f64], w: f64, s: f64) -> Option<(f64, [f64; 3])> {
    let t0 = t.first().copied().unwrap_or(0.0);
    // Normal equations of the 3 x 3 linear problem.
    let mut m = [[0.0_f64; 3]; 3];
    let mut r = [0.0_f64; 3];
    for (ti, yi) in t.iter().zip(y) {
        let tau = ti - t0;
        let e = (-s * tau).exp();
        let f = [e * (w * tau).cos(), e * (w * tau).sin(), 1.0];
        for i in 0..3 {
            r[i] += f[i] * yi;
            for j in 0..3 {
                m[i][j] += f[i] * f[j];
            }
        }
    }
    let c = solve3(m, r)?;
    let ssr = t
        .iter()
        .zip(y)
        .map(|(ti, yi)| {
            let tau = ti - t0;
            let e = (-s * tau).exp();
            let model = c[0] * e * (w * tau).cos() + c[1] * e * (w * tau).sin() + c[2];
            (yi - model).powi(2)
        })
        .sum();
    Some((ssr, c))
}

/// Cramer's rule for a 3 x 3 system (None when singular).
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |a: [[f64; 3]; 3]| {
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    };
    let d = det(m);
    if !d.is_finite() || d.abs() < 1e-300 {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut a = m;
        for i in 0..3 {
            a[i][k] = r[i];
        }
        *o = det(a) / d;
    }
    Some(out)
}

/// The period of the sinusoid that fits `(t, y)` best, searched by golden section within
/// +-`span` (relative) of `period0`, and its standard error from the curvature of the
/// residual.
fn refine(t: &[f64], y: &[f64], period0: f64, decay: f64, span: f64) -> Option<(f64, f64)> {
    use std::f64::consts::PI;
    let w0 = 2.0 * PI / period0;
    let (mut a, mut b) = ((1.0 - span) * w0, (1.0 + span) * w0);
    let g = (5.0_f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (ssr_at(t, y, c, decay), ssr_at(t, y, d, decay));
    for _ in 0..60 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = ssr_at(t, y, c, decay);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = ssr_at(t, y, d, decay);
        }
    }
    let w = 0.5 * (a + b);
    let f = ssr_at(t, y, w, decay);
    let h = 1e-4 * w;
    let curvature = (ssr_at(t, y, w + h, decay) - 2.0 * f + ssr_at(t, y, w - h, decay)) / (h * h);
    let n = t.len() as f64;
    if !(f.is_finite() && curvature > 0.0 && n > 4.0) {
        return None;
    }
    // var(w) = 2 s^2 / SSR''(w), s^2 = SSR / (n - 4). Samples are not independent when the
    // sensor updates slower than the cycle; the crossing regression's error is the floor.
    let var_w = 2.0 * f / (n - 4.0) / curvature;
    let period = 2.0 * PI / w;
    Some((period, period * var_w.sqrt() / w))
}

/// Least squares `y = a + b x`; returns `(a, b)`.
fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len().min(y.len()) as f64;
    if n < 2.0 {
        return (y.first().copied().unwrap_or(0.0), 0.0);
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (xi, yi) in x.iter().zip(y) {
        sxy += (xi - mx) * (yi - my);
        sxx += (xi - mx) * (xi - mx);
    }
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (my - b * mx, b)
}

/// Standard error of the slope of [`linear_fit`].
fn slope_std_error(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    if n < 3 {
        return f64::NAN;
    }
    let (a, b) = linear_fit(x, y);
    let mx = x.iter().sum::<f64>() / n as f64;
    let sxx: f64 = x.iter().map(|xi| (xi - mx) * (xi - mx)).sum();
    let ssr: f64 = x
        .iter()
        .zip(y)
        .map(|(xi, yi)| (yi - a - b * xi).powi(2))
        .sum();
    (ssr / (n - 2) as f64 / sxx).sqrt()
}

/// Centred moving average over `2 half + 1` samples (fewer at the ends).
fn moving_average(y: &[f64], half: usize) -> Vec<f64> {
    let n = y.len();
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    for v in y {
        let last = prefix.last().copied().unwrap_or(0.0);
        prefix.push(last + v);
    }
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(half);
            let b = (i + half + 1).min(n);
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn damped(
        period: f64,
        zeta: f64,
        amp: f64,
        bias: f64,
        noise: f64,
        secs: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let dt = 0.02;
        let w = 2.0 * PI / period;
        let mut state = 12345u64;
        let mut rnd = || {
            // xorshift: deterministic uniform noise in [-1, 1)
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        let n = (secs / dt) as usize;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let y = t
            .iter()
            .map(|&ti| amp * (-zeta * w * ti).exp() * (w * ti + 0.3).cos() + bias + noise * rnd())
            .collect();
        (t, y)
    }

    #[test]
    fn recovers_period_and_damping_through_noise_and_bias() {
        let (t, y) = damped(10.37, 0.01, 0.05, 0.004, 0.001, 90.0);
        let opts = PeriodOptions {
            expected_period: 10.0,
            ..PeriodOptions::default()
        };
        let s = measure(&t, &y, &opts).unwrap();
        assert!((s.period - 10.37).abs() / 10.37 < 5e-4, "{s:?}");
        assert!(s.period_std < 0.01, "{s:?}");
        assert!((s.damping - 0.01).abs() < 0.003, "{s:?}");
        assert!(s.crossings >= 16, "{s:?}");
    }

    #[test]
    fn refuses_what_cannot_be_timed() {
        let opts = PeriodOptions::default();
        let (t, y) = damped(10.0, 0.0, 0.001, 0.0, 0.0, 60.0);
        assert!(matches!(
            measure(&t, &y, &opts),
            Err(PeriodError::TooSmall { .. })
        ));
        let (t, y) = damped(10.0, 0.0, 0.05, 0.0, 0.0, 12.0);
        assert!(matches!(
            measure(&t, &y, &opts),
            Err(PeriodError::TooFewCrossings { .. })
        ));
        assert!(matches!(
            measure(&t[..5], &y[..5], &opts),
            Err(PeriodError::TooFewSamples { .. })
        ));
    }
}
