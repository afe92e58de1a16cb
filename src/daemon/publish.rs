//! Everything a cycle tells the outside world, in two halves on two threads:
//!
//! - [`CycleSink`], on the control cycle's thread, after each write: lock-free atomics only
//!   (metrics with pre-resolved label handles, `/readyz` state), the bench samples (buffers
//!   preallocated), the latest [`Snapshot`] through a triple buffer (single writer, never
//!   waits), and log events into a bounded queue (a full queue drops the event and counts it
//!   in `antisway_log_events_dropped_total`; the cycle never waits on logging).
//! - [`Publisher`], on the service's runtime: drains the log queue into `tracing`, and
//!   reads the snapshot for systemd (READY, STATUS, and WATCHDOG=1 only while the cycle
//!   counter advances: a stalled cycle stops the pings) and for live displays.
//!
//! Counting rule (one for every counter, see `docs/operations.md`):
//! - `antisway_faults_total{reason}` counts EPISODES: one per transition into FAULT, under
//!   the reason that started it; a fault that persists, or changes its reason before it
//!   clears (a flapping link: timeout, unreachable, timeout ...), is one count and one
//!   FAULT line. Reason changes inside an episode are logged at most once per
//!   [`REASON_LOG_WINDOW`] with the number of changes, and the recovery line gives the
//!   total.
//! - `antisway_invalid_inputs_total{signal}` counts CYCLES: each cycle in which the signal's
//!   value was not used as read (the signal of a value fault, a frozen PLC heartbeat, a
//!   dropped sway reading, a held mass, reserved control-word bits, an infinite hoist
//!   target or speed).
//! - `antisway_command_limited_total` counts CYCLES whose written command was clamped to
//!   the command limits (status bit 6), in any mode.

use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::watch;

use crate::control::Mode;
use crate::plc::log_limit::LogLimit;
use crate::plc::StatusWord;
use crate::telemetry::live::{LiveBoard, LiveSample};
use crate::telemetry::{CycleSample, Metrics, MetricsError, ModbusOp, Notifier, Readiness};

use super::core::CycleReport;
use super::fault::DaemonFault;
use super::link::LinkError;
use super::refusal::{RefusalReason, TargetRefusal};
use super::stats::CycleStats;
use super::supervisor::Transition;

/// Reason changes inside one fault episode are logged at most once per this window.
pub const REASON_LOG_WINDOW: Duration = Duration::from_secs(10);

/// Log events the cycle may queue before it starts dropping them.
pub const LOG_QUEUE: usize = 256;

/// The latest cycle, as the cycle thread hands it over (live displays, systemd).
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
    /// Filtered load-cell mass [kg] (NaN when the controller did not run).
    pub mass: f64,
    /// The supervisor trusted the inputs and the write went through.
    pub good: bool,
}

/// A log line the cycle thread wants written, by the publisher.
#[derive(Debug)]
pub enum CycleEvent {
    /// A supervisor transition (`detail`: the link error behind a communication fault).
    Transition {
        transition: Transition,
        mode: Mode,
        status_word: StatusWord,
        detail: Option<String>,
        /// Reason changes so far in this fault episode.
        reason_changes: u64,
    },
    /// The published mode changed.
    ModeChange {
        from: Mode,
        to: Mode,
        status_word: StatusWord,
    },
    /// The PLC connection came back.
    Reconnected { reconnects: u64 },
    /// A positioning target was refused (rate-limited: `suppressed` refusals since the
    /// last line were counted, not logged).
    TargetRefused {
        refusal: TargetRefusal,
        suppressed: u64,
    },
    /// Path mode refused or stopped (once per episode).
    PathRefused {
        reason: super::path_mode::PathReason,
        message: String,
    },
    /// A line formatted on the cycle thread by its own log subscriber (PLC session,
    /// real-time setup), written as is.
    Line(Vec<u8>),
}

/// The sending half of the log queue: never blocks, drops and counts when full.
#[derive(Debug, Clone)]
pub struct EventSender {
    tx: SyncSender<CycleEvent>,
    metrics: Arc<Metrics>,
}

impl EventSender {
    /// Queues `e`; a full (or closed) queue drops it and counts it.
    pub fn send(&self, e: CycleEvent) {
        match self.tx.try_send(e) {
            Ok(()) => {}
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.metrics.log_events_dropped(1);
            }
        }
    }
}

