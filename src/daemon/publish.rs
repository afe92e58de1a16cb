//! Everything a cycle tells the outside world, after its write: metrics, log lines,
//! `/readyz`, systemd (READY, WATCHDOG, STATUS) and the live snapshot for a display. The
//! loop ([`super::cycle`]) only times the cycle and hands its outcome over.
//!
//! Counting rule (one for every counter, see `docs/operations.md`):
//! - `antisway_faults_total{reason}` counts TRANSITIONS: into FAULT, or to a new reason
//!   while in FAULT; a fault that persists is one count, however long it lasts.
//! - `antisway_invalid_inputs_total{signal}` counts CYCLES: each cycle in which the signal's
//!   value was not used as read (the signal of a value fault, a frozen PLC heartbeat, a
//!   dropped sway reading, a held mass, reserved control-word bits, an infinite hoist
//!   target or speed).

use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::watch;

use crate::control::Mode;
use crate::plc::StatusWord;
use crate::telemetry::{CycleSample, Metrics, MetricsError, ModbusOp, Notifier, Readiness};

use super::core::CycleReport;
use super::fault::DaemonFault;
use super::link::LinkError;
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
    pub status_word: StatusWord,
    pub trolley_position: f64,
    pub cable_length: f64,
    pub fault: Option<DaemonFault>,
}

/// The daemon's metrics: the registry for this cycle period, with every fault reason of
/// [`DaemonFault`] declared at 0.
pub fn daemon_metrics(period: Duration) -> Result<Metrics, MetricsError> {
    let metrics = Metrics::new(period)?;
    metrics.declare_fault_reasons(DaemonFault::labels());
    Ok(metrics)
}

/// Counts one cycle's faults and rejected inputs (the counting rule of the module docs).
pub fn count_cycle(metrics: &Metrics, report: &CycleReport) {
    if let Some(Transition::Faulted { reason, .. }) = report.transition {
        metrics.fault(reason.label());
    }
    for signal in report.rejected.iter() {
        metrics.invalid_input(signal);
    }
}

/// The publisher's collaborators. Everything is shared (`Arc`) with the HTTP server.
pub struct PublishContext {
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

/// The connection as the link reports it after the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkState {
    pub connected: bool,
    /// Successful reconnections since start.
    pub reconnects: u64,
}

/// One finished cycle, as the loop saw it.
#[derive(Debug)]
pub struct CycleOutcome<'a> {
    pub report: &'a CycleReport,
    /// The write's failure, if it failed.
    pub write_error: Option<&'a LinkError>,
    pub link: LinkState,
    /// When the cycle's read started and its write ended.
    pub start: Instant,
    pub end: Instant,
}

/// The state behind the one-line-per-change logs and the systemd handshake.
pub struct Publisher {
    ctx: PublishContext,
    stats: CycleStats,
    last_tick: Option<tokio::time::Instant>,
    last_start: Option<Instant>,
    published_mode: Option<Mode>,
    ready_sent: bool,
    last_status: Option<Instant>,
    reconnects_seen: u64,
    connected_seen: bool,
    last_read_error: Option<String>,
    systemd_warned: bool,
}

impl Publisher {
    /// `reconnects` is the link's count at start (the first connect is not counted).
    pub fn new(ctx: PublishContext, reconnects: u64) -> Self {
        let stats = ctx
            .record
            .map(CycleStats::with_capacity)
            .unwrap_or_default();
        Self {
            ctx,
            stats,
            last_tick: None,
            last_start: None,
            published_mode: None,
            ready_sent: false,
            last_status: None,
            reconnects_seen: reconnects,
            connected_seen: false,
            last_read_error: None,
            systemd_warned: false,
        }
    }

    /// The statistics so far (handed back when the loop stops).
    pub fn into_stats(self) -> CycleStats {
        self.stats
    }

    /// A tick fired: counts the ticks skipped since the last one (a late loop skips, it
    /// never bunches cycles).
    pub fn tick(&mut self, tick: tokio::time::Instant) {
        if let Some(prev) = self.last_tick {
            let gap =
                tick.saturating_duration_since(prev).as_secs_f64() / self.ctx.period.as_secs_f64();
            let skipped = (gap.round() as u64).saturating_sub(1);
            if skipped > 0 {
                self.ctx.metrics.ticks_skipped(skipped);
                self.stats.skipped += skipped;
            }
        }
        self.last_tick = Some(tick);
    }

