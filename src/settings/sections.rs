//! The daemon's own settings sections: PLC connection, control cycle, telemetry, recorder,
//! with the bounds the daemon's fixed-size state is built to (the simulator's `[sim]` is in
//! `sim_section.rs`; the crane, controller and register-map sections belong to `model`,
//! `control` and `plc`).

use serde::{Deserialize, Serialize};

pub use crate::telemetry::LogFormat;

use super::error::Issues;
use crate::control::feedforward::operator_ramp::DriveRamp;
use crate::plc::{ProfileBlockSpec, RegisterMap};

/// Most reads the input-trust share window spans (1 s at 1 kHz):
/// `cycle.invalid_window_ms / cycle.period_ms` is kept within it, and
/// `daemon::trust_window::ShareWindow` is sized by it.
pub const MAX_WINDOW_READS: usize = 1024;

/// Most control-word changes per second `cycle.max_mode_changes_per_s` allows;
/// `daemon::trust_window::FlapWatch` keeps a ring of this many changes (plus one).
pub const MAX_CHANGES_PER_S: usize = 50;

/// `[plc]`: how to reach the PLC over Modbus TCP. The register layout is `[plc.map]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlcSettings {
    /// PLC Modbus TCP server, `ip:port`.
    pub address: String,
    /// TCP connect timeout [ms].
    pub connect_timeout_ms: f64,
    /// Timeout for each Modbus request [ms]; a timeout drops the connection and reconnects.
    pub request_timeout_ms: f64,
    /// First reconnect delay [ms]; doubles (with jitter) up to `backoff_max_ms`.
    pub backoff_min_ms: f64,
    /// Longest reconnect delay [ms].
    pub backoff_max_ms: f64,
    /// Connect attempts allowed in any 60 s window, 1..=600 (a PLC has few connection
    /// slots and may hold a dropped connection's slot for a while).
    pub max_reconnects_per_minute: u32,
    /// Identity check: the value the PLC's crane id register must hold, 1..=65535; 0 = no
    /// check. A PLC answering with another value is never written (FAULT `wrong_plc`).
    pub expected_crane_id: u32,
    /// Holding register of the crane id (u16, on the map's unit).
    pub crane_id_address: u16,
    /// `[plc.drive]`: the PLC's ramp on the joystick speed reference (the daemon models the
    /// operator's own motion with it).
    pub drive: DriveRamp,
    /// `[plc.map]`: where every signal lives (unit id, register kind, address, type, word
    /// order, scale, offset). A `[plc.map]` in a settings file replaces the default map as a
    /// whole (so a signal can be left out, e.g. no sway sensor).
    pub map: RegisterMap,
    /// `[plc.profile]`: where path mode's obstacle profile block lives (`path.bins`
    /// values; read only while path mode is requested).
    pub profile: ProfileBlockSpec,
}

impl Default for PlcSettings {
    fn default() -> Self {
        Self {
            address: "127.0.0.1:5020".into(),
            connect_timeout_ms: 200.0,
            request_timeout_ms: 50.0,
            backoff_min_ms: 50.0,
            backoff_max_ms: 1000.0,
            max_reconnects_per_minute: 12,
            expected_crane_id: 0,
            crane_id_address: 22,
            drive: DriveRamp::default(),
            map: RegisterMap::default(),
            profile: ProfileBlockSpec::default(),
        }
    }
}

impl PlcSettings {
    pub(crate) fn check(&self, issues: &mut Issues) {
        issues.socket_addr("plc.address", &self.address);
        issues.range(
            "plc.connect_timeout_ms",
            self.connect_timeout_ms,
            1.0,
            60_000.0,
        );
        issues.range(
            "plc.request_timeout_ms",
            self.request_timeout_ms,
            1.0,
            60_000.0,
        );
        issues.range("plc.backoff_min_ms", self.backoff_min_ms, 1.0, 600_000.0);
        issues.range("plc.backoff_max_ms", self.backoff_max_ms, 1.0, 600_000.0);
        if !(1..=600).contains(&self.max_reconnects_per_minute) {
            issues.push(
                "plc.max_reconnects_per_minute",
                format!(
                    "must be between 1 and 600, got {}",
                    self.max_reconnects_per_minute
                ),
            );
        }
        if self.expected_crane_id > u32::from(u16::MAX) {
            issues.push(
                "plc.expected_crane_id",
                format!(
                    "must be 0 (no check) or 1..=65535 (a u16 register), got {}",
                    self.expected_crane_id
                ),
            );
        }
        if self.backoff_min_ms > self.backoff_max_ms {
            issues.push(
                "plc.backoff_max_ms",
                format!(
                    "must be >= plc.backoff_min_ms ({}), got {}",
                    self.backoff_min_ms, self.backoff_max_ms
                ),
            );
        }
        if let Err((key, requirement, value)) = self.drive.check() {
            issues.push(key, format!("must be {requirement}, got {value}"));
        }
        if let Err(e) = self.map.validate() {
            // MapError messages start with the full key (`plc.map.<signal>...`).
            let msg = e.to_string();
            let (key, rest) = match msg.split_once(": ") {
                Some((k, r)) if k.starts_with("plc.map") && !k.contains(' ') => {
                    (k.to_string(), r.to_string())
                }
                _ => ("plc.map".to_string(), msg.clone()),
            };
            issues.push(key, rest);
        }
    }
}

