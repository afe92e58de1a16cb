//! The daemon's Prometheus metrics, in one registry owned by [`Metrics`].
//!
//! Naming follows the Prometheus conventions: `antisway_` prefix, base SI units in the name
//! (`_seconds`, `_meters`, `_grams`, `_radians`, `_hertz`), `_total` on counters.
//! Every labelled child is resolved once at construction, so the per-cycle update path
//! ([`Metrics::observe_cycle`] and the counters) does atomic stores/adds only: no allocation,
//! no label hashing, no lock.

use std::time::Duration;

use prometheus::{
    Encoder, Gauge, Histogram, HistogramOpts, IntCounter, IntCounterVec, IntGauge, IntGaugeVec,
    Opts, Registry, TextEncoder,
};

use super::process::ProcessMetrics;
use crate::control::io::Mode;
use crate::plc::signal::{Signal, SIGNAL_COUNT};
use crate::plc::StatusWord;

/// The status word's bits as `antisway_status_bit{bit}` labels, in bit order (the table of
/// the README; `src/plc/contract.rs` defines them).
pub const STATUS_BITS: [(u16, &str); 16] = [
    (StatusWord::ACTIVE, "active"),
    (StatusWord::SHADOW, "shadow"),
    (StatusWord::FAULT, "fault"),
    (StatusWord::STALE_INPUT, "stale_input"),
    (StatusWord::INVALID_INPUT, "invalid_input"),
    (StatusWord::NO_SWAY_SOURCE, "no_sway_source"),
    (StatusWord::COMMAND_LIMITED, "command_limited"),
    (StatusWord::SENSORLESS, "sensorless"),
    (StatusWord::SWAY_SENSOR_REJECTED, "sway_sensor_rejected"),
    (StatusWord::POSITIONING, "positioning"),
    (StatusWord::TARGET_REFUSED, "target_refused"),
    (StatusWord::COASTING, "coasting"),
    (StatusWord::MASS_HELD, "mass_held"),
    (StatusWord::INCONSISTENT, "inconsistent"),
    (StatusWord::PATH_ACTIVE, "path_active"),
    (StatusWord::PATH_REFUSED, "path_refused"),
];

/// Content type of [`Metrics::encode`]'s output (Prometheus text exposition 0.0.4).
pub const CONTENT_TYPE: &str = prometheus::TEXT_FORMAT;

/// Cycle-duration histogram bucket bounds, as multiples of the configured cycle period.
///
/// From 1% of the period (the compute alone) up to 5 periods (a badly stalled cycle): the
/// p99 stays resolvable whether the cycle is 1 ms or 100 ms.
pub const CYCLE_BUCKET_FACTORS: [f64; 9] = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0];

pub use super::metrics_error::MetricsError;

/// Direction of a Modbus transaction, label `op` of `antisway_modbus_requests_total`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModbusOp {
    /// A register read (one coalesced read counts once).
    Read,
    /// A register write.
    Write,
}

impl ModbusOp {
    /// Every value, in label order.
    pub const ALL: [ModbusOp; 2] = [ModbusOp::Read, ModbusOp::Write];

    /// The label value.
    pub const fn as_str(self) -> &'static str {
        match self {
            ModbusOp::Read => "read",
            ModbusOp::Write => "write",
        }
    }
}

/// Why a Modbus transaction failed, label `kind` of `antisway_modbus_errors_total`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModbusErrorKind {
    /// No answer within the configured timeout.
    Timeout,
    /// The TCP connection failed or broke (refused, reset, closed).
    Transport,
    /// A malformed or mismatched Modbus frame.
    Protocol,
    /// The PLC answered with a Modbus exception (illegal address, device busy, ...).
    Exception,
    /// The registers arrived but could not be decoded into the configured type.
    Decode,
}

impl ModbusErrorKind {
    /// Every value, in label order.
    pub const ALL: [ModbusErrorKind; 5] = [
        ModbusErrorKind::Timeout,
        ModbusErrorKind::Transport,
        ModbusErrorKind::Protocol,
        ModbusErrorKind::Exception,
        ModbusErrorKind::Decode,
    ];

    /// The label value.
    pub const fn as_str(self) -> &'static str {
        match self {
            ModbusErrorKind::Timeout => "timeout",
            ModbusErrorKind::Transport => "transport",
            ModbusErrorKind::Protocol => "protocol",
            ModbusErrorKind::Exception => "exception",
            ModbusErrorKind::Decode => "decode",
        }
    }
}