    /// The cycle's work starts (for the jitter statistics).
    pub fn cycle_started(&mut self, start: Instant) {
        if self.ctx.record.is_some() {
            if let Some(prev) = self.last_start {
                let dt = start.saturating_duration_since(prev).as_secs_f64();
                self.stats
                    .jitter
                    .push((dt - self.ctx.period.as_secs_f64()).abs());
            }
        }
        self.last_start = Some(start);
    }

    /// The read's outcome: counts the request and remembers a failure for the fault log.
    pub fn read_done<T>(&mut self, read: &Result<T, LinkError>) {
        match read {
            Ok(_) => self.ctx.metrics.modbus_request(ModbusOp::Read),
            Err(e) => {
                count_error(&self.ctx.metrics, ModbusOp::Read, e);
                self.last_read_error = Some(e.message.clone());
            }
        }
    }

    /// Publishes one finished cycle.
    pub fn cycle(&mut self, c: &CycleOutcome<'_>) {
        let report = c.report;
        match c.write_error {
            None => self.ctx.metrics.modbus_request(ModbusOp::Write),
            Some(e) => count_error(&self.ctx.metrics, ModbusOp::Write, e),
        }
        let latency = c.end.saturating_duration_since(c.start);
        self.link(c.link);
        log_transition(report, self.last_read_error.as_deref(), c.write_error);
        count_cycle(&self.ctx.metrics, report);
        self.mode_change(report);
        self.metrics_and_readiness(report, latency, c.end);
        self.stats.cycles += 1;
        if report.fault.is_some() || c.write_error.is_some() {
            self.stats.faulted += 1;
        }
        if self.ctx.record.is_some() {
            self.stats.latency.push(latency.as_secs_f64());
        }
        // The supervisor trusts the inputs exactly when the published mode is not FAULT.
        let good = report.mode != Mode::Fault && c.write_error.is_none();
        self.systemd(report, good, c.end);
        self.snapshot(report);
    }

    fn link(&mut self, link: LinkState) {
        if link.reconnects > self.reconnects_seen {
            for _ in self.reconnects_seen..link.reconnects {
                self.ctx.metrics.plc_reconnected();
            }
            tracing::info!(reconnects = link.reconnects, "reconnected to the PLC");
            self.reconnects_seen = link.reconnects;
        }
        if link.connected != self.connected_seen {
            self.ctx.metrics.set_plc_connected(link.connected);
            self.ctx.readiness.set_plc_connected(link.connected);
            self.connected_seen = link.connected;
        }
    }

    fn mode_change(&mut self, report: &CycleReport) {
        if self.published_mode == Some(report.mode) {
            return;
        }
        if let Some(from) = self.published_mode {
            tracing::info!(
                from = from.as_str(),
                to = report.mode.as_str(),
                status_word = format_args!("{:#06x}", report.outputs.status_word.bits()),
                "mode {} -> {}",
                from.as_str(),
                report.mode.as_str()
            );
        }
        self.published_mode = Some(report.mode);
        self.last_status = None; // push a STATUS= line now
    }

    fn metrics_and_readiness(&mut self, report: &CycleReport, latency: Duration, end: Instant) {
        let (inputs, out) = (report.inputs, report.controller);
        self.ctx.metrics.observe_cycle(&CycleSample {
            duration: latency,
            trolley_position: inputs.map_or(f64::NAN, |i| i.trolley_position),
            trolley_velocity: inputs.map_or(f64::NAN, |i| i.trolley_velocity),
            hoist_length: inputs.map_or(f64::NAN, |i| i.cable_length),
            mass: inputs.map_or(f64::NAN, |i| i.mass),
            operator_demand: inputs.map_or(f64::NAN, |i| i.operator_acceleration),
            command: report.outputs.acceleration_command,
            sway_angle: out.map_or(f64::NAN, |o| o.sway_angle),
            frequency_hz: out.map_or(f64::NAN, |o| o.frequency_hz),
            rigid_frequency_hz: out.map_or(f64::NAN, |o| o.rigid_frequency_hz),
            mode: report.mode,
        });
        self.ctx.metrics.set_payload_offset(report.payload_offset);
        self.ctx
            .metrics
            .set_status_bits(report.outputs.status_word.bits());
        if latency > self.ctx.period {
            self.ctx.metrics.cycle_overrun();
            self.stats.overruns += 1;
        }
        self.ctx.readiness.set_mode(report.mode);
        self.ctx.readiness.cycle_completed_at(end);
    }

