//! Input trust judged over a window of reads, not one read at a time: what a value alone
//! cannot show. Pure: the caller passes the times [s]; fixed-size state, nothing is
//! allocated per cycle.
//!
//! - [`ShareWindow`]: the share of the last N reads in which a signal was unusable. A
//!   load cell NaN 90 % of the time never makes `control::sense::mass_filter::MAX_HELD_SAMPLES`
//!   consecutive NaNs, yet the controller would be running on a held mass most of the time.
//! - [`HeartbeatWatch`]: the PLC heartbeat must ADVANCE (modulo 2^16), not merely change:
//!   a register alternating between two values, or running backwards, is a frozen PLC.
//! - [`FlapWatch`]: control-word changes per second; more than the bound is mode
//!   flapping, latched until the word has been steady for a while.

// The sizes of the fixed windows are bounds on settings, so the settings tree holds them.
use crate::settings::sections::{MAX_CHANGES_PER_S, MAX_WINDOW_READS};

/// The last `len` reads of one signal, one bit each (set = unusable).
#[derive(Debug, Clone)]
pub struct ShareWindow {
    bits: [u64; MAX_WINDOW_READS / 64],
    len: usize,
    next: usize,
    count: usize,
}

impl ShareWindow {
    /// A window over `len` reads (clamped to 1..=[`MAX_WINDOW_READS`]).
    pub fn new(len: usize) -> Self {
        Self {
            bits: [0; MAX_WINDOW_READS / 64],
            len: len.clamp(1, MAX_WINDOW_READS),
            next: 0,
            count: 0,
        }
    }

    /// Records one read; returns the share of unusable reads in the window, over the whole
    /// window length (reads before the first count as usable, so a start never trips it).
    pub fn push(&mut self, unusable: bool) -> f64 {
        let (word, bit) = (self.next / 64, self.next % 64);
        if let Some(w) = self.bits.get_mut(word) {
            let old = *w & (1 << bit) != 0;
            if old {
                self.count -= 1;
            }
            if unusable {
                *w |= 1 << bit;
                self.count += 1;
            } else {
                *w &= !(1 << bit);
            }
        }
        self.next = (self.next + 1) % self.len;
        self.share()
    }

    /// The share of unusable reads in the window, 0..=1.
    pub fn share(&self) -> f64 {
        self.count as f64 / self.len as f64
    }
}

/// Forward steps in a row from a new base that re-anchor the heartbeat after it went
/// backwards (a restarted PLC counting from 0 again); a counter cycling through fewer
/// values than this is never taken as advancing.
pub const REANCHOR_STEPS: u32 = 16;

/// Whether the heartbeat advanced from `from` to `to`: the forward difference modulo 2^16
/// is 1..=32767 (a PLC may step by more than 1 between two reads).
pub fn advanced(from: u16, to: u16) -> bool {
    (1..=32767).contains(&to.wrapping_sub(from))
}

/// Tracks when the PLC heartbeat last advanced.
#[derive(Debug, Clone, Copy, Default)]
pub struct HeartbeatWatch {
    /// The value it last advanced to.
    anchor: Option<u16>,
    /// When it did [s].
    advanced_at: f64,
    /// The previous read's value and the forward steps in a row since a backward step.
    previous: u16,
    run: u32,
}

impl HeartbeatWatch {
    /// Feeds the heartbeat `hb` read at `t` [s]; returns how long it has NOT advanced [s]
    /// (0 when it advanced on this read).
    pub fn observe(&mut self, hb: u16, t: f64) -> f64 {
        let Some(anchor) = self.anchor else {
            *self = Self {
                anchor: Some(hb),
                advanced_at: t,
                previous: hb,
                run: 0,
            };
            return 0.0;
        };
        if hb != self.previous {
            if advanced(self.previous, hb) {
                self.run = self.run.saturating_add(1);
            } else {
                self.run = 0;
            }
        }
        self.previous = hb;
        if advanced(anchor, hb) || self.run >= REANCHOR_STEPS {
            self.anchor = Some(hb);
            self.advanced_at = t;
            if !advanced(anchor, hb) {
                self.run = 0;
            }
        }
        t - self.advanced_at
    }
}

/// Control-word changes per second and the mode-flapping latch.
#[derive(Debug, Clone)]
pub struct FlapWatch {
    /// Times of the last changes, a ring of `limit + 1`.
    changes: [f64; MAX_CHANGES_PER_S + 1],
    next: usize,
    limit: usize,
    steady_s: f64,
    word: Option<u16>,
    last_change: f64,
    flapping: bool,
}