/// What one completed control cycle publishes. Plain numbers, built on the stack by the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSample {
    /// Read -> write duration of this cycle.
    pub duration: Duration,
    /// Trolley position [m].
    pub trolley_position: f64,
    /// Trolley velocity [m/s].
    pub trolley_velocity: f64,
    /// Hoist (unstretched cable) length [m].
    pub hoist_length: f64,
    /// Load-cell mass [kg] (exported in grams).
    pub mass: f64,
    /// The operator's trolley acceleration demand [m/s^2].
    pub operator_demand: f64,
    /// The trolley acceleration command written to the PLC [m/s^2].
    pub command: f64,
    /// Sway angle in use (measured or estimated) [rad].
    pub sway_angle: f64,
    /// Sway frequency in use (Eq. 47, or Eq. 1 if so configured) [Hz].
    pub frequency_hz: f64,
    /// The rigid-link Eq. 1 frequency at the same cable length [Hz].
    pub rigid_frequency_hz: f64,
    /// The mode after this cycle.
    pub mode: Mode,
}

/// Children of `antisway_modbus_requests_total`, one per [`ModbusOp`].
#[derive(Clone)]
struct OpCounters {
    read: IntCounter,
    write: IntCounter,
}

impl OpCounters {
    fn get(&self, op: ModbusOp) -> &IntCounter {
        match op {
            ModbusOp::Read => &self.read,
            ModbusOp::Write => &self.write,
        }
    }
}

/// Children of `antisway_modbus_errors_total`, one per [`ModbusErrorKind`].
#[derive(Clone)]
struct ErrorCounters {
    timeout: IntCounter,
    transport: IntCounter,
    protocol: IntCounter,
    exception: IntCounter,
    decode: IntCounter,
}

impl ErrorCounters {
    fn get(&self, kind: ModbusErrorKind) -> &IntCounter {
        match kind {
            ModbusErrorKind::Timeout => &self.timeout,
            ModbusErrorKind::Transport => &self.transport,
            ModbusErrorKind::Protocol => &self.protocol,
            ModbusErrorKind::Exception => &self.exception,
            ModbusErrorKind::Decode => &self.decode,
        }
    }
}

/// Children of `antisway_invalid_inputs_total`, one per PLC -> daemon [`Signal`] (the
/// label is the signal's map key), resolved at construction.
#[derive(Clone)]
struct SignalCounters([Option<IntCounter>; SIGNAL_COUNT]);

impl SignalCounters {
    fn get(&self, signal: Signal) -> Option<&IntCounter> {
        self.0.get(signal as usize).and_then(Option::as_ref)
    }
}

/// Children of the `antisway_mode` state set, one per [`Mode`].
#[derive(Clone)]
struct ModeGauges {
    off: IntGauge,
    shadow: IntGauge,
    active: IntGauge,
    fault: IntGauge,
}

impl ModeGauges {
    fn set(&self, mode: Mode) {
        self.off.set(i64::from(mode == Mode::Off));
        self.shadow.set(i64::from(mode == Mode::Shadow));
        self.active.set(i64::from(mode == Mode::Active));
        self.fault.set(i64::from(mode == Mode::Fault));
    }
}

/// All daemon metrics and the registry that exposes them.
///
/// Cheap to share (`Arc<Metrics>`): every method takes `&self` and is lock-free except
/// [`Metrics::fault`] with a reason not seen before (a fault transition, not a per-cycle event)
/// and [`Metrics::encode`] (the scrape).
#[derive(Clone)]
pub struct Metrics {
    registry: Registry,
    cycle_duration: Histogram,
    cycles: IntCounter,
    overruns: IntCounter,
    command_limited: IntCounter,
    skipped_ticks: IntCounter,
    coasting: IntCounter,
    log_dropped: IntCounter,
    modbus_requests: OpCounters,
    modbus_errors: ErrorCounters,
    reconnects: IntCounter,
    plc_connected: IntGauge,
    frequency: Gauge,
    rigid_frequency: Gauge,
    period: Gauge,
    sway_angle: Gauge,
    command: Gauge,
    operator_demand: Gauge,
    hoist_length: Gauge,
    mass: Gauge,
    trolley_position: Gauge,
    trolley_velocity: Gauge,
    payload_offset: Gauge,
    status_bits: [IntGauge; STATUS_BITS.len()],
    mode: ModeGauges,
    faults: IntCounterVec,
    invalid_inputs: SignalCounters,
    inconsistent_inputs: SignalCounters,
    target_refusals: IntCounterVec,
    path_refusals: IntCounterVec,
    path_state: IntGauge,
    hoist_speed_command: Gauge,
    process: ProcessMetrics,
}

