//! Cycle timing statistics for the bench mode (`antisway run --bench-seconds N`): latency
//! (read request sent -> write acknowledged), period jitter, overruns, skipped ticks, plus the
//! process's CPU time and resident memory from `/proc/self`.

use std::time::Duration;

/// Samples of one run. Buffers are preallocated so recording never allocates in the loop.
#[derive(Debug, Clone, Default)]
pub struct CycleStats {
    /// Read -> write latency of each cycle [s].
    pub latency: Vec<f64>,
    /// |start-to-start interval - period| of each cycle after the first [s].
    pub jitter: Vec<f64>,
    /// How late each cycle started after its deadline [s] (wake-up latency).
    pub wake: Vec<f64>,
    /// Cycles coasted through a late or missing read.
    pub coasted: u64,
    /// Bypass episodes (healthy -> FAULT) for a communication or staleness reason: caused
    /// by the link or the clock, not by the crane's values.
    pub stale_faults: u64,
    /// Cycles that ended after the next deadline.
    pub overruns: u64,
    /// Deadlines skipped because a cycle ended after them (never bunched).
    pub skipped: u64,
    /// Completed cycles.
    pub cycles: u64,
    /// Cycles with a fault (read/write failed or inputs rejected).
    pub faulted: u64,
}

impl CycleStats {
    pub fn with_capacity(n: usize) -> Self {
        Self {
            latency: Vec::with_capacity(n),
            jitter: Vec::with_capacity(n),
            wake: Vec::with_capacity(n),
            ..Self::default()
        }
    }
}

/// The `q` quantile (0..=1) of `xs` (nearest rank), NaN when empty.
pub fn quantile(xs: &[f64], q: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let rank = ((q.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v.get(rank - 1).copied().unwrap_or(f64::NAN)
}

/// CPU time (user + system) of this process, from `/proc/self/stat` (Linux).
pub fn process_cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    // USER_HZ is 100 on every Linux platform Rust supports.
    let ticks = utime + stime;
    Some(Duration::from_millis(ticks * 10))
}

/// Resident set size [bytes] (`VmRSS`) and its peak (`VmHWM`) from `/proc/self/status`.
pub fn process_rss() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| -> Option<u64> {
        let line = status.lines().find(|l| l.starts_with(name))?;
        let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kb * 1024)
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let xs: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(&xs, 0.5), 50.0);
        assert_eq!(quantile(&xs, 0.99), 99.0);
        assert_eq!(quantile(&xs, 1.0), 100.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn proc_readers_work_on_linux() {
        let (rss, peak) = process_rss().unwrap();
        assert!(rss > 100_000 && peak >= rss, "rss {rss} peak {peak}");
        // burn a little CPU so the counter is non-zero
        let t0 = std::time::Instant::now();
        let mut x = 0u64;
        while t0.elapsed() < Duration::from_millis(50) {
            x = x.wrapping_mul(31).wrapping_add(7);
        }
        assert!(x != 1);
        assert!(process_cpu_time().unwrap() >= Duration::from_millis(10));
    }
}