    /// READY after the first good cycle, WATCHDOG every cycle, STATUS rate-limited.
    fn systemd(&mut self, report: &CycleReport, good: bool, end: Instant) {
        let mut errors = Vec::new();
        if !self.ready_sent && good {
            if let Err(e) = self.ctx.notifier.ready(&status_line(report)) {
                errors.push(e);
            }
            self.ready_sent = true;
            self.last_status = Some(end);
        }
        if let Err(e) = self.ctx.notifier.watchdog_at(end) {
            errors.push(e);
        }
        let due = self
            .last_status
            .is_none_or(|t| end.saturating_duration_since(t) >= self.ctx.status_interval);
        if self.ready_sent && due {
            if let Err(e) = self.ctx.notifier.status(&status_line(report)) {
                errors.push(e);
            }
            self.last_status = Some(end);
        }
        if let Some(e) = errors.first() {
            if !self.systemd_warned {
                tracing::warn!(error = %e, "systemd notification failed (further failures not logged)");
                self.systemd_warned = true;
            }
        }
    }

    fn snapshot(&self, report: &CycleReport) {
        let Some(tx) = &self.ctx.snapshot else {
            return;
        };
        let inputs = report.inputs.unwrap_or_default();
        tx.send_replace(Snapshot {
            cycles: self.stats.cycles,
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
            mode = report.mode.as_str(),
            "first good cycle: PLC inputs valid, mode {}",
            report.mode.as_str()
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
                status_word = format_args!("{:#06x}", report.outputs.status_word.bits()),
                "FAULT: {reason}; bypass (ACTIVE cleared, PLC drives from the operator demand)"
            );
        }
        Transition::Recovered { reason, cycles } => tracing::info!(
            reason = reason.label(),
            cycles,
            mode = report.mode.as_str(),
            "recovered from {reason} after {cycles} good cycles"
        ),
    }
}

fn status_line(r: &CycleReport) -> String {
    let mode = r.mode.as_str();
    match (r.controller, r.inputs, r.fault) {
        (_, _, Some(f)) => format!("mode {mode}: {f}"),
        (Some(o), Some(i), None) => format!(
            "mode {mode}, sway {:.4} Hz (T {:.2} s), hoist {:.1} m, load {:.1} t",
            o.frequency_hz,
            if o.frequency_hz > 0.0 {
                1.0 / o.frequency_hz
            } else {
                f64::NAN
            },
            i.cable_length,
            i.mass / 1000.0
        ),
        _ => format!("mode {mode}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::core::CycleCore;
    use crate::daemon::validate::sample_read;
    use crate::plc::Signal;
    use crate::settings::Settings;

    fn series(text: &str, name: &str) -> Option<f64> {
        text.lines().filter(|l| !l.starts_with('#')).find_map(|l| {
            let (n, v) = l.rsplit_once(' ')?;
            (n == name).then(|| v.parse().ok()).flatten()
        })
    }

    /// The exported reasons are the fault type's labels, each at 0 before any fault: not a
    /// second list that could drift from it.
    #[test]
    fn every_fault_label_is_declared_at_zero() {
        let m = daemon_metrics(Duration::from_millis(10)).unwrap();
        let text = m.encode();
        for f in DaemonFault::ALL {
            let s = format!("antisway_faults_total{{reason=\"{}\"}}", f.label());
            assert_eq!(series(&text, &s), Some(0.0), "{s}");
        }
        assert_eq!(
            series(&text, "antisway_faults_total{reason=\"invalid_time_step\"}"),
            Some(0.0)
        );
        let declared = text
            .lines()
            .filter(|l| l.starts_with("antisway_faults_total{"))
            .count();
        assert_eq!(declared, DaemonFault::ALL.len());
    }

    /// Faults count per transition, rejected inputs per cycle: ten cycles of a NaN cable
    /// length are one fault and ten invalid inputs.
    #[test]
    fn faults_count_transitions_and_invalid_inputs_count_cycles() {
        let m = daemon_metrics(Duration::from_millis(10)).unwrap();
        let mut core = CycleCore::new(&Settings::default()).unwrap();
        let raw = |hb: u16, cable: f64| sample_read(hb, 0, 0.0).with(Signal::CableLength, cable);
        for i in 0..30u16 {
            let t = f64::from(i) * 0.01;
            let cable = if (10..20).contains(&i) {
                f64::NAN
            } else {
                25.0
            };
            count_cycle(&m, &core.step(Ok((raw(i, cable), t)), t));
        }
        let text = m.encode();
        assert_eq!(
            series(&text, "antisway_faults_total{reason=\"invalid_input\"}"),
            Some(1.0)
        );
        assert_eq!(
            series(
                &text,
                &format!(
                    "antisway_invalid_inputs_total{{signal=\"{}\"}}",
                    Signal::CableLength
                )
            ),
            Some(10.0)
        );
    }
}
