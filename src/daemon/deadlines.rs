//! Absolute cycle deadlines: cycle n is due at `start + n * period`, never "sleep(period)
//! after the work", so the work's own duration and a late wake-up do not accumulate into
//! drift. A cycle that ends after the next deadline is an overrun: the missed deadlines are
//! skipped (never bunched) and the next cycle waits for the first deadline still ahead.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The deadline schedule of one loop.
#[derive(Debug, Clone)]
pub struct Deadlines {
    start: Instant,
    period: Duration,
    /// Index of the deadline handed out last; `None` before the first.
    n: Option<u64>,
}

/// The next deadline and how many were skipped to reach it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Deadline {
    pub at: Instant,
    /// Deadlines that had already passed when the previous cycle ended (0 = on time).
    pub skipped: u64,
}

impl Deadlines {
    /// Deadlines at `start`, `start + period`, ...
    pub fn new(start: Instant, period: Duration) -> Self {
        Self {
            start,
            period: period.max(Duration::from_micros(1)),
            n: None,
        }
    }

    /// The period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// The next deadline after the cycle that ended at `now`: the following one, or, if
    /// that has passed already, the first one after `now` (the ones in between skipped).
    pub fn next(&mut self, now: Instant) -> Deadline {
        let next = self.n.map_or(0, |n| n + 1);
        let mut deadline = Deadline {
            at: self.at(next),
            skipped: 0,
        };
        let mut n = next;
        if self.n.is_some() && deadline.at < now {
            let elapsed = now.saturating_duration_since(self.start).as_nanos();
            let first_ahead =
                u64::try_from(elapsed / self.period.as_nanos().max(1)).unwrap_or(u64::MAX - 1) + 1;
            n = first_ahead.max(next);
            deadline = Deadline {
                at: self.at(n),
                skipped: n - next,
            };
        }
        self.n = Some(n);
        deadline
    }

    fn at(&self, n: u64) -> Instant {
        let nanos = u128::from(n) * self.period.as_nanos();
        let d = Duration::new(
            u64::try_from(nanos / 1_000_000_000).unwrap_or(u64::MAX / 4),
            u32::try_from(nanos % 1_000_000_000).unwrap_or(0),
        );
        self.start.checked_add(d).unwrap_or(self.start)
    }
}

/// Blocks the calling thread until `at` (or until `stop` is set and the thread unparked).
/// Returns false if stopped.
pub fn wait_until(at: Instant, stop: &AtomicBool) -> bool {
    loop {
        if stop.load(Ordering::Acquire) {
            return false;
        }
        let now = Instant::now();
        if now >= at {
            return true;
        }
        std::thread::park_timeout(at - now);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    #[test]
    fn deadlines_are_absolute_and_late_cycles_skip_ahead() {
        let t0 = Instant::now();
        let mut p = Deadlines::new(t0, 10 * MS);
        assert_eq!(p.next(t0).at, t0);
        // on time: the work took 3 ms, the next deadline is still start + 10 ms (no drift)
        assert_eq!(
            p.next(t0 + 3 * MS),
            Deadline {
                at: t0 + 10 * MS,
                skipped: 0
            }
        );
        assert_eq!(p.next(t0 + 14 * MS).at, t0 + 20 * MS);
        // the cycle due at 20 ms ended at 31 ms: 30 ms has passed, skip to 40 ms
        assert_eq!(
            p.next(t0 + 31 * MS),
            Deadline {
                at: t0 + 40 * MS,
                skipped: 1
            }
        );
        // a 95 ms stall: 50..130 passed, next at 140
        assert_eq!(
            p.next(t0 + 135 * MS),
            Deadline {
                at: t0 + 140 * MS,
                skipped: 9
            }
        );
        assert_eq!(p.next(t0 + 141 * MS).at, t0 + 150 * MS);
    }

    #[test]
    fn a_stop_ends_the_wait() {
        let stop = AtomicBool::new(true);
        assert!(!wait_until(Instant::now() + Duration::from_secs(60), &stop));
        let stop = AtomicBool::new(false);
        assert!(wait_until(Instant::now() + MS, &stop));
    }
}
