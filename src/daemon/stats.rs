//! What the cycle counts about itself, handed back when the loop stops
//! ([`CycleStats`]): cycles, faults, coasted cycles, overruns and skipped deadlines always
//! (the snapshot's cycle count is this one), and in bench mode (`antisway run
//! --bench-seconds N`) the per-cycle samples of latency (read request sent -> write
//! acknowledged), period jitter and wake-up, in buffers allocated before the loop. The
//! cycle thread fills it, so it lives in the daemon; summing the samples into the bench
//! table and measuring the process (CPU time, memory) is the command line's
//! (`src/cli/bench_report.rs`).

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
