//! The tokio control loop: one `tokio::time::interval` tick per cycle with
//! `MissedTickBehavior::Skip` (a late loop skips ticks and counts them, it never bunches
//! cycles), read -> [`CycleCore::step`] -> write, then telemetry. The systemd watchdog is fed
//! from here, so a stalled loop stops the pings.

use std::future::Future;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::watch;
use tokio::time::MissedTickBehavior;

use crate::control::Mode;
use crate::telemetry::metrics::mode_label;
use crate::telemetry::{CycleSample, Health as Readiness, Metrics, ModbusOp, Notifier};

use super::core::{CycleCore, CycleReport};
use super::fault::DaemonFault;
use super::link::{LinkError, PlcLink};
use super::stats::CycleStats;
use super::supervisor::Transition;

/// What the loop publishes every cycle for live displays (`antisway demo`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Snapshot {
    pub cycles: u64,
    pub mode: Mode,
    pub frequency_hz: f64,
    pub sway_angle: f64,
    pub command: f64,
    pub operator_demand: f64,
    pub status_word: u16,
    pub trolley_position: f64,
    pub cable_length: f64,
    pub fault: Option<DaemonFault>,
}

/// The loop's collaborators. Everything is shared (`Arc`) with the HTTP server.
pub struct LoopContext {
    pub period: Duration,
    pub metrics: Arc<Metrics>,
    pub readiness: Arc<Readiness>,
    pub notifier: Arc<Notifier>,
    /// Shortest interval between two systemd `STATUS=` lines.
    pub status_interval: Duration,
    /// Live snapshot for a terminal display, if anyone listens.
    pub snapshot: Option<watch::Sender<Snapshot>>,
    /// Record per-cycle timing samples (bench mode), preallocated for this many cycles.
    pub record: Option<usize>,
}

/// What the loop hands back when it stops.
#[derive(Debug, Default)]
pub struct LoopSummary {
    pub stats: CycleStats,
    /// Clock of the last cycle (seconds since the loop's epoch) for the shutdown write.
    pub last_now: f64,
}

