//! Pacing crane time against the wall clock: how many physics steps are due now.
//!
//! Crane time runs `speed` times faster than the wall clock (`speed` 10 = 10 ms of crane
//! time per wall millisecond). The caller wakes up on a timer, tells the clock how much
//! wall time has passed since the start, and runs the steps it returns. If the caller fell
//! behind (a stalled process, an overloaded machine), the clock catches up at most
//! `max_lag` of wall time in one go and lets crane time slip by the rest instead of
//! bunching an unbounded burst of steps; the slipped steps are counted.
//!
//! Pure: the wall time is an argument.

/// Physics-step budget against the wall clock.
#[derive(Debug, Clone, PartialEq)]
pub struct CraneClock {
    /// Crane time per wall second.
    speed: f64,
    /// Physics step [s of crane time].
    step: f64,
    /// Most steps run in one go (the catch-up bound).
    max_burst: u64,
    /// Steps handed out so far.
    done: u64,
    /// Steps given up to stay within the catch-up bound.
    slipped: u64,
}

impl CraneClock {
    /// `step` [s of crane time], `speed` [crane s per wall s], `max_lag` [s of wall time]:
    /// the furthest the plant may fall behind before crane time slips. Non-positive or
    /// non-finite values are the caller's to reject; here they give a clock that never
    /// runs a step.
    pub fn new(step: f64, speed: f64, max_lag: f64) -> Self {
        let burst = (max_lag * speed / step).ceil();
        let max_burst = if burst.is_finite() && burst >= 1.0 {
            burst as u64
        } else {
            1
        };
        let ok = step.is_finite() && step > 0.0 && speed.is_finite() && speed > 0.0;
        Self {
            speed: if ok { speed } else { 0.0 },
            step: if ok { step } else { 1.0 },
            max_burst,
            done: 0,
            slipped: 0,
        }
    }

    /// Steps due at `wall` seconds after the start (never more than the catch-up bound).
    pub fn due(&mut self, wall: f64) -> u64 {
        if !(wall.is_finite() && wall >= 0.0) {
            return 0;
        }
        let target = (wall * self.speed / self.step + 1e-9).floor();
        let target = if target.is_finite() && target >= 0.0 {
            target as u64
        } else {
            0
        };
        let behind = target.saturating_sub(self.done + self.slipped);
        let run = behind.min(self.max_burst);
        self.slipped += behind - run;
        self.done += run;
        run
    }

    /// Steps handed out so far.
    pub fn steps(&self) -> u64 {
        self.done
    }

    /// Steps dropped because the caller fell further behind than the catch-up bound.
    pub fn slipped(&self) -> u64 {
        self.slipped
    }

    /// Most steps one call to [`CraneClock::due`] returns.
    pub fn max_burst(&self) -> u64 {
        self.max_burst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_time_runs_one_step_per_millisecond() {
        let mut p = CraneClock::new(1e-3, 1.0, 0.1);
        let mut total = 0;
        for ms in 1..=1000 {
            let n = p.due(f64::from(ms) * 1e-3);
            assert_eq!(n, 1, "at {ms} ms");
            total += n;
        }
        assert_eq!((total, p.slipped()), (1000, 0));
    }

    #[test]
    fn speed_ten_runs_ten_steps_per_wall_millisecond() {
        let mut p = CraneClock::new(1e-3, 10.0, 0.1);
        assert_eq!(p.due(0.0), 0);
        assert_eq!(p.due(0.001), 10);
        assert_eq!(p.due(0.0015), 5);
        assert_eq!(p.due(0.0015), 0);
        assert_eq!(p.due(0.1), 985);
        assert_eq!(p.steps(), 1000);
    }

    #[test]
    fn slow_speed_runs_a_step_every_few_ticks() {
        let mut p = CraneClock::new(1e-3, 0.25, 0.1);
        let runs: Vec<u64> = (1..=8).map(|ms| p.due(f64::from(ms) * 1e-3)).collect();
        assert_eq!(runs, vec![0, 0, 0, 1, 0, 0, 0, 1]);
    }

    /// A 2 s stall at speed 1 with a 100 ms bound: one burst of 100 steps, 1900 slipped,
    /// then back to one step per millisecond.
    #[test]
    fn catch_up_is_bounded_and_slips_the_rest() {
        let mut p = CraneClock::new(1e-3, 1.0, 0.1);
        assert_eq!(p.due(0.010), 10);
        assert_eq!(p.due(2.010), 100);
        assert_eq!(p.slipped(), 1900);
        assert_eq!(p.due(2.011), 1);
        assert_eq!(p.steps() + p.slipped(), 2011);
        assert_eq!(p.max_burst(), 100);
    }

    #[test]
    fn garbage_wall_times_run_nothing() {
        let mut p = CraneClock::new(1e-3, 1.0, 0.1);
        assert_eq!(p.due(f64::NAN), 0);
        assert_eq!(p.due(-1.0), 0);
        let mut bad = CraneClock::new(0.0, 1.0, 0.1);
        assert_eq!(bad.due(10.0), 0);
    }
}
