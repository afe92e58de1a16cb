//! Capped exponential backoff with jitter for reconnect attempts.
//!
//! Pure: the caller supplies the random draw, so the schedule is testable and the session
//! owns the randomness (rand's thread RNG). The delay before attempt `n` (0-based, counted
//! since the last success) is drawn from `[d/2, d]` with `d = min(max, min * 2^n)`
//! ("equal jitter"): never zero, never above the cap, and clients that lost the same PLC
//! at the same moment spread out.

use std::time::Duration;

/// Backoff state between reconnect attempts.
#[derive(Debug, Clone, PartialEq)]
pub struct Backoff {
    min: Duration,
    max: Duration,
    failures: u32,
}

impl Backoff {
    /// `min` is the first delay, `max` the cap (`max < min` is treated as `max = min`).
    pub fn new(min: Duration, max: Duration) -> Self {
        Self {
            min,
            max: max.max(min),
            failures: 0,
        }
    }

    /// The un-jittered delay before the next attempt.
    pub fn ceiling(&self) -> Duration {
        let factor = 1u32.checked_shl(self.failures.min(31)).unwrap_or(u32::MAX);
        self.min.saturating_mul(factor).min(self.max)
    }

    /// The delay before the next attempt for a uniform draw `u` in `[0, 1)`, and count
    /// this attempt (the following one waits twice as long, up to the cap).
    pub fn next_delay(&mut self, u: f64) -> Duration {
        let d = self.ceiling();
        let u = if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.5
        };
        self.failures = self.failures.saturating_add(1);
        d.mul_f64(0.5 + 0.5 * u)
    }

    /// A connection succeeded: start again from `min`.
    pub fn reset(&mut self) {
        self.failures = 0;
    }

    /// Attempts since the last success.
    pub fn failures(&self) -> u32 {
        self.failures
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_up_to_the_cap_and_resets() {
        let ms = Duration::from_millis;
        let mut b = Backoff::new(ms(100), ms(1000));
        let ceilings: Vec<Duration> = (0..6)
            .map(|_| {
                let c = b.ceiling();
                b.next_delay(1.0);
                c
            })
            .collect();
        assert_eq!(
            ceilings,
            vec![ms(100), ms(200), ms(400), ms(800), ms(1000), ms(1000)]
        );
        b.reset();
        assert_eq!(b.ceiling(), ms(100));
        assert_eq!(b.failures(), 0);
    }

    #[test]
    fn jitter_stays_within_half_to_full_ceiling() {
        let ms = Duration::from_millis;
        for u in [0.0, 0.25, 0.999, f64::NAN, -3.0, 7.0] {
            let mut b = Backoff::new(ms(200), ms(5000));
            let d = b.next_delay(u);
            assert!(d >= ms(100) && d <= ms(200), "{u}: {d:?}");
        }
        let mut b = Backoff::new(ms(200), ms(5000));
        assert_eq!(b.next_delay(0.0), ms(100));
        assert_eq!(b.next_delay(0.5), ms(300));
    }

    #[test]
    fn never_overflows() {
        let mut b = Backoff::new(Duration::from_secs(1), Duration::from_secs(60));
        for _ in 0..200 {
            b.next_delay(0.9);
        }
        assert_eq!(b.ceiling(), Duration::from_secs(60));
        let b = Backoff::new(Duration::from_secs(5), Duration::from_secs(1));
        assert_eq!(b.ceiling(), Duration::from_secs(5));
    }
}