/// Runs cycles until `stop` resolves. The shutdown write is the caller's
/// ([`super::shutdown::write_bypass`]).
pub async fn run<L, S>(
    link: &mut L,
    core: &mut CycleCore,
    ctx: &LoopContext,
    epoch: Instant,
    stop: S,
) -> LoopSummary
where
    L: PlcLink,
    S: Future<Output = ()>,
{
    let mut interval = tokio::time::interval(ctx.period);
    interval.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut stats = ctx
        .record
        .map(CycleStats::with_capacity)
        .unwrap_or_default();
    let recording = ctx.record.is_some();
    let period_s = ctx.period.as_secs_f64();
    let mut last_tick: Option<tokio::time::Instant> = None;
    let mut last_start: Option<Instant> = None;
    let mut published_mode: Option<Mode> = None;
    let mut ready_sent = false;
    let mut last_status: Option<Instant> = None;
    let mut reconnects_seen = link.reconnects();
    let mut connected_seen = false;
    let mut last_link_error: Option<String> = None;
    let mut systemd_warned = false;
    let secs = |t: Instant| t.saturating_duration_since(epoch).as_secs_f64();
    tokio::pin!(stop);

    loop {
        let tick = tokio::select! {
            biased;
            () = &mut stop => break,
            t = interval.tick() => t,
        };
        if let Some(prev) = last_tick {
            let gap = tick.saturating_duration_since(prev).as_secs_f64() / period_s;
            let skipped = (gap.round() as u64).saturating_sub(1);
            if skipped > 0 {
                ctx.metrics.ticks_skipped(skipped);
                stats.skipped += skipped;
            }
        }
        last_tick = Some(tick);

        let start = Instant::now();
        if recording {
            if let Some(prev) = last_start {
                let dt = start.saturating_duration_since(prev).as_secs_f64();
                stats.jitter.push((dt - period_s).abs());
            }
        }
        last_start = Some(start);

        // read. The read is stamped with the cycle's scheduled tick: never later than the
        // request (so its age is not underestimated), and the controller's dt between two
        // reads is then an exact multiple of the period, free of wake-up jitter (the
        // controller integrates the operator demand with it).
        let read = match link.read().await {
            Ok(inputs) => {
                ctx.metrics.modbus_request(ModbusOp::Read);
                Ok((inputs, secs(tick.into_std())))
            }
            Err(e) => {
                count_error(&ctx.metrics, ModbusOp::Read, &e);
                let fault = e.fault();
                last_link_error = Some(e.message.clone());
                Err(fault)
            }
        };
        let report = core.step(read, secs(Instant::now()));

        // write (also in FAULT: the status word tells the PLC to bypass)
        let write = link.write(&report.outputs).await;
        let end = Instant::now();
        match &write {
            Ok(()) => ctx.metrics.modbus_request(ModbusOp::Write),
            Err(e) => count_error(&ctx.metrics, ModbusOp::Write, e),
        }
        let latency = end.saturating_duration_since(start);

        // reconnects and connection state
        let reconnects = link.reconnects();
        if reconnects > reconnects_seen {
            for _ in reconnects_seen..reconnects {
                ctx.metrics.plc_reconnected();
            }
            tracing::info!(reconnects, "reconnected to the PLC");
            reconnects_seen = reconnects;
        }
        let connected = link.is_connected();
        if connected != connected_seen {
            ctx.metrics.set_plc_connected(connected);
            ctx.readiness.set_plc_connected(connected);
            connected_seen = connected;
        }

        // supervisor transitions: one line each
        log_transition(&report, last_link_error.as_deref(), write.as_ref().err());
        if let Some(Transition::Faulted { reason, .. }) = report.transition {
            ctx.metrics.fault(reason.label());
            if let super::fault::DaemonFault::InvalidInput(sig) = reason {
                ctx.metrics.invalid_input(sig.metric());
            }
        }
        if let Some(super::fault::DaemonFault::HeartbeatFrozen) = report.fault {
            ctx.metrics
                .invalid_input(crate::telemetry::InputSignal::PlcHeartbeat);
        }
        if published_mode != Some(report.mode) {
            if let Some(from) = published_mode {
                tracing::info!(
                    from = mode_label(from),
                    to = mode_label(report.mode),
                    status_word = format_args!("{:#06x}", report.outputs.status_word),
                    "mode {} -> {}",
                    mode_label(from),
                    mode_label(report.mode)
                );
            }
            published_mode = Some(report.mode);
            last_status = None; // push a STATUS= line now
        }

        // metrics and readiness
        let (inputs, out) = (report.inputs.unwrap_or_default(), report.controller);
        ctx.metrics.observe_cycle(&CycleSample {
            duration: latency,
            trolley_position: report.inputs.map_or(f64::NAN, |i| i.trolley_position),
            trolley_velocity: report.inputs.map_or(f64::NAN, |i| i.trolley_velocity),
            hoist_length: report.inputs.map_or(f64::NAN, |i| i.cable_length),
            mass: report.inputs.map_or(f64::NAN, |i| i.mass),
            operator_demand: report.inputs.map_or(f64::NAN, |i| i.operator_acceleration),
            command: report.outputs.acceleration_command,
            sway_angle: out.map_or(f64::NAN, |o| o.sway_angle),
            frequency_hz: out.map_or(f64::NAN, |o| o.frequency_hz),
            rigid_frequency_hz: out.map_or(f64::NAN, |o| o.rigid_frequency_hz),
            mode: report.mode,
        });
        if latency > ctx.period {
            ctx.metrics.cycle_overrun();
            stats.overruns += 1;
        }
        ctx.readiness.set_mode(report.mode);
        ctx.readiness.cycle_completed_at(end);
        stats.cycles += 1;
        if report.fault.is_some() || write.is_err() {
            stats.faulted += 1;
        }
        if recording {
            stats.latency.push(latency.as_secs_f64());
        }

        // systemd: READY after the first good cycle, WATCHDOG from here, STATUS rate-limited
        let mut notify_errors = Vec::new();
        if !ready_sent && core.health().is_ok() && write.is_ok() {
            if let Err(e) = ctx.notifier.ready(&status_line(&report)) {
                notify_errors.push(e);
            }
            ready_sent = true;
            last_status = Some(end);
        }
        if let Err(e) = ctx.notifier.watchdog_at(end) {
            notify_errors.push(e);
        }
        let due =
            last_status.is_none_or(|t| end.saturating_duration_since(t) >= ctx.status_interval);
        if ready_sent && due {
            if let Err(e) = ctx.notifier.status(&status_line(&report)) {
                notify_errors.push(e);
            }
            last_status = Some(end);
        }
        if let Some(e) = notify_errors.first() {
            if !systemd_warned {
                tracing::warn!(error = %e, "systemd notification failed (further failures not logged)");
                systemd_warned = true;
            }
        }

        if let Some(tx) = &ctx.snapshot {
            tx.send_replace(Snapshot {
                cycles: stats.cycles,
                mode: report.mode,
                frequency_hz: report.outputs.frequency_hz,
                sway_angle: report.outputs.sway_angle,
                command: report.outputs.acceleration_command,
                operator_demand: inputs.operator_acceleration,
                status_word: report.outputs.status_word,
                trolley_position: inputs.trolley_position,
                cable_length: inputs.cable_length,
                fault: report.fault,
            });
        }
    }
    LoopSummary {
        stats,
        last_now: secs(Instant::now()),
    }
}