/// `[cycle]`: the control cycle and its input-trust bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CycleSettings {
    /// Control cycle period [ms]; 1 ms (1 kHz) to 1000 ms.
    pub period_ms: f64,
    /// Time to live of a PLC read [ms]: a read older than this when the command would be
    /// written is never acted on (bypass + stale bit).
    pub max_input_age_ms: f64,
    /// The PLC heartbeat may stay unchanged this long [ms] before the PLC is considered hung.
    pub heartbeat_timeout_ms: f64,
    /// How long the inputs must stay good before FAULT is left [ms] (hysteresis against
    /// flapping; time, not cycles, so it means the same at every period).
    pub recovery_ms: f64,
    /// Deprecated (the hysteresis used to count cycles): when set, the hysteresis is
    /// `recovery_cycles x period_ms` and `recovery_ms` is ignored. Old files keep working.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovery_cycles: Option<u32>,
    /// Longest time [ms] the controller coasts on its model through late or missing reads
    /// (status bit 11) before FAULT; 0 = never coast. At most `max_input_age_ms`: the last
    /// good read is never used past its time to live.
    pub max_coast_ms: f64,
    /// SCHED_FIFO priority of the cycle thread, 1..99; 0 = normal scheduling.
    pub realtime_priority: u8,
    /// CPUs the cycle thread may run on (e.g. `[1]`); empty = any.
    pub cpu_affinity: Vec<usize>,
    /// Lock the process's memory (`mlockall`) so the cycle never waits on a page fault.
    pub lock_memory: bool,
    /// Crane seconds per wall-clock second as seen by the controller. ONLY for running
    /// against the simulator at `--speed N` (set it to N); always 1 on a real crane.
    pub time_scale: f64,
    /// More control-word changes than this within one second is mode flapping: FAULT
    /// `mode_flapping` (bypass) until the word has been steady for `mode_steady_ms`.
    pub max_mode_changes_per_s: u32,
    /// How long the control word must stay unchanged to end mode flapping [ms].
    pub mode_steady_ms: f64,
    /// Window over which the share of unusable readings of a signal is judged [ms].
    pub invalid_window_ms: f64,
    /// More than this share of unusable readings within `invalid_window_ms` is a FAULT
    /// (load cell) or no sensor (sway sensor), even when no two are consecutive.
    pub max_invalid_share: f64,
}

impl Default for CycleSettings {
    fn default() -> Self {
        Self {
            period_ms: 10.0,
            max_input_age_ms: 50.0,
            heartbeat_timeout_ms: 500.0,
            recovery_ms: 200.0,
            recovery_cycles: None,
            max_coast_ms: 50.0,
            realtime_priority: 0,
            cpu_affinity: Vec::new(),
            lock_memory: false,
            time_scale: 1.0,
            max_mode_changes_per_s: 4,
            mode_steady_ms: 1000.0,
            invalid_window_ms: 1000.0,
            max_invalid_share: 0.5,
        }
    }
}

impl CycleSettings {
    /// The cycle period in wall-clock seconds (`period_ms`): what the ticker waits.
    pub fn wall_period_s(&self) -> f64 {
        self.period_ms / 1000.0
    }

    /// The cycle period as a `Duration` of wall-clock time (0 if the setting is not a
    /// positive finite number; validated settings never are).
    pub fn wall_period(&self) -> std::time::Duration {
        std::time::Duration::try_from_secs_f64(self.wall_period_s()).unwrap_or_default()
    }

    /// The cycle period in crane seconds: `period_ms` x `time_scale` (the controller's
    /// dt; equal to the wall period on a real crane, where `time_scale` is 1).
    pub fn crane_period_s(&self) -> f64 {
        self.wall_period_s() * self.time_scale
    }