impl std::fmt::Debug for Metrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Metrics")
            .field("cycles", &self.cycles.get())
            .finish_non_exhaustive()
    }
}

/// Register a collector and hand back the handle (clones share the same atomics).
fn reg<C: prometheus::core::Collector + Clone + 'static>(
    registry: &Registry,
    c: C,
) -> Result<C, MetricsError> {
    registry.register(Box::new(c.clone()))?;
    Ok(c)
}

fn gauge(registry: &Registry, name: &str, help: &str) -> Result<Gauge, MetricsError> {
    reg(registry, Gauge::new(name, help)?)
}

fn counter(registry: &Registry, name: &str, help: &str) -> Result<IntCounter, MetricsError> {
    reg(registry, IntCounter::new(name, help)?)
}

impl Metrics {
    /// Build the registry for a daemon cycling every `cycle_period`.
    ///
    /// The cycle-duration buckets are `cycle_period` x [`CYCLE_BUCKET_FACTORS`]; every
    /// input signal's invalid-input counter starts at 0; the mode starts at `off`. The
    /// fault reasons are the caller's ([`Metrics::declare_fault_reasons`]).
    pub fn new(cycle_period: Duration) -> Result<Self, MetricsError> {
        let period_s = cycle_period.as_secs_f64();
        if !(period_s > 0.0 && period_s.is_finite()) {
            return Err(MetricsError::InvalidCyclePeriod(cycle_period));
        }
        let registry = Registry::new();

        let build_info = reg(
            &registry,
            IntGaugeVec::new(
                Opts::new(
                    "antisway_build_info",
                    "Build information; the value is always 1.",
                ),
                &["version"],
            )?,
        )?;
        build_info
            .with_label_values(&[env!("CARGO_PKG_VERSION")])
            .set(1);

        let cycle_period_gauge = gauge(
            &registry,
            "antisway_cycle_period_seconds",
            "Configured control cycle period.",
        )?;
        cycle_period_gauge.set(period_s);

        let buckets = CYCLE_BUCKET_FACTORS.iter().map(|f| f * period_s).collect();
        let cycle_duration = reg(
            &registry,
            Histogram::with_opts(
                HistogramOpts::new(
                    "antisway_cycle_duration_seconds",
                    "Control cycle duration from PLC read start to command write end.",
                )
                .buckets(buckets),
            )?,
        )?;

        let modbus_requests_vec = reg(
            &registry,
            IntCounterVec::new(
                Opts::new(
                    "antisway_modbus_requests_total",
                    "Modbus TCP transactions attempted, by direction.",
                ),
                &["op"],
            )?,
        )?;
        let op = |o: ModbusOp| modbus_requests_vec.with_label_values(&[o.as_str()]);
        let modbus_requests = OpCounters {
            read: op(ModbusOp::Read),
            write: op(ModbusOp::Write),
        };

        let modbus_errors_vec = reg(
            &registry,
            IntCounterVec::new(
                Opts::new(
                    "antisway_modbus_errors_total",
                    "Failed Modbus TCP transactions, by failure kind.",
                ),
                &["kind"],
            )?,
        )?;
        let kind = |k: ModbusErrorKind| modbus_errors_vec.with_label_values(&[k.as_str()]);
        let modbus_errors = ErrorCounters {
            timeout: kind(ModbusErrorKind::Timeout),
            transport: kind(ModbusErrorKind::Transport),
            protocol: kind(ModbusErrorKind::Protocol),
            exception: kind(ModbusErrorKind::Exception),
            decode: kind(ModbusErrorKind::Decode),
        };

        let invalid_vec = reg(
            &registry,
            IntCounterVec::new(
                Opts::new(
                    "antisway_invalid_inputs_total",
                    "Cycles in which a PLC input failed validation, by signal.",
                ),
                &["signal"],
            )?,
        )?;
        let mut invalid_inputs = SignalCounters(Default::default());
        for signal in Signal::inputs() {
            if let Some(slot) = invalid_inputs.0.get_mut(signal as usize) {
                *slot = Some(invalid_vec.with_label_values(&[signal.name()]));
            }
        }

        let inconsistent_vec = reg(
            &registry,
            IntCounterVec::new(
                Opts::new(
                    "antisway_inconsistent_inputs_total",
                    "Cycles in which a PLC input disagreed with the others or with the model, by signal.",
                ),
                &["signal"],
            )?,
        )?;
        let mut inconsistent_inputs = SignalCounters(Default::default());
        for signal in Signal::inputs() {
            if let Some(slot) = inconsistent_inputs.0.get_mut(signal as usize) {
                *slot = Some(inconsistent_vec.with_label_values(&[signal.name()]));
            }
        }
        let target_refusals = reg(
            &registry,
            IntCounterVec::new(
                Opts::new(
                    "antisway_target_refusals_total",
                    "Positioning targets refused (status bit 10), by reason; one per refusal, not per cycle.",
                ),
                &["reason"],
            )?,
        )?;
        let path_refusals = reg(
            &registry,
            IntCounterVec::new(
                Opts::new(
                    "antisway_path_refusals_total",
                    "Path-mode refusals and stops (status bit 15), by reason; one per episode, not per cycle.",
                ),
                &["reason"],
            )?,
        )?;
        let path_state = reg(
            &registry,
            IntGauge::new(
                "antisway_path_state",
                "Path mode: 0 off, 1 waiting, 2 planning, 3 running, 4 stopping, 5 done, 6 held (refused).",
            )?,
        )?;
        let hoist_speed_command = gauge(
            &registry,
            "antisway_hoist_speed_command_meters_per_second",
            "Hoist speed command written (path mode; + = lowering; 0 outside path mode).",
        )?;

        let mode_vec = reg(
            &registry,
            IntGaugeVec::new(
                Opts::new(
                    "antisway_mode",
                    "Operating mode as a state set: 1 for the current mode, 0 for the others.",
                ),
                &["mode"],
            )?,
        )?;
        let m = |mode: Mode| mode_vec.with_label_values(&[mode.as_str()]);
        let mode = ModeGauges {
            off: m(Mode::Off),
            shadow: m(Mode::Shadow),
            active: m(Mode::Active),
            fault: m(Mode::Fault),
        };
        mode.set(Mode::Off);

        let faults = reg(
            &registry,
            IntCounterVec::new(
                Opts::new(
                    "antisway_faults_total",
                    "Transitions into FAULT mode, by reason.",
                ),
                &["reason"],
            )?,
        )?;

        let nan_gauge = |name: &str, help: &str| -> Result<Gauge, MetricsError> {
            let g = gauge(&registry, name, help)?;
            // NaN until the first good cycle: "no value yet", never a plausible-looking 0.
            g.set(f64::NAN);
            Ok(g)
        };

        let process = ProcessMetrics::register(&registry)?;

        let status_vec = reg(
            &registry,
            IntGaugeVec::new(
                Opts::new(
                    "antisway_status_bit",
                    "The status word written to the PLC, one gauge per bit: 1 while set.",
                ),
                &["bit"],
            )?,
        )?;
        let status_bits = STATUS_BITS.map(|(_, name)| status_vec.with_label_values(&[name]));

        Ok(Self {
            process,
            cycle_duration,
            cycles: counter(
                &registry,
                "antisway_cycles_total",
                "Completed control cycles.",
            )?,
            overruns: counter(
                &registry,
                "antisway_cycle_overruns_total",
                "Cycles whose work took longer than the cycle period.",
            )?,
            command_limited: counter(
                &registry,
                "antisway_command_limited_total",
                "Cycles whose written command was clamped to the command limits (any mode).",
            )?,
            skipped_ticks: counter(
                &registry,
                "antisway_skipped_ticks_total",
                "Cycle ticks skipped (not bunched) after an overrun or a stall.",
            )?,
            coasting: counter(
                &registry,
                "antisway_coasting_cycles_total",
                "Cycles coasted on the model through a late or missing PLC read (status bit 11).",
            )?,
            log_dropped: counter(
                &registry,
                "antisway_log_events_dropped_total",
                "Log events of the control cycle dropped because the log queue was full.",
            )?,
            modbus_requests,
            modbus_errors,
            reconnects: counter(
                &registry,
                "antisway_plc_reconnects_total",
                "Successful reconnections to the PLC after a lost connection.",
            )?,
            plc_connected: reg(
                &registry,
                IntGauge::new(
                    "antisway_plc_connected",
                    "1 while the Modbus TCP connection to the PLC is up, else 0.",
                )?,
            )?,
            frequency: nan_gauge(
                "antisway_sway_frequency_hertz",
                "Sway frequency in use by the controller (Eq. 47 elastic cable, unless configured to Eq. 1).",
            )?,
            rigid_frequency: nan_gauge(
                "antisway_sway_frequency_rigid_hertz",
                "Rigid-link pendulum frequency (Eq. 1) at the same cable length, for comparison.",
            )?,
            period: nan_gauge(
                "antisway_sway_period_seconds",
                "Sway period in use, 1 / antisway_sway_frequency_hertz.",
            )?,
            sway_angle: nan_gauge(
                "antisway_sway_angle_radians",
                "Sway angle in use (measured by the sway sensor or estimated).",
            )?,
            command: nan_gauge(
                "antisway_command_acceleration_meters_per_second_squared",
                "Trolley acceleration command written to the PLC.",
            )?,
            operator_demand: nan_gauge(
                "antisway_operator_demand_meters_per_second_squared",
                "Operator trolley acceleration demand read from the PLC.",
            )?,
            hoist_length: nan_gauge(
                "antisway_hoist_length_meters",
                "Hoist (unstretched cable) length read from the PLC.",
            )?,
            mass: nan_gauge(
                "antisway_load_mass_grams",
                "Suspended mass from the load cell (grams: the Prometheus base unit for mass).",
            )?,
            trolley_position: nan_gauge(
                "antisway_trolley_position_meters",
                "Trolley position read from the PLC.",
            )?,
            trolley_velocity: nan_gauge(
                "antisway_trolley_velocity_meters_per_second",
                "Trolley velocity read from the PLC.",
            )?,
            payload_offset: nan_gauge(
                "antisway_payload_offset_meters",
                "Payload offset from below the trolley: L_e * sway angle, L_e = g / w^2 of the frequency in use.",
            )?,
            status_bits,
            mode,
            faults,
            invalid_inputs,
            inconsistent_inputs,
            target_refusals,
            path_refusals,
            path_state,
            hoist_speed_command,
            registry,
        })
    }