/// The log queue, the snapshot buffer and both ends of each.
pub fn handoff(metrics: Arc<Metrics>) -> (HandoffIn, HandoffOut) {
    let (tx, rx) = std::sync::mpsc::sync_channel(LOG_QUEUE);
    let (input, output) = triple_buffer::triple_buffer(&Snapshot::default());
    (
        HandoffIn {
            events: EventSender { tx, metrics },
            snapshot: input,
        },
        HandoffOut {
            events: rx,
            snapshot: output,
        },
    )
}

/// The cycle thread's end.
pub struct HandoffIn {
    pub events: EventSender,
    pub snapshot: triple_buffer::Input<Snapshot>,
}

/// The publisher's end.
pub struct HandoffOut {
    pub events: Receiver<CycleEvent>,
    pub snapshot: triple_buffer::Output<Snapshot>,
}

/// The daemon's metrics: the registry for this cycle period, with every fault reason of
/// [`DaemonFault`] declared at 0.
pub fn daemon_metrics(period: Duration) -> Result<Metrics, MetricsError> {
    let metrics = Metrics::new(period)?;
    metrics.declare_fault_reasons(DaemonFault::labels());
    metrics.declare_refusal_reasons(RefusalReason::ALL.map(RefusalReason::label));
    metrics.declare_path_reasons(super::path_mode::PathReason::ALL.map(|r| r.name()));
    Ok(metrics)
}

