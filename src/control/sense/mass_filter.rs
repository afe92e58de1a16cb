//! Load-cell filter: the mass that goes into Eq. 47.
//!
//! A load cell on a quay crane is noisy (rope vibration, the bounce mode near 1 Hz) and
//! spikes (snag, impact on landing, a bad sample). The frequency changes only with the
//! square root of the mass and only by a few percent over 20..80 t, so the filter can be
//! slow; but a real pick-up (empty spreader -> 80 t) must be followed within seconds.
//!
//! Stages: running median over `median_window` samples (kills spikes shorter than half the
//! window) -> slew-rate limit `max_rate` (a longer glitch moves the estimate only a little)
//! -> first-order low-pass `time_constant` (noise). A pick-up of Delta m is followed in
//! about Delta m / max_rate + time_constant.

use super::filter::FirstOrder;
use crate::control::settings::MassFilterSettings;

pub use crate::control::settings::MAX_MEDIAN_WINDOW;

/// Consecutive non-finite samples tolerated (the last good value is held) before the
/// filter reports that it has no valid mass.
pub const MAX_HELD_SAMPLES: u32 = 10;

/// The filter state.
#[derive(Debug, Clone)]
pub struct MassFilter {
    settings: MassFilterSettings,
    window: [f64; MAX_MEDIAN_WINDOW],
    next: usize,
    filled: usize,
    limited: f64,
    value: f64,
    initialised: bool,
    held: u32,
    alpha: FirstOrder,
}

impl MassFilter {
    /// A filter with no history; the first good sample initialises it.
    pub fn new(settings: MassFilterSettings) -> Self {
        Self {
            settings,
            window: [0.0; MAX_MEDIAN_WINDOW],
            next: 0,
            filled: 0,
            limited: 0.0,
            value: 0.0,
            initialised: false,
            held: 0,
            alpha: FirstOrder::new(),
        }
    }

    /// Forgets all history.
    pub fn reset(&mut self) {
        *self = Self::new(self.settings);
    }

    fn window_len(&self) -> usize {
        self.settings.median_window.clamp(1, MAX_MEDIAN_WINDOW)
    }

    fn median(&self) -> f64 {
        let n = self.filled.min(self.window_len());
        let mut tmp = [0.0; MAX_MEDIAN_WINDOW];
        let src = self.window.get(..n).unwrap_or(&[]);
        let dst = tmp.get_mut(..n).unwrap_or(&mut []);
        dst.copy_from_slice(src);
        dst.sort_unstable_by(f64::total_cmp);
        dst.get(n / 2).copied().unwrap_or(self.value)
    }

    /// Feeds one load-cell sample [kg] taken `dt` [s] after the previous one and returns the
    /// filtered mass, or `None` while there is no usable mass (no good sample yet, or more
    /// than [`MAX_HELD_SAMPLES`] non-finite samples in a row).
    pub fn update(&mut self, sample: f64, dt: f64) -> Option<f64> {
        if !sample.is_finite() {
            self.held = self.held.saturating_add(1);
            return (self.initialised && self.held <= MAX_HELD_SAMPLES).then_some(self.value);
        }
        self.held = 0;
        let n = self.window_len();
        if let Some(slot) = self.window.get_mut(self.next % n) {
            *slot = sample;
        }
        self.next = (self.next + 1) % n;
        self.filled = (self.filled + 1).min(n);
        let med = self.median();
        if !self.initialised {
            self.limited = med;
            self.value = med;
            self.initialised = true;
            return Some(self.value);
        }
        let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
        let step = self.settings.max_rate * dt;
        self.limited += (med - self.limited).clamp(-step, step);
        let alpha = self.alpha.get(dt, self.settings.time_constant);
        self.value += alpha * (self.limited - self.value);
        Some(self.value)
    }

    /// The current filtered mass [kg] (0 before the first good sample).
    pub fn value(&self) -> f64 {
        self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(f: &mut MassFilter, samples: impl Iterator<Item = f64>) -> Vec<f64> {
        samples.map(|s| f.update(s, 0.01).unwrap()).collect()
    }

    #[test]
    fn single_and_triple_spikes_are_rejected() {
        let mut f = MassFilter::new(MassFilterSettings::default());
        let base = 50_000.0;
        let mut seq: Vec<f64> = vec![base; 100];
        seq[50] = 300_000.0; // one-sample spike
        seq[70] = 0.0;
        seq[71] = 0.0;
        seq[72] = 0.0; // three-sample dropout
        let out = run(&mut f, seq.into_iter());
        let worst = out.iter().map(|v| (v - base).abs()).fold(0.0, f64::max);
        assert!(worst < 1.0, "spike leaked: {worst} kg");
    }

    #[test]
    fn pick_up_is_followed_within_a_few_seconds() {
        let mut f = MassFilter::new(MassFilterSettings::default());
        // Empty spreader 12 t, then an 80 t box (92 t suspended).
        let seq = (0..600).map(|i| if i < 100 { 12_000.0 } else { 92_000.0 });
        let out = run(&mut f, seq);
        // Within 5% of the new mass 3.5 s after the pick-up.
        let at = out[100 + 350];
        assert!((at - 92_000.0).abs() < 0.05 * 92_000.0, "{at}");
        assert!((out[599] - 92_000.0).abs() < 100.0, "{}", out[599]);
    }

    #[test]
    fn noise_is_smoothed() {
        let mut f = MassFilter::new(MassFilterSettings::default());
        // +-2 t alternating noise at the cycle rate
        let seq = (0..1000).map(|i| 50_000.0 + if i % 2 == 0 { 2000.0 } else { -2000.0 });
        let out = run(&mut f, seq);
        let tail = &out[500..];
        let spread = tail.iter().cloned().fold(f64::MIN, f64::max)
            - tail.iter().cloned().fold(f64::MAX, f64::min);
        assert!(spread < 200.0, "{spread}");
    }

    #[test]
    fn non_finite_samples_are_held_then_reported() {
        let mut f = MassFilter::new(MassFilterSettings::default());
        assert_eq!(f.update(f64::NAN, 0.01), None);
        assert!(f.update(40_000.0, 0.01).is_some());
        for _ in 0..MAX_HELD_SAMPLES {
            assert_eq!(f.update(f64::NAN, 0.01), Some(40_000.0));
        }
        assert_eq!(f.update(f64::INFINITY, 0.01), None);
        assert_eq!(f.update(40_000.0, 0.01), Some(40_000.0));
    }
}