impl FlapWatch {
    /// More than `limit` changes within one second is flapping (`limit` clamped to
    /// 1..=[`MAX_CHANGES_PER_S`]); it ends once the word has not changed for `steady_s`.
    pub fn new(limit: u32, steady_s: f64) -> Self {
        let limit = usize::try_from(limit)
            .unwrap_or(MAX_CHANGES_PER_S)
            .clamp(1, MAX_CHANGES_PER_S);
        Self {
            changes: [f64::NEG_INFINITY; MAX_CHANGES_PER_S + 1],
            next: 0,
            limit,
            steady_s: if steady_s.is_finite() {
                steady_s.max(0.0)
            } else {
                0.0
            },
            word: None,
            last_change: f64::NEG_INFINITY,
            flapping: false,
        }
    }

    /// Feeds the control word's defined bits `word` read at `t` [s]; whether the mode is
    /// flapping.
    pub fn observe(&mut self, word: u16, t: f64) -> bool {
        match self.word {
            Some(w) if w != word => {
                self.last_change = t;
                let ring = self.limit + 1;
                if let Some(slot) = self.changes.get_mut(self.next) {
                    *slot = t;
                }
                self.next = (self.next + 1) % ring;
                // The oldest of the last limit + 1 changes is the next slot to overwrite.
                let oldest = self.changes.get(self.next).copied().unwrap_or(f64::NAN);
                if t - oldest < 1.0 {
                    self.flapping = true;
                }
            }
            _ => {}
        }
        self.word = Some(word);
        if self.flapping && t - self.last_change >= self.steady_s {
            self.flapping = false;
        }
        self.flapping
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_share_counts_over_the_whole_window() {
        let mut w = ShareWindow::new(100);
        // 9 of 10 unusable, never 10 in a row: 90 % once the window is full
        let mut share = 0.0;
        for k in 0..300 {
            share = w.push(k % 10 != 0);
        }
        assert!((share - 0.9).abs() < 1e-12, "{share}");
        for _ in 0..100 {
            share = w.push(false);
        }
        assert_eq!(share, 0.0);
        // a start with 40 unusable reads is 40 %
        let mut w = ShareWindow::new(100);
        for _ in 0..40 {
            share = w.push(true);
        }
        assert!((share - 0.4).abs() < 1e-12);
    }

    #[test]
    fn a_heartbeat_must_advance() {
        let mut h = HeartbeatWatch::default();
        // advancing by 1, by 3, across the wrap
        let mut t = 0.0;
        for hb in [65530u16, 65531, 65534, 1, 2, 2, 3] {
            assert!(h.observe(hb, t) <= 0.010 + 1e-12, "{hb}");
            t += 0.01;
        }
        // alternating between two values: not advancing after the first step
        let mut h = HeartbeatWatch::default();
        let mut frozen = 0.0;
        for k in 0..100 {
            frozen = h.observe(if k % 2 == 0 { 7 } else { 8 }, k as f64 * 0.01);
        }
        assert!(frozen >= 0.97, "{frozen}");
        // backwards: not advancing
        let mut h = HeartbeatWatch::default();
        for k in 0..50u16 {
            frozen = h.observe(1000 - k, f64::from(k) * 0.01);
        }
        assert!(frozen >= 0.48, "{frozen}");
        // cycling through 8 values: not advancing for long
        let mut h = HeartbeatWatch::default();
        for k in 0..200u16 {
            frozen = h.observe(k % 8, f64::from(k) * 0.01);
        }
        assert!(frozen >= 0.9, "{frozen}");
    }

    #[test]
    fn a_restarted_plc_counting_from_zero_is_re_anchored() {
        let mut h = HeartbeatWatch::default();
        let mut t = 0.0;
        for hb in 5000u16..5100 {
            h.observe(hb, t);
            t += 0.01;
        }
        let mut worst: f64 = 0.0;
        for hb in 0u16..100 {
            worst = worst.max(h.observe(hb, t));
            t += 0.01;
        }
        assert!(worst <= 0.2, "not advancing for {worst} s");
        assert!(h.observe(100, t) <= 1e-12);
    }

    #[test]
    fn flapping_latches_until_the_word_is_steady() {
        let mut f = FlapWatch::new(4, 1.0);
        // 3 changes a second: fine
        let mut t = 0.0;
        for k in 0..400 {
            let w = if (k / 34) % 2 == 0 { 1 } else { 3 };
            assert!(!f.observe(w, t), "t={t}");
            t += 0.01;
        }
        // toggling every read: flapping from the 5th change within a second
        let mut first = None;
        for k in 0..50 {
            if f.observe(if k % 2 == 0 { 1 } else { 3 }, t) && first.is_none() {
                first = Some(k);
            }
            t += 0.01;
        }
        assert!(first.is_some_and(|k| k <= 5), "{first:?}");
        // steady: still flapping for 1 s, then not
        let (mut until, t0) = (None, t);
        for _ in 0..200 {
            if !f.observe(3, t) && until.is_none() {
                until = Some(t - t0);
            }
            t += 0.01;
        }
        let until = until.expect("never steady");
        assert!((0.9..=1.05).contains(&until), "{until}");
    }
}
