//! The tokio control loop: one `tokio::time::interval` tick per cycle with
//! `MissedTickBehavior::Skip` (a late loop skips ticks and counts them, it never bunches
//! cycles), then tick -> read -> [`CycleCore::step`] -> write -> [`Publisher::cycle`].
//! The systemd watchdog is fed from the publisher each cycle, so a stalled loop stops the
//! pings.

use std::future::Future;
use std::time::Instant;

use tokio::time::MissedTickBehavior;

use super::core::CycleCore;
use super::link::PlcLink;
use super::publish::{CycleOutcome, LinkState, Publisher};
use super::recording::FlightRecorder;
use super::stats::CycleStats;

/// What the loop hands back when it stops.
#[derive(Debug, Default)]
pub struct LoopSummary {
    pub stats: CycleStats,
    /// Clock of the last cycle (seconds since the loop's epoch) for the shutdown write.
    pub last_now: f64,
}

/// Runs cycles every `period` until `stop` resolves. The shutdown write is the caller's
/// ([`super::shutdown::write_bypass`]).
pub async fn run<L, S>(
    link: &mut L,
    core: &mut CycleCore,
    mut publisher: Publisher,
    period: std::time::Duration,
    epoch: Instant,
    recorder: Option<&FlightRecorder>,
    stop: S,
) -> LoopSummary
where
    L: PlcLink,
    S: Future<Output = ()>,
{
    let mut interval = tokio::time::interval(period);
    interval.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let secs = |t: Instant| t.saturating_duration_since(epoch).as_secs_f64();
    tokio::pin!(stop);
    loop {
        let tick = tokio::select! {
            biased;
            () = &mut stop => break,
            t = interval.tick() => t,
        };
        publisher.tick(tick);
        let start = Instant::now();
        publisher.cycle_started(start);

        // The read is stamped with the cycle's scheduled tick: never later than the request
        // (so its age is not underestimated), and the controller's dt between two reads is
        // then an exact multiple of the period, free of wake-up jitter (the controller
        // integrates the operator demand with it).
        let read = link.read().await;
        publisher.read_done(&read);
        let read = read
            .map(|inputs| (inputs, secs(tick.into_std())))
            .map_err(|e| e.fault());
        let now = secs(Instant::now());
        let report = core.step(read, now);
        if let Some(r) = recorder {
            r.cycle(now, &report);
        }

        // write (also in FAULT: the status word tells the PLC to bypass)
        let write = link.write(&report.outputs).await;
        core.write_done(write.as_ref().err().map(|e| e.write_fault()));
        let end = Instant::now();
        publisher.cycle(&CycleOutcome {
            report: &report,
            write_error: write.as_ref().err(),
            link: LinkState {
                connected: link.is_connected(),
                reconnects: link.reconnects(),
            },
            start,
            end,
        });
    }
    LoopSummary {
        stats: publisher.into_stats(),
        last_now: secs(Instant::now()),
    }
}
