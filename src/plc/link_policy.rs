//! The PLC link's reconnect and log policy, apart from the socket: a pure state machine fed
//! the session's events and the time they happened (`now` is always an argument; nothing
//! here reads a clock, sleeps or draws a random number), so it is tested in virtual time.
//!
//! What it decides:
//! - **When the next connect may start.** Every attempt schedules the one after it at once
//!   (before the socket is even opened, so a connect cancelled by the caller still waits):
//!   capped exponential backoff with jitter ([`Backoff`]), one step per attempt, so a
//!   connection that opens and is dropped at once is retried no sooner than its attempt's
//!   delay, and never sooner than the minimum delay after the drop. The backoff starts again from its minimum only after a connection has served
//!   for `stable_after` without an error.
//! - **The reconnect budget.** At most `max_connects_per_minute` connect attempts in any
//!   60 s window (`plc.max_reconnects_per_minute`): a PLC has only a few connection slots
//!   (4 to 16 is common) and may hold the slot of a dropped connection for tens of seconds.
//! - **What is logged.** One line when an episode starts (the first drop or failed connect
//!   after a healthy link), at most one summary per [`SUMMARY_EVERY`] while it lasts, and
//!   one line with the episode's counts when the link is stable again. Everything in
//!   between is counted, not logged.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use super::backoff::Backoff;

/// The budget's window.
pub const BUDGET_WINDOW: Duration = Duration::from_secs(60);

/// At most one "still failing" summary line per this long during an episode.
pub const SUMMARY_EVERY: Duration = Duration::from_secs(60);

/// The policy's settings (from `[plc]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolicySettings {
    /// First reconnect delay (jittered to 50..100 %).
    pub backoff_min: Duration,
    /// Reconnect delay cap.
    pub backoff_max: Duration,
    /// A connection that served this long without an error ends the episode.
    pub stable_after: Duration,
    /// Connect attempts allowed in any 60 s window (at least 1).
    pub max_connects_per_minute: u32,
}

impl Default for PolicySettings {
    fn default() -> Self {
        Self {
            backoff_min: Duration::from_millis(50),
            backoff_max: Duration::from_secs(1),
            stable_after: Duration::from_secs(1),
            max_connects_per_minute: 12,
        }
    }
}

/// What happened in an episode so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EpisodeCounts {
    /// Connect attempts started.
    pub attempts: u64,
    /// Attempts that opened a connection.
    pub connects: u64,
    /// Attempts that failed (refused, timed out, wrong PLC).
    pub failed_connects: u64,
    /// Open connections dropped (timeout, transport or protocol error).
    pub drops: u64,
    /// Attempts deferred by the budget (not the backoff).
    pub budget_waits: u64,
}

/// A log line the session should write (the policy says when, the session says what).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Say {
    /// An episode starts: the link was healthy (or never up) and failed now.
    Lost { retry_in: Duration },
    /// The episode goes on (at most one per [`SUMMARY_EVERY`]).
    StillFailing {
        for_how_long: Duration,
        counts: EpisodeCounts,
        retry_in: Duration,
    },
    /// The link has served for `stable_after`: the episode is over.
    Stable {
        for_how_long: Duration,
        counts: EpisodeCounts,
    },
}

#[derive(Debug, Clone, Copy)]
struct Episode {
    started: Instant,
    last_line: Instant,
    counts: EpisodeCounts,
}

/// See the module docs.
#[derive(Debug, Clone)]
pub struct LinkPolicy {
    settings: PolicySettings,
    backoff: Backoff,
    /// Start times of the attempts in the last [`BUDGET_WINDOW`] (at most the budget).
    attempts: VecDeque<Instant>,
    /// The next attempt may not start before this.
    next_attempt: Option<Instant>,
    /// When the open connection was opened.
    connected_at: Option<Instant>,
    episode: Option<Episode>,
    /// Attempts deferred by the budget, monotonic.
    budget_waits: u64,
}

impl LinkPolicy {
    pub fn new(settings: PolicySettings) -> Self {
        let budget = settings.max_connects_per_minute.max(1);
        Self {
            settings: PolicySettings {
                max_connects_per_minute: budget,
                ..settings
            },
            backoff: Backoff::new(settings.backoff_min, settings.backoff_max),
            attempts: VecDeque::with_capacity(usize::try_from(budget).unwrap_or(64).min(4096)),
            next_attempt: None,
            connected_at: None,
            episode: None,
            budget_waits: 0,
        }
    }

