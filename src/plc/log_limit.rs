//! Rate limit for repeated log lines: the first event is logged, repeats within the window
//! are counted, and the next line after the window carries how many were suppressed (the
//! summary). Pure: the caller passes the clock.

use std::time::{Duration, Instant};

/// See the module docs.
#[derive(Debug, Clone)]
pub struct LogLimit {
    window: Duration,
    last: Option<Instant>,
    suppressed: u64,
}

impl LogLimit {
    pub fn new(window: Duration) -> Self {
        Self {
            window,
            last: None,
            suppressed: 0,
        }
    }

    /// An event at `now`: `Some(n)` = log it, mentioning the `n` events suppressed since the
    /// last line; `None` = suppressed (counted).
    pub fn event(&mut self, now: Instant) -> Option<u64> {
        match self.last {
            Some(t) if now.saturating_duration_since(t) < self.window => {
                self.suppressed += 1;
                None
            }
            _ => {
                self.last = Some(now);
                Some(std::mem::take(&mut self.suppressed))
            }
        }
    }

    /// Events suppressed since the last line.
    pub fn suppressed(&self) -> u64 {
        self.suppressed
    }

    /// Forget the window (a new episode starts with a line).
    pub fn reset(&mut self) {
        self.last = None;
        self.suppressed = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_logs_repeats_count_and_the_next_line_summarises() {
        let t0 = Instant::now();
        let mut l = LogLimit::new(Duration::from_secs(10));
        assert_eq!(l.event(t0), Some(0));
        for i in 1..=50 {
            assert_eq!(l.event(t0 + Duration::from_millis(100 * i)), None);
        }
        assert_eq!(l.suppressed(), 50);
        assert_eq!(l.event(t0 + Duration::from_secs(10)), Some(50));
        assert_eq!(l.event(t0 + Duration::from_secs(11)), None);
        l.reset();
        assert_eq!(l.event(t0 + Duration::from_secs(12)), Some(0));
    }
}