/// Counts one cycle's faults and rejected inputs (the counting rule of the module docs).
pub fn count_cycle(metrics: &Metrics, report: &CycleReport) {
    if let Some(Transition::Faulted {
        reason,
        previous: None,
    }) = report.transition
    {
        metrics.fault(reason.label());
    }
    for signal in report.rejected.iter() {
        metrics.invalid_input(signal);
    }
    for signal in report.inconsistent.iter() {
        metrics.inconsistent_input(signal);
    }
    if let Some(r) = report.target_refusal {
        metrics.target_refused(r.reason.label());
    }
    if let Some((reason, _)) = &report.path.event {
        metrics.path_refused(reason.name());
    }
    metrics.path(report.path.state.code(), report.outputs.hoist_speed_command);
    if report.outputs.status_word.has(StatusWord::COMMAND_LIMITED) {
        metrics.command_limited();
    }
    if report.coasting {
        metrics.coasting_cycle();
    }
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

/// The cycle thread's publishing half (see the module docs): nothing here blocks or
/// allocates in a healthy cycle.
pub struct CycleSink {
    period: Duration,
    metrics: Arc<Metrics>,
    readiness: Arc<Readiness>,
    stats: CycleStats,
    record: bool,
    last_start: Option<Instant>,
    published_mode: Option<Mode>,
    reconnects_seen: u64,
    connected_seen: bool,
    last_read_error: Option<String>,
    last_write_error: Option<String>,
    /// Reason changes in the current fault episode, and their log limit.
    reason_changes: u64,
    reason_log: LogLimit,
    /// Target refusals are logged at most once per [`REASON_LOG_WINDOW`].
    refusal_log: LogLimit,
    out: HandoffIn,
    /// The `/live` page's board.
    live: Option<LiveContext>,
}

/// What the cycle publishes for `GET /live`: the board and crane seconds per clock second
/// (the payload offset is the report's, L_e phi, as `antisway_payload_offset_meters`).
#[derive(Debug, Clone)]
pub struct LiveContext {
    pub board: Arc<LiveBoard>,
    pub time_scale: f64,
    pub epoch: Instant,
}

impl CycleSink {
    /// `reconnects` is the link's count at start (the first connect is not counted);
    /// `record`: keep per-cycle timing samples for this many cycles (bench mode).
    pub fn new(
        period: Duration,
        metrics: Arc<Metrics>,
        readiness: Arc<Readiness>,
        out: HandoffIn,
        record: Option<usize>,
        reconnects: u64,
    ) -> Self {
        Self {
            period,
            metrics,
            readiness,
            stats: record.map(CycleStats::with_capacity).unwrap_or_default(),
            record: record.is_some(),
            last_start: None,
            published_mode: None,
            reconnects_seen: reconnects,
            connected_seen: false,
            last_read_error: None,
            last_write_error: None,
            reason_changes: 0,
            reason_log: LogLimit::new(REASON_LOG_WINDOW),
            refusal_log: LogLimit::new(REASON_LOG_WINDOW),
            out,
            live: None,
        }
    }

    /// Publishes every cycle to the `/live` page's board too.
    #[must_use]
    pub fn with_live(mut self, live: LiveContext) -> Self {
        self.live = Some(live);
        self
    }

    /// The log queue (for the cycle thread's own log subscriber).
    pub fn events(&self) -> &EventSender {
        &self.out.events
    }

    /// The statistics so far (handed back when the loop stops).
    pub fn into_stats(self) -> CycleStats {
        self.stats
    }

    /// The cycle ended after the next deadline: `skipped` deadlines were dropped.
    pub fn overrun(&mut self, skipped: u64) {
        self.metrics.cycle_overrun();
        self.stats.overruns += 1;
        if skipped > 0 {
            self.metrics.ticks_skipped(skipped);
            self.stats.skipped += skipped;
        }
    }

    /// The cycle's work starts `late` after its deadline (for the jitter statistics).
    pub fn cycle_started(&mut self, start: Instant, late: Duration) {
        if self.record {
            if let Some(prev) = self.last_start {
                let dt = start.saturating_duration_since(prev).as_secs_f64();
                self.stats
                    .jitter
                    .push((dt - self.period.as_secs_f64()).abs());
            }
            self.stats.wake.push(late.as_secs_f64());
        }
        self.last_start = Some(start);
    }

    /// The read's outcome: counts the request and remembers a failure for the fault log.
    pub fn read_done<T>(&mut self, read: &Result<T, LinkError>) {
        match read {
            Ok(_) => self.metrics.modbus_request(ModbusOp::Read),
            Err(e) => {
                count_error(&self.metrics, ModbusOp::Read, e);
                self.last_read_error = Some(e.message.clone());
            }
        }
    }

    /// Publishes one finished cycle.
    pub fn cycle(&mut self, c: &CycleOutcome<'_>) {
        let report = c.report;
        match c.write_error {
            None => self.metrics.modbus_request(ModbusOp::Write),
            Some(e) => count_error(&self.metrics, ModbusOp::Write, e),
        }
        let latency = c.end.saturating_duration_since(c.start);
        self.link(c.link);
        if self.episode(report, c.end) {
            self.transition(report, c.write_error);
        }
        if let Some(e) = c.write_error {
            if self.last_write_error.as_deref() != Some(e.message.as_str()) {
                self.last_write_error = Some(e.message.clone());
            }
        }
        count_cycle(&self.metrics, report);
        if let Some(refusal) = report.target_refusal {
            if let Some(suppressed) = self.refusal_log.event(c.end) {
                self.out.events.send(CycleEvent::TargetRefused {
                    refusal,
                    suppressed,
                });
            }
        }
        if let Some((reason, message)) = &report.path.event {
            self.out.events.send(CycleEvent::PathRefused {
                reason: *reason,
                message: message.clone(),
            });
        }
        self.mode_change(report);
        self.observe(report, latency);
        self.live(report, c.end);
        self.readiness.set_mode(report.mode);
        self.readiness.cycle_completed_at(c.end);
        self.stats.cycles += 1;
        if report.fault.is_some() || c.write_error.is_some() {
            self.stats.faulted += 1;
        }
        if report.coasting {
            self.stats.coasted += 1;
        }
        if let Some(Transition::Faulted {
            reason,
            previous: None,
        }) = report.transition
        {
            if reason.is_stale() {
                self.stats.stale_faults += 1;
            }
        }
        if self.record {
            self.stats.latency.push(latency.as_secs_f64());
        }
        // The supervisor trusts the inputs exactly when the published mode is not FAULT.
        let good = report.mode != Mode::Fault && c.write_error.is_none();
        let inputs = report.inputs.unwrap_or_default();
        self.out.snapshot.write(Snapshot {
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
            mass: report.controller.map_or(f64::NAN, |o| o.filtered_mass),
            good,
        });
    }

    /// Tracks the fault episode; whether this cycle's transition gets its log line (a
    /// reason change inside an episode is rate-limited).
    fn episode(&mut self, report: &CycleReport, now: Instant) -> bool {
        match report.transition {
            Some(Transition::Faulted { previous: None, .. }) => {
                self.reason_changes = 0;
                self.reason_log.reset();
                // the episode's first line; reason changes within the window are summarised
                let _ = self.reason_log.event(now);
                true
            }
            Some(Transition::Faulted {
                previous: Some(_), ..
            }) => {
                self.reason_changes += 1;
                self.reason_log.event(now).is_some()
            }
            Some(_) => true,
            None => false,
        }
    }

    fn live(&self, report: &CycleReport, end: Instant) {
        let Some(live) = &self.live else { return };
        let (inputs, out) = (report.inputs, report.controller);
        let lo = inputs.map_or(f64::NAN, |i| i.cable_length);
        let phi = out.map_or(f64::NAN, |o| o.sway_angle);
        live.board.publish(&LiveSample {
            time: end.saturating_duration_since(live.epoch).as_secs_f64() * live.time_scale,
            mode: report.mode,
            status_word: report.outputs.status_word.bits(),
            sway_offset: report.payload_offset,
            sway_angle: phi,
            command: report.outputs.acceleration_command,
            operator_demand: inputs.map_or(f64::NAN, |i| i.operator_acceleration),
            frequency_hz: out.map_or(f64::NAN, |o| o.frequency_hz),
            trolley_position: inputs.map_or(f64::NAN, |i| i.trolley_position),
            trolley_velocity: inputs.map_or(f64::NAN, |i| i.trolley_velocity),
            mass: inputs.map_or(f64::NAN, |i| i.mass),
            cable_length: lo,
            path_state: report.path.state.name(),
            path_reason: report.path.reason.map(|r| r.name()),
            hoist_speed_command: report.outputs.hoist_speed_command,
            path_margin: report.path.margin,
        });
    }

    fn link(&mut self, link: LinkState) {
        if link.reconnects > self.reconnects_seen {
            for _ in self.reconnects_seen..link.reconnects {
                self.metrics.plc_reconnected();
            }
            self.out.events.send(CycleEvent::Reconnected {
                reconnects: link.reconnects,
            });
            self.reconnects_seen = link.reconnects;
        }
        if link.connected != self.connected_seen {
            self.metrics.set_plc_connected(link.connected);
            self.readiness.set_plc_connected(link.connected);
            self.connected_seen = link.connected;
        }
    }

    fn transition(&mut self, report: &CycleReport, write_error: Option<&LinkError>) {
        let Some(t) = report.transition else {
            return;
        };
        let detail = match t {
            Transition::Faulted {
                reason: DaemonFault::WriteRejected,
                ..
            } => self.last_write_error.clone(),
            Transition::Faulted { reason, .. }
                if reason.is_stale()
                    && !matches!(
                        reason,
                        DaemonFault::StaleInput | DaemonFault::HeartbeatFrozen
                    ) =>
            {
                self.last_read_error
                    .take()
                    .or(write_error.map(|e| e.message.clone()))
            }
            _ => None,
        };
        self.out.events.send(CycleEvent::Transition {
            transition: t,
            mode: report.mode,
            status_word: report.outputs.status_word,
            detail,
            reason_changes: self.reason_changes,
        });
    }

    fn mode_change(&mut self, report: &CycleReport) {
        if self.published_mode == Some(report.mode) {
            return;
        }
        if let Some(from) = self.published_mode {
            self.out.events.send(CycleEvent::ModeChange {
                from,
                to: report.mode,
                status_word: report.outputs.status_word,
            });
        }
        self.published_mode = Some(report.mode);
    }

    fn observe(&mut self, report: &CycleReport, latency: Duration) {
        let (inputs, out) = (report.inputs, report.controller);
        self.metrics.observe_cycle(&CycleSample {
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
        self.metrics.set_payload_offset(report.payload_offset);
        self.metrics
            .set_status_bits(report.outputs.status_word.bits());
    }
}

/// The publisher's collaborators.
pub struct PublishContext {
    pub notifier: Arc<Notifier>,
    /// Shortest interval between two systemd `STATUS=` lines.
    pub status_interval: Duration,
    /// Live snapshot for a terminal display, if anyone listens.
    pub snapshot: Option<watch::Sender<Snapshot>>,
}

/// The service runtime's publishing half (see the module docs).
pub struct Publisher {
    ctx: PublishContext,
    input: HandoffOut,
    ready_sent: bool,
    last_status: Option<Instant>,
    last_mode: Option<Mode>,
    /// The cycle count at the last watchdog ping.
    pinged_at_cycles: u64,
    systemd_warned: bool,
}

impl Publisher {
    pub fn new(ctx: PublishContext, input: HandoffOut) -> Self {
        Self {
            ctx,
            input,
            ready_sent: false,
            last_status: None,
            last_mode: None,
            pinged_at_cycles: 0,
            systemd_warned: false,
        }
    }

    /// Writes the queued log events, then publishes the latest snapshot.
    pub fn poll(&mut self, now: Instant) {
        while let Ok(e) = self.input.events.try_recv() {
            log_event(e);
        }
        if !self.input.snapshot.updated() && self.ready_sent {
            // No new cycle since the last poll: no watchdog ping either.
            return;
        }
        let snap = *self.input.snapshot.read();
        if snap.cycles == 0 {
            return;
        }
        if self.last_mode != Some(snap.mode) {
            self.last_mode = Some(snap.mode);
            self.last_status = None; // push a STATUS= line now
        }
        self.systemd(&snap, now);
        if let Some(tx) = &self.ctx.snapshot {
            tx.send_replace(snap);
        }
    }

    /// READY after the first good cycle; WATCHDOG only when the cycle counter advanced
    /// since the last ping (paced by the notifier); STATUS rate-limited.
    fn systemd(&mut self, snap: &Snapshot, now: Instant) {
        let mut errors = Vec::new();
        if !self.ready_sent && snap.good {
            if let Err(e) = self.ctx.notifier.ready(&status_line(snap)) {
                errors.push(e);
            }
            self.ready_sent = true;
            self.last_status = Some(now);
        }
        if snap.cycles > self.pinged_at_cycles {
            match self.ctx.notifier.watchdog_at(now) {
                Ok(true) => self.pinged_at_cycles = snap.cycles,
                Ok(false) => {}
                Err(e) => errors.push(e),
            }
        }
        let due = self
            .last_status
            .is_none_or(|t| now.saturating_duration_since(t) >= self.ctx.status_interval);
        if self.ready_sent && due {
            if let Err(e) = self.ctx.notifier.status(&status_line(snap)) {
                errors.push(e);
            }
            self.last_status = Some(now);
        }
        if let Some(e) = errors.first() {
            if !self.systemd_warned {
                tracing::warn!(error = %e, "systemd notification failed (further failures not logged)");
                self.systemd_warned = true;
            }
        }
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

fn log_event(e: CycleEvent) {
    match e {
        CycleEvent::Transition {
            transition,
            mode,
            status_word,
            detail,
            reason_changes,
        } => log_transition(
            transition,
            mode,
            status_word,
            detail.as_deref(),
            reason_changes,
        ),
        CycleEvent::ModeChange {
            from,
            to,
            status_word,
        } => tracing::info!(
            from = from.as_str(),
            to = to.as_str(),
            status_word = format_args!("{:#06x}", status_word.bits()),
            "mode {} -> {}",
            from.as_str(),
            to.as_str()
        ),
        CycleEvent::TargetRefused {
            refusal,
            suppressed,
        } => tracing::warn!(
            reason = refusal.reason.label(),
            target = refusal.target,
            suppressed,
            "target {} m refused ({}): shaped stop instead ({suppressed} more refusals since the last line, counted in antisway_target_refusals_total)",
            refusal.target,
            refusal.reason.label()
        ),
        CycleEvent::PathRefused { reason, message } => tracing::warn!(
            reason = reason.name(),
            "path mode refused ({}): {message} (status bit 15)",
            reason.name()
        ),
        CycleEvent::Reconnected { reconnects } => {
            // The session logs the reconnect itself (once, rate-limited on a flapping link).
            tracing::debug!(reconnects, "reconnected to the PLC");
        }
        CycleEvent::Line(line) => {
            use std::io::Write;
            let _ = std::io::stderr().write_all(&line);
        }
    }
}

fn log_transition(
    t: Transition,
    mode: Mode,
    status_word: StatusWord,
    detail: Option<&str>,
    reason_changes: u64,
) {
    match t {
        Transition::Started => tracing::info!(
            mode = mode.as_str(),
            "first good cycle: PLC inputs valid, mode {}",
            mode.as_str()
        ),
        Transition::Faulted {
            reason,
            previous: Some(previous),
        } => tracing::warn!(
            reason = reason.label(),
            previous = previous.label(),
            reason_changes,
            "FAULT continues, now: {reason} ({reason_changes} reason changes in this episode; still bypass)"
        ),
        Transition::Faulted { reason, previous } => {
            tracing::warn!(
                reason = reason.label(),
                previous = previous.map(|p| p.label()),
                detail,
                status_word = format_args!("{:#06x}", status_word.bits()),
                "FAULT: {reason}; bypass (ACTIVE cleared, PLC drives from the operator demand)"
            );
        }
        Transition::Recovered { reason, cycles } => tracing::info!(
            reason = reason.label(),
            cycles,
            reason_changes,
            mode = mode.as_str(),
            "recovered from {reason} after {cycles} good cycles"
        ),
    }
}

fn status_line(s: &Snapshot) -> String {
    let mode = s.mode.as_str();
    match s.fault {
        Some(f) => format!("mode {mode}: {f}"),
        None if s.frequency_hz > 0.0 && s.mass.is_finite() => format!(
            "mode {mode}, sway {:.4} Hz (T {:.2} s), hoist {:.1} m, load {:.1} t",
            s.frequency_hz,
            1.0 / s.frequency_hz,
            s.cable_length,
            s.mass / 1000.0
        ),
        None => format!("mode {mode}"),
    }
}

#[cfg(test)]
mod tests;