    /// Publish one completed cycle: histogram, cycle counter, every signal gauge and the mode.
    /// Atomic stores only.
    pub fn observe_cycle(&self, s: &CycleSample) {
        self.cycle_duration.observe(s.duration.as_secs_f64());
        self.cycles.inc();
        self.trolley_position.set(s.trolley_position);
        self.trolley_velocity.set(s.trolley_velocity);
        self.hoist_length.set(s.hoist_length);
        // Prometheus' base unit for mass is the gram (promtool lints `_kilograms`).
        self.mass.set(s.mass * 1000.0);
        self.operator_demand.set(s.operator_demand);
        self.command.set(s.command);
        self.sway_angle.set(s.sway_angle);
        self.set_frequency(s.frequency_hz, s.rigid_frequency_hz);
        self.mode.set(s.mode);
    }

    /// The payload offset L_e phi [m] (NaN when the controller did not run).
    pub fn set_payload_offset(&self, meters: f64) {
        self.payload_offset.set(meters);
    }

    /// The status word written this cycle, one gauge per bit of [`STATUS_BITS`].
    pub fn set_status_bits(&self, word: u16) {
        for (g, (mask, _)) in self.status_bits.iter().zip(STATUS_BITS) {
            g.set(i64::from(word & mask != 0));
        }
    }

