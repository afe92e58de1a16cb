//! The control cycle on its own OS thread: read -> [`CycleCore::cycle`] -> write ->
//! [`CycleSink::cycle`], paced by absolute deadlines ([`Deadlines`]: cycle n at
//! `start + n * period`; a cycle that ends after the next deadline is an overrun and the
//! missed deadlines are skipped, never bunched). The I/O (the session's Modbus TCP client)
//! runs on a current-thread tokio runtime owned by this thread, so nothing else (HTTP,
//! metrics rendering, logging, systemd) is scheduled in between; between cycles the thread
//! sleeps until the deadline (`park_timeout`, woken early by a stop).
//!
//! A read (and the write) gets at most `read_budget` (`min(plc.request_timeout_ms,
//! cycle.max_coast_ms / 2)`): a reply that has not come by then is a missing read and the
//! cycle coasts on, instead of waiting for it. A late reply is not a broken link: the
//! session keeps the connection, takes the late answer (matched by transaction id) at the
//! start of its next call and drops it; only a request unanswered for
//! `plc.request_timeout_ms` drops the connection (then the reconnect backoff and budget).

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::core::CycleCore;
use super::deadlines::{wait_until, Deadlines};
use super::link::{LinkError, LinkErrorKind, PlcLink};
use super::path_planner::PlannerThread;
use super::publish::{CycleOutcome, CycleSink, LinkState};
use super::recorder_writer::FlightRecorder;
use super::shutdown;
use super::stats::CycleStats;
use crate::plc::ProfileBlock;

/// What the loop hands back when it stops.
#[derive(Debug, Default)]
pub struct LoopSummary {
    pub stats: CycleStats,
    /// Clock of the last cycle (seconds since the loop's epoch) for the shutdown write.
    pub last_now: f64,
    /// The shutdown bypass write succeeded.
    pub bypass_written: bool,
}

/// The control cycle and everything it owns. Build it on the thread that runs it.
pub struct CycleRunner<L: PlcLink> {
    rt: tokio::runtime::Runtime,
    link: L,
    core: CycleCore,
    sink: CycleSink,
    deadlines: Deadlines,
    epoch: Instant,
    read_budget: Duration,
    stop: Arc<AtomicBool>,
    /// When the last cycle ended.
    last_end: Option<Instant>,
    /// The flight recorder (one record per cycle, never waits).
    recorder: Option<FlightRecorder>,
    /// Path mode's planner thread and the PLC's profile block (`None`: no path mode).
    path: Option<PathIo>,
}

/// What the runner needs for path mode.
pub struct PathIo {
    pub planner: PlannerThread,
    /// The profile block (`None`: the profile is fixed in the settings).
    pub block: Option<ProfileBlock>,
    bins: Vec<f64>,
}

impl PathIo {
    pub fn new(planner: PlannerThread, block: Option<ProfileBlock>) -> Self {
        Self {
            planner,
            block,
            bins: Vec::new(),
        }
    }
}