    pub fn settings(&self) -> &PolicySettings {
        &self.settings
    }

    /// Attempts since the backoff last started again.
    pub fn failures(&self) -> u32 {
        self.backoff.failures()
    }

    /// Attempts deferred by the budget since start.
    pub fn budget_waits(&self) -> u64 {
        self.budget_waits
    }

    /// Whether an episode is going on.
    pub fn in_episode(&self) -> bool {
        self.episode.is_some()
    }

    /// The current episode's counts.
    pub fn episode_counts(&self) -> Option<EpisodeCounts> {
        self.episode.map(|e| e.counts)
    }

    fn prune(&mut self, now: Instant) {
        while self
            .attempts
            .front()
            .is_some_and(|&t| now.saturating_duration_since(t) >= BUDGET_WINDOW)
        {
            self.attempts.pop_front();
        }
    }

    /// When the budget allows the next attempt (`None`: now).
    fn budget_opens(&self) -> Option<Instant> {
        let budget = usize::try_from(self.settings.max_connects_per_minute).unwrap_or(usize::MAX);
        if self.attempts.len() < budget {
            return None;
        }
        let nth_newest = self.attempts.len() - budget;
        self.attempts.get(nth_newest).map(|&t| t + BUDGET_WINDOW)
    }

    /// How long until an attempt may start, without starting one (`Duration::ZERO`: now).
    pub fn retry_in(&self, now: Instant) -> Duration {
        let backoff = self.next_attempt;
        let budget = self.budget_opens();
        let at = match (backoff, budget) {
            (Some(a), Some(b)) => a.max(b),
            (a, b) => a.or(b).unwrap_or(now),
        };
        at.saturating_duration_since(now)
    }

    /// A connect attempt wants to start at `now` (`u`: a uniform draw in `[0, 1)` for the
    /// jitter). `Err(retry_in)`: not yet (backoff or budget). `Ok`: start it; the attempt is
    /// counted and the one after it is already scheduled, in case this one fails or is
    /// cancelled.
    pub fn begin_attempt(&mut self, now: Instant, u: f64) -> Result<(), Duration> {
        self.prune(now);
        if let Some(at) = self.next_attempt {
            if now < at {
                return Err(at - now);
            }
        }
        if let Some(at) = self.budget_opens() {
            if now < at {
                self.budget_waits += 1;
                if let Some(e) = self.episode.as_mut() {
                    e.counts.budget_waits += 1;
                }
                // Wait for the budget without asking again every cycle.
                self.next_attempt = Some(at);
                return Err(at - now);
            }
        }
        // Bounded: the budget refuses attempts beyond it within the window.
        self.attempts.push_back(now);
        self.next_attempt = Some(now + self.backoff.next_delay(u));
        if let Some(e) = self.episode.as_mut() {
            e.counts.attempts += 1;
        }
        Ok(())
    }

    /// The attempt opened a connection.
    pub fn connected(&mut self, now: Instant) {
        self.connected_at = Some(now);
        if let Some(e) = self.episode.as_mut() {
            e.counts.connects += 1;
        }
    }

    /// The attempt failed. Its successor was scheduled when it began.
    pub fn connect_failed(&mut self, now: Instant) -> Option<Say> {
        self.connected_at = None;
        let retry_in = self.retry_in(now);
        self.failure(now, retry_in, |c| c.failed_connects += 1)
    }