    pub(crate) fn check(&self, issues: &mut Issues) {
        issues.range("cycle.period_ms", self.period_ms, 1.0, 1000.0);
        issues.range(
            "cycle.max_input_age_ms",
            self.max_input_age_ms,
            0.1,
            10_000.0,
        );
        issues.range(
            "cycle.heartbeat_timeout_ms",
            self.heartbeat_timeout_ms,
            1.0,
            60_000.0,
        );
        if self.period_ms.is_finite()
            && self.heartbeat_timeout_ms.is_finite()
            && self.heartbeat_timeout_ms < 2.0 * self.period_ms
        {
            issues.push(
                "cycle.heartbeat_timeout_ms",
                format!(
                    "must be at least two cycle periods (2 x cycle.period_ms = {} ms), got {}",
                    2.0 * self.period_ms,
                    self.heartbeat_timeout_ms
                ),
            );
        }
        issues.range("cycle.time_scale", self.time_scale, 1.0, 100.0);
        if self.period_ms.is_finite()
            && self.time_scale.is_finite()
            && self.period_ms * self.time_scale > 1000.0
        {
            issues.push(
                "cycle.time_scale",
                format!(
                    "cycle.period_ms x cycle.time_scale must be <= 1000 ms of crane time, got {}",
                    self.period_ms * self.time_scale
                ),
            );
        }
        if let Some(n) = self.recovery_cycles {
            if n == 0 || n > 100_000 {
                issues.push(
                    "cycle.recovery_cycles",
                    format!("must be between 1 and 100000, got {n}"),
                );
            }
        }
        issues.range("cycle.recovery_ms", self.recovery_ms, 0.0, 600_000.0);
        issues.range("cycle.max_coast_ms", self.max_coast_ms, 0.0, 10_000.0);
        if self.max_coast_ms.is_finite()
            && self.max_input_age_ms.is_finite()
            && self.max_coast_ms > self.max_input_age_ms
        {
            issues.push(
                "cycle.max_coast_ms",
                format!(
                    "must be <= cycle.max_input_age_ms ({} ms): the last good read is never used past its time to live, got {}",
                    self.max_input_age_ms, self.max_coast_ms
                ),
            );
        }
        if self.realtime_priority > 99 {
            issues.push(
                "cycle.realtime_priority",
                format!(
                    "must be 0 (normal scheduling) or a SCHED_FIFO priority 1..99, got {}",
                    self.realtime_priority
                ),
            );
        }
        let cpus = std::thread::available_parallelism().map_or(1024, |n| n.get().max(1024));
        for &cpu in &self.cpu_affinity {
            if cpu >= cpus {
                issues.push(
                    "cycle.cpu_affinity",
                    format!("CPU {cpu} is not a CPU number (0..{})", cpus - 1),
                );
            }
        }
        self.check_trust_window(issues);
    }

    /// The keys of the input-trust windows (`daemon::trust_window`, sized by the bounds above).
    fn check_trust_window(&self, issues: &mut Issues) {
        let max_changes = MAX_CHANGES_PER_S;
        if self.max_mode_changes_per_s == 0
            || usize::try_from(self.max_mode_changes_per_s).map_or(true, |n| n > max_changes)
        {
            issues.push(
                "cycle.max_mode_changes_per_s",
                format!(
                    "must be between 1 and {max_changes}, got {}",
                    self.max_mode_changes_per_s
                ),
            );
        }
        issues.range("cycle.mode_steady_ms", self.mode_steady_ms, 0.0, 600_000.0);
        issues.range("cycle.max_invalid_share", self.max_invalid_share, 0.01, 1.0);
        issues.range(
            "cycle.invalid_window_ms",
            self.invalid_window_ms,
            10.0,
            60_000.0,
        );
        let reads = MAX_WINDOW_READS as f64;
        if self.invalid_window_ms.is_finite()
            && self.period_ms.is_finite()
            && self.period_ms > 0.0
            && self.invalid_window_ms / self.period_ms > reads
        {
            issues.push(
                "cycle.invalid_window_ms",
                format!(
                    "must span at most {reads} cycles (cycle.period_ms = {} ms), got {}",
                    self.period_ms, self.invalid_window_ms
                ),
            );
        }
    }

    /// Reads in the invalid-share window (`invalid_window_ms / period_ms`, at least 1).
    pub fn invalid_window_reads(&self) -> usize {
        let n = (self.invalid_window_ms / self.period_ms).round();
        if n.is_finite() && n >= 1.0 {
            n as usize
        } else {
            1
        }
    }

    /// The recovery hysteresis [s]: `recovery_ms`, or the deprecated `recovery_cycles`
    /// periods when that key is set.
    pub fn recovery_s(&self) -> f64 {
        match self.recovery_cycles {
            Some(n) => f64::from(n) * self.wall_period_s(),
            None => self.recovery_ms / 1000.0,
        }
    }
}