    /// Set the frequency in use, its period, and the rigid Eq. 1 value beside it.
    /// A non-positive or non-finite frequency publishes a NaN period (no sway period exists).
    pub fn set_frequency(&self, frequency_hz: f64, rigid_frequency_hz: f64) {
        self.frequency.set(frequency_hz);
        self.rigid_frequency.set(rigid_frequency_hz);
        let period = if frequency_hz.is_finite() && frequency_hz > 0.0 {
            1.0 / frequency_hz
        } else {
            f64::NAN
        };
        self.period.set(period);
    }

    /// Set the mode state set (e.g. on a fault when no full cycle completed).
    pub fn set_mode(&self, mode: Mode) {
        self.mode.set(mode);
    }

    /// Count a cycle whose work exceeded the period.
    pub fn cycle_overrun(&self) {
        self.overruns.inc();
    }

    /// Count a cycle whose written command was clamped (status bit 6).
    pub fn command_limited(&self) {
        self.command_limited.inc();
    }

    /// Count one cycle coasted on the model (status bit 11).
    pub fn coasting_cycle(&self) {
        self.coasting.inc();
    }

    /// Count `n` log events dropped by the control cycle (queue full).
    pub fn log_events_dropped(&self, n: u64) {
        self.log_dropped.inc_by(n);
    }

    /// Count `n` ticks skipped by the scheduler.
    pub fn ticks_skipped(&self, n: u64) {
        self.skipped_ticks.inc_by(n);
    }

