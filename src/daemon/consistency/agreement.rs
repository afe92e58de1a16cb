//! The end of a slow position episode: the position reading and the velocity integral
//! compared over the last [`AGREE_WINDOW`] seconds, a window that forgets exactly.
//!
//! The slow residual (`DRIFT_TAU`, a leaky sum) is right to build up a drift, and wrong to
//! be the judge of its end: after a 10 s velocity lie it held a few metres and kept the
//! fault 43-60 s after the signals agreed again. A leaky sum with a shorter time constant
//! forgets faster, but only as fast as its own decay from what the lie left in it (2 s:
//! 12 s after a 0.5 m/s lie). A window of the last [`AGREE_WINDOW`] seconds holds none of
//! it once the window has passed the lie, whatever its size.
//!
//! Samples are kept every [`AGREE_WINDOW`] / [`SPACING_DIVISOR`] seconds in a fixed ring
//! (no allocation on the cycle thread), each with the reading and the running trapezoid
//! integral of the velocity readings: the window's residual is the position change less
//! the velocity integral between the oldest sample at least a window old and now. Noise
//! of the reading enters through the two ends only, so it does not grow with the window.

/// The window the readings must agree over [s].
pub const AGREE_WINDOW: f64 = 2.0;
/// The window's residual allowed at rest [m]: a position reading's noise at both ends
/// (the hazard table's ±10 mm noise row, twice) and its resolution. Over the window it is
/// a drift of 10 mm/s; a drift between the naming rate (5 mm/s at rest) and this is
/// released and named again (docs/safety.md).
pub const AGREE_FLOOR: f64 = 0.02;
/// Samples per window.
const SPACING_DIVISOR: f64 = 20.0;
/// Room in the ring: a window's samples and a few more.
const SLOTS: usize = 24;

/// One sample: (time [s], position reading [m], velocity integral [m]).
type Sample = (f64, f64, f64);

/// See the module docs.
#[derive(Debug, Clone, Copy)]
pub(super) struct AgreementWindow {
    ring: [Sample; SLOTS],
    /// Index of the oldest sample, and how many there are.
    head: usize,
    len: usize,
    /// The running velocity integral [m].
    integral: f64,
}

impl Default for AgreementWindow {
    fn default() -> Self {
        Self {
            ring: [(f64::NAN, f64::NAN, f64::NAN); SLOTS],
            head: 0,
            len: 0,
            integral: 0.0,
        }
    }
}

impl AgreementWindow {
    /// Takes the read at `t` with position `x`, after `moved` [m] of velocity integral
    /// since the previous read; returns the window's residual [m] and the velocity
    /// integral over it [m] (its distance), or `None` while the history is shorter than
    /// the window.
    pub(super) fn feed(&mut self, t: f64, x: f64, moved: f64) -> Option<(f64, f64)> {
        if !(t.is_finite() && x.is_finite() && moved.is_finite()) {
            // Nothing to compare a non-finite value with: the window starts again.
            *self = Self::default();
            return None;
        }
        self.integral += moved;
        let newest = (self.len > 0).then(|| self.ring[(self.head + self.len - 1) % SLOTS]);
        if newest.is_none_or(|(t0, _, _)| t - t0 >= AGREE_WINDOW / SPACING_DIVISOR) {
            if self.len == SLOTS {
                self.head = (self.head + 1) % SLOTS;
                self.len -= 1;
            }
            self.ring[(self.head + self.len) % SLOTS] = (t, x, self.integral);
            self.len += 1;
        }
        // Drop samples while the next one is still a window old: the oldest left is the
        // newest that is at least a window old.
        while self.len >= 2 && t - self.ring[(self.head + 1) % SLOTS].0 >= AGREE_WINDOW {
            self.head = (self.head + 1) % SLOTS;
            self.len -= 1;
        }
        let (t0, x0, c0) = self.ring[self.head];
        if self.len == 0 || t - t0 < AGREE_WINDOW {
            return None;
        }
        let distance = self.integral - c0;
        Some(((x - x0) - distance, distance))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;

    /// Feeds `secs` of reads at speed `v`, the reading off the truth by `lie(t)`.
    fn run(
        w: &mut AgreementWindow,
        t0: f64,
        secs: f64,
        v: f64,
        lie: impl Fn(f64) -> f64,
    ) -> Vec<Option<f64>> {
        let n = (secs / DT).round() as usize;
        (1..=n)
            .map(|k| {
                let t = t0 + k as f64 * DT;
                w.feed(t, v * t + lie(t), v * DT).map(|(r, _)| r)
            })
            .collect()
    }

    #[test]
    fn readings_that_agree_give_a_zero_residual_once_the_window_is_full() {
        let mut w = AgreementWindow::default();
        let out = run(&mut w, 0.0, 5.0, 3.0, |_| 0.0);
        let first = out.iter().position(Option::is_some).unwrap_or(usize::MAX);
        assert!((first as f64 + 1.0) * DT >= AGREE_WINDOW, "{first}");
        assert!(out.iter().flatten().all(|r| r.abs() <= 1e-9));
    }

    #[test]
    fn a_drift_shows_as_its_rate_times_the_window() {
        let mut w = AgreementWindow::default();
        let out = run(&mut w, 0.0, 10.0, 1.0, |t| 0.05 * t);
        let last = out.last().copied().flatten().unwrap_or(f64::NAN);
        // between one window and one window plus a sample spacing
        let hi = 0.05 * AGREE_WINDOW * (1.0 + 1.0 / SPACING_DIVISOR) + 1e-9;
        assert!(last >= 0.05 * AGREE_WINDOW - 1e-9 && last <= hi, "{last}");
    }

    /// The point of the window: a lie that ended is forgotten a window (and one sample
    /// spacing) later, however large it was.
    #[test]
    fn a_lie_that_ended_is_forgotten_a_window_later() {
        let mut w = AgreementWindow::default();
        run(&mut w, 0.0, 10.0, 0.0, |t| 0.5 * t);
        // the lie stops where it is (an offset that stays): the increments agree again
        let out = run(&mut w, 10.0, 5.0, 0.0, |_| 5.0);
        let spacing = AGREE_WINDOW / SPACING_DIVISOR;
        let after = ((AGREE_WINDOW + spacing) / DT).ceil() as usize + 1;
        assert!(out[after..]
            .iter()
            .all(|r| r.is_some_and(|r| r.abs() <= 1e-9)));
        assert!(out[0].is_some_and(|r| r >= 0.5), "{:?}", out[0]);
    }

    #[test]
    fn a_non_finite_read_starts_the_window_again() {
        let mut w = AgreementWindow::default();
        run(&mut w, 0.0, 3.0, 1.0, |_| 0.0);
        assert_eq!(w.feed(3.01, f64::NAN, 0.01), None);
        assert_eq!(w.feed(3.02, 3.02, 0.01), None);
    }
}