impl<L: PlcLink> CycleRunner<L> {
    /// A runner whose first deadline is `epoch` (`stop` ends [`CycleRunner::run`]).
    pub fn new(
        link: L,
        core: CycleCore,
        sink: CycleSink,
        period: Duration,
        read_budget: Duration,
        epoch: Instant,
        stop: Arc<AtomicBool>,
    ) -> std::io::Result<Self> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()?;
        Ok(Self {
            rt,
            link,
            core,
            sink,
            deadlines: Deadlines::new(epoch, period),
            epoch,
            read_budget,
            stop,
            last_end: None,
            recorder: None,
            path: None,
        })
    }

    /// Runs path mode: plans on `path`'s thread, reads its profile block.
    #[must_use]
    pub fn with_path(mut self, path: Option<PathIo>) -> Self {
        self.path = path;
        self
    }

    /// Records every cycle into `recorder` (a FAULT episode's start asks it for a file).
    #[must_use]
    pub fn with_recorder(mut self, recorder: Option<FlightRecorder>) -> Self {
        self.recorder = recorder;
        self
    }

    /// Runs cycles until stopped, or `limit` cycles; returns how many ran.
    pub fn run(&mut self, limit: Option<u64>) -> u64 {
        let mut n = 0;
        while limit.is_none_or(|l| n < l) {
            let deadline = self.deadlines.next(self.last_end.unwrap_or(self.epoch));
            if deadline.skipped > 0 {
                self.sink.overrun(deadline.skipped);
            }
            if !wait_until(deadline.at, &self.stop) {
                break;
            }
            self.one_cycle(deadline.at);
            n += 1;
        }
        n
    }

    fn one_cycle(&mut self, due: Instant) {
        let Self {
            rt,
            link,
            core,
            sink,
            epoch,
            read_budget,
            last_end,
            recorder,
            path,
            ..
        } = self;
        let epoch = *epoch;
        let secs = |t: Instant| t.saturating_duration_since(epoch).as_secs_f64();
        let start = Instant::now();
        sink.cycle_started(start, start.saturating_duration_since(due));
        let budget = *read_budget;
        let (report, write) = rt.block_on(async {
            let read = match tokio::time::timeout(budget, link.read()).await {
                Ok(r) => r,
                Err(_) => Err(LinkError::new(
                    LinkErrorKind::Timeout,
                    format!(
                        "no reply within the cycle's read budget of {} ms",
                        budget.as_millis()
                    ),
                )),
            };
            sink.read_done(&read);
            // The read is stamped with the time its request went out: never later than
            // the PLC sampled it (so its age is not underestimated), and not earlier
            // either. A cycle that woke late reads the PLC as it is then; stamped with its
            // deadline, that read would date a joystick edge up to the lateness too early,
            // and the operator's path the daemon integrates would gain or lose the
            // difference (the simulator at 4x on a host loaded with six busy loops, a 0.2 s
            // fault mid-move, 8 runs each: the trolley stopped up to 0.29 m from the
            // operator's end point, and one run was still moving, with deadline stamps;
            // 0.12 m at most with request stamps).
            let now = secs(Instant::now());
            let read_at = secs(start);
            let report = match &read {
                Ok(inputs) => core.cycle(Ok(inputs), read_at, now),
                Err(e) => core.cycle(Err(e.fault()), read_at, now),
            };
            if let Some(r) = recorder.as_ref() {
                r.cycle(now, &report);
            }
            // write (also in FAULT: the status word tells the PLC to bypass), with the same
            // budget: a write not acknowledged by then is left pending on the connection (its
            // echo is taken and dropped by the next call).
            let write = match tokio::time::timeout(budget, link.write(&report.outputs)).await {
                Ok(w) => w,
                Err(_) => Err(LinkError::new(
                    LinkErrorKind::Timeout,
                    format!(
                        "write not acknowledged within the cycle's budget of {} ms",
                        budget.as_millis()
                    ),
                )),
            };
            // A write the PLC refused faults the next cycle (write_rejected).
            core.write_done(write.as_ref().err().map(|e| e.write_fault()));
            // Path mode: the plan off this thread, the profile after the write (a failed
            // profile read never fails the cycle; the profile only ages).
            if let Some(p) = path.as_mut() {
                if let Some(job) = core.take_path_job() {
                    p.planner.send(job);
                }
                while let Some((id, result)) = p.planner.poll() {
                    core.path_planned(id, result, secs(Instant::now()));
                }
                let now = secs(Instant::now());
                if let Some(block) = p.block.as_ref().filter(|_| core.profile_due(now)) {
                    let read =
                        tokio::time::timeout(budget, link.read_profile(block, &mut p.bins)).await;
                    let bins = match read {
                        Ok(Ok(())) => Some(std::mem::take(&mut p.bins)),
                        Ok(Err(e)) => {
                            tracing::debug!(error = %e, "obstacle profile read failed");
                            None
                        }
                        Err(_) => None,
                    };
                    core.profile_read(bins, now);
                }
            }
            (report, write)
        });
        let end = Instant::now();
        sink.cycle(&CycleOutcome {
            report: &report,
            write_error: write.as_ref().err(),
            link: LinkState {
                connected: link.is_connected(),
                reconnects: link.reconnects(),
            },
            start,
            end,
        });
        *last_end = Some(end);
    }

    /// Writes the bypass registers (bounded by `limit`) and hands back the statistics.
    pub fn shutdown(mut self, limit: Duration) -> LoopSummary {
        let now = self.epoch.elapsed().as_secs_f64();
        let written = self.rt.block_on(async {
            let r = shutdown::write_bypass(&mut self.link, &mut self.core, now, limit).await;
            if let Err(e) = &r {
                tracing::warn!(error = %e, "could not write the bypass status; the PLC falls back on its heartbeat watchdog");
            }
            self.link.close().await;
            r.is_ok()
        });
        LoopSummary {
            stats: self.sink.into_stats(),
            last_now: now,
            bypass_written: written,
        }
    }
}