    /// An open connection was dropped (timeout, transport or protocol error). The next
    /// attempt is the one its attempt scheduled, and never sooner than the (jittered)
    /// minimum delay from now: a dropped connection is not replaced at once.
    pub fn dropped(&mut self, now: Instant, u: f64) -> Option<Say> {
        self.connected_at = None;
        let u = if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.5
        };
        let floor = now + self.settings.backoff_min.mul_f64(0.5 + 0.5 * u);
        self.next_attempt = Some(self.next_attempt.map_or(floor, |t| t.max(floor)));
        let retry_in = self.retry_in(now);
        self.failure(now, retry_in, |c| c.drops += 1)
    }

    fn failure(
        &mut self,
        now: Instant,
        retry_in: Duration,
        count: impl FnOnce(&mut EpisodeCounts),
    ) -> Option<Say> {
        match self.episode.as_mut() {
            None => {
                let mut counts = EpisodeCounts::default();
                count(&mut counts);
                self.episode = Some(Episode {
                    started: now,
                    last_line: now,
                    counts,
                });
                Some(Say::Lost { retry_in })
            }
            Some(e) => {
                count(&mut e.counts);
                if now.saturating_duration_since(e.last_line) >= SUMMARY_EVERY {
                    e.last_line = now;
                    Some(Say::StillFailing {
                        for_how_long: now.saturating_duration_since(e.started),
                        counts: e.counts,
                        retry_in,
                    })
                } else {
                    None
                }
            }
        }
    }

    /// A request on the open connection was answered. Once the connection has served for
    /// `stable_after`, the backoff starts again from its minimum and an episode ends.
    pub fn served(&mut self, now: Instant) -> Option<Say> {
        let stable = self
            .connected_at
            .is_some_and(|t| now.saturating_duration_since(t) >= self.settings.stable_after);
        if !stable {
            return None;
        }
        self.backoff.reset();
        self.next_attempt = None;
        self.episode.take().map(|e| Say::Stable {
            for_how_long: now.saturating_duration_since(e.started),
            counts: e.counts,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    fn policy(budget: u32) -> LinkPolicy {
        LinkPolicy::new(PolicySettings {
            backoff_min: ms(50),
            backoff_max: ms(1000),
            stable_after: ms(1000),
            max_connects_per_minute: budget,
        })
    }

    /// A PLC that accepts every connection and never answers: each connection is dropped by
    /// its request timeout 50 ms after it opened. The caller tries every 10 ms (a cycle).
    /// Returns the start times of the attempts over `span`.
    fn mute_plc(p: &mut LinkPolicy, t0: Instant, span: Duration, u: f64) -> (Vec<Instant>, u32) {
        let mut starts = Vec::new();
        let mut lines = 0;
        let mut open_until: Option<Instant> = None;
        let mut t = t0;
        while t < t0 + span {
            match open_until {
                Some(end) if t >= end => {
                    open_until = None;
                    lines += u32::from(p.dropped(t, u).is_some());
                }
                Some(_) => {}
                None => {
                    if p.begin_attempt(t, u).is_ok() {
                        starts.push(t);
                        p.connected(t);
                        open_until = Some(t + ms(50));
                    }
                }
            }
            t += ms(10);
        }
        (starts, lines)
    }

    #[test]
    fn a_mute_plc_gets_the_budget_and_never_faster_than_the_backoff() {
        let t0 = Instant::now();
        for u in [0.0, 0.5, 0.999] {
            let mut p = policy(12);
            let (starts, lines) = mute_plc(&mut p, t0, Duration::from_secs(180), u);
            // 12 per minute in every 60 s window.
            for (i, &s) in starts.iter().enumerate() {
                let in_window = starts[i..].iter().take_while(|&&t| t < s + BUDGET_WINDOW);
                assert!(in_window.count() <= 12, "u {u}: window at {i}");
            }
            assert!(starts.len() <= 36, "u {u}: {} attempts", starts.len());
            assert!(starts.len() >= 30, "u {u}: {} attempts", starts.len());
            // Each gap at least the jittered backoff floor (half the ceiling, doubling per
            // attempt), the cap reached after 5.
            for (i, w) in starts.windows(2).enumerate() {
                let gap = w[1] - w[0];
                let floor = ms(50 * (1u64 << i.min(20))).min(ms(1000)) / 2;
                assert!(gap >= floor, "u {u}: gap {i} {gap:?} < {floor:?}");
            }
            // A line at the start and a summary per minute.
            assert!(lines <= 4, "u {u}: {lines} lines");
            let c = p.episode_counts().unwrap();
            // The episode starts with the first drop: the first connect is before it.
            let n = starts.len() as u64;
            assert_eq!(c.connects, n - 1, "{c:?}");
            assert!((n - 1..=n).contains(&c.drops), "{c:?}");
            assert!(c.budget_waits >= 2, "{c:?}");
        }
    }

    #[test]
    fn an_episode_says_lost_then_summaries_then_stable_with_counts() {
        let t0 = Instant::now();
        let mut p = policy(60);
        p.begin_attempt(t0, 0.5).unwrap();
        assert_eq!(
            p.connect_failed(t0 + ms(1)),
            Some(Say::Lost {
                retry_in: Duration::from_micros(36_500)
            })
        );
        // Within the backoff: refused with the time left.
        assert_eq!(
            p.begin_attempt(t0 + ms(10), 0.5),
            Err(Duration::from_micros(27_500))
        );
        let mut t = t0 + ms(40);
        let mut summaries = 0;
        while t < t0 + Duration::from_secs(125) {
            if p.begin_attempt(t, 0.5).is_ok() {
                if let Some(say) = p.connect_failed(t) {
                    assert!(matches!(say, Say::StillFailing { .. }), "{say:?}");
                    summaries += 1;
                }
            }
            t += ms(10);
        }
        assert_eq!(summaries, 2);
        // It comes back: connected, but the episode ends only once stable.
        while p.begin_attempt(t, 0.5).is_err() {
            t += ms(10);
        }
        p.connected(t);
        assert_eq!(p.served(t + ms(500)), None);
        match p.served(t + ms(1000)) {
            Some(Say::Stable {
                counts,
                for_how_long,
            }) => {
                assert_eq!(counts.connects, 1);
                assert!(counts.failed_connects >= 60, "{counts:?}");
                assert!(for_how_long >= Duration::from_secs(125), "{for_how_long:?}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(p.failures(), 0);
        assert!(!p.in_episode());
        assert_eq!(p.retry_in(t + ms(1000)), Duration::ZERO);
        // The next drop starts a new episode with one line, from the minimum backoff.
        let later = t + ms(2000);
        assert_eq!(p.dropped(later, 1.0), Some(Say::Lost { retry_in: ms(50) }));
    }

    #[test]
    fn a_cancelled_attempt_still_waits_for_its_successor() {
        let t0 = Instant::now();
        let mut p = policy(12);
        p.begin_attempt(t0, 0.0).unwrap();
        // No outcome reported (the caller dropped the connect): the next is still 25 ms out.
        assert_eq!(p.begin_attempt(t0 + ms(10), 0.0), Err(ms(15)));
        p.begin_attempt(t0 + ms(25), 0.0).unwrap();
        assert_eq!(p.begin_attempt(t0 + ms(26), 0.0), Err(ms(49)));
    }

    #[test]
    fn a_flapping_plc_backs_off_until_it_serves_for_stable_after() {
        let t0 = Instant::now();
        let mut p = policy(1000);
        let mut t = t0;
        let mut gaps = Vec::new();
        let mut last = None;
        // Answers for 200 ms, then resets: never stable, so the delay grows to the cap.
        for _ in 0..10 {
            while p.begin_attempt(t, 1.0).is_err() {
                t += ms(1);
            }
            if let Some(l) = last {
                gaps.push(t - l);
            }
            last = Some(t);
            p.connected(t);
            assert_eq!(p.served(t + ms(200)), None);
            t += ms(200);
            p.dropped(t, 1.0);
        }
        // 250 ms at first (200 ms of service, then at least the minimum after the drop),
        // then the attempt's own delay: 400, 800 ms, and the 1 s cap.
        assert!(gaps.windows(2).all(|w| w[1] >= w[0]), "{gaps:?}");
        assert!(gaps.iter().all(|g| *g >= ms(250)), "{gaps:?}");
        assert!(gaps.iter().skip(5).all(|g| *g >= ms(1000)), "{gaps:?}");
    }

    #[test]
    fn the_budget_is_at_least_one() {
        let t0 = Instant::now();
        let mut p = policy(0);
        assert_eq!(p.settings().max_connects_per_minute, 1);
        p.begin_attempt(t0, 0.0).unwrap();
        p.connect_failed(t0);
        assert_eq!(p.begin_attempt(t0 + ms(100), 0.0), Err(ms(59_900)));
        assert_eq!(p.budget_waits(), 1);
        p.begin_attempt(t0 + BUDGET_WINDOW, 0.0).unwrap();
    }
}