    /// Count one attempted Modbus transaction.
    pub fn modbus_request(&self, op: ModbusOp) {
        self.modbus_requests.get(op).inc();
    }

    /// Count one failed Modbus transaction.
    pub fn modbus_error(&self, kind: ModbusErrorKind) {
        self.modbus_errors.get(kind).inc();
    }

    /// Count a successful reconnection to the PLC (also sets `antisway_plc_connected` to 1).
    pub fn plc_reconnected(&self) {
        self.reconnects.inc();
        self.plc_connected.set(1);
    }

    /// Set `antisway_plc_connected`.
    pub fn set_plc_connected(&self, connected: bool) {
        self.plc_connected.set(i64::from(connected));
    }

    /// Count a cycle in which the value of input `signal` was not used as read (rejected,
    /// held, or faulted on). Output signals have no counter.
    pub fn invalid_input(&self, signal: Signal) {
        if let Some(c) = self.invalid_inputs.get(signal) {
            c.inc();
        }
    }

    /// Count a cycle in which input `signal` disagreed with the others or with the model.
    pub fn inconsistent_input(&self, signal: Signal) {
        if let Some(c) = self.inconsistent_inputs.get(signal) {
            c.inc();
        }
    }

    /// Creates `antisway_target_refusals_total{reason}` at 0 for each reason.
    pub fn declare_refusal_reasons<'a>(&self, reasons: impl IntoIterator<Item = &'a str>) {
        for reason in reasons {
            self.target_refusals.with_label_values(&[reason]);
        }
    }

    /// Creates `antisway_path_refusals_total{reason}` at 0 for each reason.
    pub fn declare_path_reasons<'a>(&self, reasons: impl IntoIterator<Item = &'a str>) {
        for reason in reasons {
            self.path_refusals.with_label_values(&[reason]);
        }
    }

    /// Count one path-mode refusal or stop (an episode, not a cycle).
    pub fn path_refused(&self, reason: &str) {
        self.path_refusals.with_label_values(&[reason]).inc();
    }

    /// Path mode's state code and the hoist speed command of a cycle.
    pub fn path(&self, state: u8, hoist_speed_command: f64) {
        self.path_state.set(i64::from(state));
        self.hoist_speed_command.set(hoist_speed_command);
    }

    /// Count one target refusal (a refusal event, not a cycle).
    pub fn target_refused(&self, reason: &str) {
        self.target_refusals.with_label_values(&[reason]).inc();
    }

    /// Creates `antisway_faults_total{reason}` at 0 for each reason, so that `rate()` and
    /// alerts work before the first fault (the daemon declares every label of its fault
    /// type at start).
    pub fn declare_fault_reasons<'a>(&self, reasons: impl IntoIterator<Item = &'a str>) {
        for reason in reasons {
            self.faults.with_label_values(&[reason]);
        }
    }

    /// Count a transition into FAULT for `reason` (snake_case, e.g. `plc_unreachable`).
    ///
    /// A declared reason's child exists; an undeclared one takes the registry's label lock
    /// once and is exported from then on.
    pub fn fault(&self, reason: &str) {
        self.faults.with_label_values(&[reason]).inc();
    }

    /// The underlying registry, to add collectors or gather in tests.
    pub fn registry(&self) -> &Registry {
        &self.registry
    }

    /// Number of completed cycles so far (the `antisway_cycles_total` value).
    pub fn cycles(&self) -> u64 {
        self.cycles.get()
    }

    /// Render every metric in the Prometheus text exposition format ([`CONTENT_TYPE`]),
    /// after re-reading the `process_*` values from `/proc/self`.
    pub fn encode(&self) -> String {
        self.process.refresh();
        let families = self.registry.gather();
        let mut buf = Vec::with_capacity(8 * 1024);
        // Cannot fail here: the registry prunes empty families, names were validated at
        // registration and the sink is an in-memory Vec. Should it ever fail, the scrape says
        // why in a comment line (valid exposition) instead of taking the daemon down.
        if let Err(e) = TextEncoder::new().encode(&families, &mut buf) {
            tracing::error!(error = %e, "encoding metrics failed");
            return format!("# antisway: encoding metrics failed: {e}\n");
        }
        String::from_utf8(buf).unwrap_or_else(|e| {
            tracing::error!(error = %e, "metrics encoding produced invalid UTF-8");
            String::from("# antisway: metrics encoding produced invalid UTF-8\n")
        })
    }
}

#[cfg(test)]
mod tests;