/// `[telemetry]`: Prometheus/health HTTP endpoint and logging.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TelemetrySettings {
    /// HTTP bind address for `/metrics`, `/healthz`, `/readyz`, `ip:port`.
    pub bind: String,
    /// `text` or `json`.
    pub log_format: LogFormat,
    /// `RUST_LOG`-style filter (`info`, `antisway=debug,warn`); `RUST_LOG` overrides it.
    pub log_level: String,
    /// Shortest interval between two systemd `STATUS=` updates [ms].
    pub status_interval_ms: f64,
    /// Most HTTP connections open at once; at the cap the oldest idle one (no complete
    /// request yet) is closed for a new one, and a new one is refused only when all are
    /// busy. Capped further at start so that at least half of the file-descriptor limit
    /// stays free for the PLC link.
    pub max_connections: u32,
    /// Most HTTP connections open at once from one peer address, 1..=4096 (at most
    /// `max_connections`); at it, that peer's oldest idle connection makes room.
    pub max_connections_per_peer: u32,
    /// A client must send its whole request header within this time [ms], else the
    /// connection is closed (slowloris); also the longest a connection may sit idle.
    pub header_timeout_ms: f64,
}

impl Default for TelemetrySettings {
    fn default() -> Self {
        Self {
            bind: "127.0.0.1:9187".into(),
            log_format: LogFormat::Text,
            log_level: "info".into(),
            status_interval_ms: 1000.0,
            max_connections: 256,
            max_connections_per_peer: 128,
            header_timeout_ms: 2000.0,
        }
    }
}

impl TelemetrySettings {
    pub(crate) fn check(&self, issues: &mut Issues) {
        issues.socket_addr("telemetry.bind", &self.bind);
        if let Err(e) = tracing_subscriber::EnvFilter::try_new(&self.log_level) {
            issues.push(
                "telemetry.log_level",
                format!("not a valid filter ({e}); use e.g. \"info\" or \"antisway=debug,warn\""),
            );
        }
        issues.range(
            "telemetry.status_interval_ms",
            self.status_interval_ms,
            10.0,
            3_600_000.0,
        );
        if self.max_connections == 0 || self.max_connections > 4096 {
            issues.push(
                "telemetry.max_connections",
                format!("must be between 1 and 4096, got {}", self.max_connections),
            );
        }
        if self.max_connections_per_peer == 0 || self.max_connections_per_peer > 4096 {
            issues.push(
                "telemetry.max_connections_per_peer",
                format!(
                    "must be between 1 and 4096, got {}",
                    self.max_connections_per_peer
                ),
            );
        }
        issues.range(
            "telemetry.header_timeout_ms",
            self.header_timeout_ms,
            10.0,
            60_000.0,
        );
    }

    /// The HTTP server's limits.
    pub fn http_limits(&self) -> crate::telemetry::HttpLimits {
        crate::telemetry::HttpLimits {
            max_connections: self.max_connections as usize,
            max_connections_per_peer: self.max_connections_per_peer as usize,
            header_timeout: std::time::Duration::from_secs_f64(
                self.header_timeout_ms.max(10.0) / 1000.0,
            ),
        }
    }
}

/// `[recorder]`: the flight recorder (every cycle in a ring, written on FAULT, SIGUSR1, or
/// continuously; docs/commissioning.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecorderSettings {
    /// Crane time the ring holds [s]; 0 turns the recorder off.
    pub seconds: f64,
    /// Directory for the recording files (created if missing).
    pub dir: String,
    /// Write every cycle to rotating files as well (for commissioning: `antisway calibrate`).
    pub continuous: bool,
    /// Size of one continuous file before the next one is started [MB].
    pub file_max_mb: f64,
    /// Files kept of each kind (continuous files; FAULT and requested dumps); the oldest of
    /// the kind is deleted beyond this.
    pub max_files: u32,
}

impl Default for RecorderSettings {
    fn default() -> Self {
        Self {
            seconds: 120.0,
            dir: "/var/lib/antisway/recordings".into(),
            continuous: false,
            file_max_mb: 16.0,
            max_files: 16,
        }
    }
}

impl RecorderSettings {
    pub(crate) fn check(&self, issues: &mut Issues) {
        issues.range("recorder.seconds", self.seconds, 0.0, 3600.0);
        if self.dir.trim().is_empty() {
            issues.push("recorder.dir", "must name a directory");
        }
        issues.range("recorder.file_max_mb", self.file_max_mb, 0.1, 4096.0);
        issues.range(
            "recorder.max_files",
            f64::from(self.max_files),
            1.0,
            10_000.0,
        );
    }
}