/// Counts a failed transaction; a fast-fail while disconnected sent nothing and counts
/// nothing (the reconnect attempts themselves are counted).
fn count_error(metrics: &Metrics, op: ModbusOp, e: &LinkError) {
    if e.sent() {
        metrics.modbus_request(op);
    }
    if let Some(kind) = e.metric() {
        metrics.modbus_error(kind);
    }
}

fn log_transition(report: &CycleReport, link_error: Option<&str>, write_error: Option<&LinkError>) {
    let Some(t) = report.transition else {
        return;
    };
    match t {
        Transition::Started => tracing::info!(
            mode = mode_label(report.mode),
            "first good cycle: PLC inputs valid, mode {}",
            mode_label(report.mode)
        ),
        Transition::Faulted { reason, previous } => {
            let detail = if reason.is_stale()
                && !matches!(
                    reason,
                    DaemonFault::StaleInput | DaemonFault::HeartbeatFrozen
                ) {
                link_error.or(write_error.map(|e| e.message.as_str()))
            } else {
                None
            };
            tracing::warn!(
                reason = reason.label(),
                previous = previous.map(|p| p.label()),
                detail,
                status_word = format_args!("{:#06x}", report.outputs.status_word),
                "FAULT: {reason}; bypass (ACTIVE cleared, PLC drives from the operator demand)"
            );
        }
        Transition::Recovered { reason, cycles } => tracing::info!(
            reason = reason.label(),
            cycles,
            mode = mode_label(report.mode),
            "recovered from {reason} after {cycles} good cycles"
        ),
    }
}

fn status_line(r: &CycleReport) -> String {
    match (r.controller, r.inputs, r.fault) {
        (_, _, Some(f)) => format!("mode {}: {f}", mode_label(r.mode)),
        (Some(o), Some(i), None) => format!(
            "mode {}, sway {:.4} Hz (T {:.2} s), hoist {:.1} m, load {:.1} t",
            mode_label(r.mode),
            o.frequency_hz,
            if o.frequency_hz > 0.0 {
                1.0 / o.frequency_hz
            } else {
                f64::NAN
            },
            i.cable_length,
            i.mass / 1000.0
        ),
        _ => format!("mode {}", mode_label(r.mode)),
    }
}
