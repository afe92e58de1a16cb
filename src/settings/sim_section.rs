//! `[sim]`: settings of the simulated crane PLC (`antisway sim`, `antisway demo`).
//!
//! ```toml
//! [sim]
//! bind = "127.0.0.1:5020"   # Modbus TCP listen address (port 0: any free port)
//! speed = 1.0               # crane time per wall-clock time (10 = ten times faster)
//! scenario_file = ""        # operator program (scenario TOML); "" = built-in container cycle
//! watchdog_ms = 100.0       # daemon-heartbeat watchdog [ms of WALL time]
//! scan_ms = 10.0            # PLC scan period [ms of CRANE time]
//! control_word = 1          # PLC control word at start: bit0 enable request, bit1 shadow
//! # operator_demand = 0.0   # fixed trolley demand [m/s^2] instead of the scenario's program
//! # command_limit = 1.0     # largest |command| forwarded [m/s^2]; default: drive limit
//! # sensor_present = false  # override the scenario's sway sensor
//! max_lag_ms = 100.0        # catch-up bound [ms of wall time] before crane time slips
//! panel_address = 200       # sim-only holding registers (control word, fault injection)
//! truth_address = 300       # sim-only input registers (true sway, drive source, ...)
//! idle_timeout_ms = 10000.0 # a client with no request for this long is closed [ms wall]
//! max_clients_per_peer = 16 # connections one IP address may hold at once
//! ```
//!
//! The plain record and its range checks live in the settings tree, below the simulator:
//! the tree is loaded and checked without it, and the simulator (`sim::plc`) imports the
//! record. What only the simulator can check, the scenario file, it checks itself
//! (`sim::plc::sim_config::check_scenario_file`, handed to `settings::load_with` by the CLI).

use std::net::SocketAddr;

use serde::{Deserialize, Serialize};

use super::error::SettingIssue;
use crate::control::feedforward::operator_ramp::OperatorInterface;

/// Most client connections served at once. When all are taken, a new client closes the
/// least useful one (see `sim::plc::server`'s `Clients::admit`), so a real client always gets in.
pub const MAX_CLIENTS: u64 = 64;

/// `[sim]` settings. Every key has a default; unknown keys are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimSettings {
    /// Modbus TCP bind address, `ip:port`; port 0 picks a free port (tests).
    pub bind: String,
    /// Crane time per wall-clock time, 0.01 ..= 100.
    pub speed: f64,
    /// Scenario TOML whose crane, payload, drives, sensors and operator program the sim
    /// runs; empty = the built-in repeating container cycle.
    pub scenario_file: String,
    /// The PLC stops forwarding the daemon's command when the daemon heartbeat has not
    /// changed for this long [ms of wall time, the daemon's time base]. On the crane clock
    /// that is `watchdog_ms * speed`. 1 ..= 60000.
    pub watchdog_ms: f64,
    /// PLC scan period [ms of crane time]: the registers are refreshed, the PLC heartbeat
    /// incremented and the forwarding decided once per scan. 1 ..= 100, a whole number of
    /// 1 ms physics steps; keep it a divisor of the scenario's `operator.time_quantum`
    /// (10 ms) so every operator phase change falls on a scan.
    pub scan_ms: f64,
    /// The PLC control word at start (bit 0 anti-sway enable request, bit 1 shadow-only
    /// request). Changeable at run time through the operator panel register.
    pub control_word: u16,
    /// A fixed operator trolley demand [m/s^2] replacing the scenario's program (no
    /// travel, hoist or load changes: a parked crane with this demand). None = the scenario.
    pub operator_demand: Option<f64>,
    /// Commands with |a| above this are refused [m/s^2]; None = the scenario's
    /// `trolley.max_acceleration`.
    pub command_limit: Option<f64>,
    /// Override the scenario's `sensor.present`.
    pub sensor_present: Option<bool>,
    /// How far the plant may fall behind the wall clock before crane time slips instead
    /// of catching up in one burst [ms of wall time], 1 ..= 10000.
    pub max_lag_ms: f64,
    /// First of the sim-only operator-panel holding registers (2 registers).
    pub panel_address: u16,
    /// First of the sim-only truth input registers (see `docs/sim.md`).
    pub truth_address: u16,
    /// Override the scenario's `operator.interface`: `speed_reference` (the joystick gives
    /// a speed, the PLC ramps it) or `acceleration` (a PLC with only an acceleration
    /// demand: the PLC publishes no speed reference and drives the raw demand in bypass).
    pub operator_interface: Option<OperatorInterface>,
    /// Gain of the PLC's trolley speed loop in bypass [1/s], in (0, 50]: the drive gets the
    /// ramp's acceleration plus this times (ramp speed - trolley speed).
    pub speed_loop_gain: f64,
    /// How the PLC's own positioning move drives when it takes a move back from the
    /// daemon mid-way: `schedule` (the operator program's acceleration schedule, timed
    /// from the travel's start, open loop) or `from_state` (a move to the target from the
    /// state it is handed, on the braking curve, as a real PLC's positioning does).
    pub plc_positioning: PlcPositioning,
    /// A client connection that has sent no complete request for this long is closed [ms
    /// of wall time], 100 ..= 3600000. Idle and byte-dripping clients cannot hold the
    /// server's connection slots for ever.
    pub idle_timeout_ms: f64,
    /// Connections one IP address may hold at once, 1 ..= 64 (the server's total). A peer
    /// at its cap that connects again closes its own least useful connection (one that
    /// never sent a request first, else the one idle longest), never another peer's.
    pub max_clients_per_peer: u32,
}

/// `sim.plc_positioning`: the simulated PLC's positioning when a move is handed back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlcPositioning {
    /// The operator program's schedule, timed from the travel's start (open loop).
    #[default]
    Schedule,
    /// A move to the target from the state the PLC is handed (closed loop).
    FromState,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            bind: "127.0.0.1:5020".into(),
            speed: 1.0,
            scenario_file: String::new(),
            watchdog_ms: 100.0,
            scan_ms: 10.0,
            control_word: 1,
            operator_demand: None,
            command_limit: None,
            sensor_present: None,
            max_lag_ms: 100.0,
            panel_address: 200,
            truth_address: 300,
            operator_interface: None,
            speed_loop_gain: 2.0,
            plc_positioning: PlcPositioning::Schedule,
            idle_timeout_ms: 10_000.0,
            max_clients_per_peer: 16,
        }
    }
}

fn bad(key: &str, message: impl Into<String>) -> SettingIssue {
    SettingIssue::new(format!("sim.{key}"), message)
}

fn range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), SettingIssue> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(bad(key, format!("{v} is out of range: use {lo} ..= {hi}")))
    }
}

impl SimSettings {
    /// Checks every value; the error names the key (`sim.speed`, ...). The first problem
    /// only (the simulator turns it into its `SimError::Setting`).
    pub fn validate(&self) -> Result<(), SettingIssue> {
        self.bind_addr()?;
        range("speed", self.speed, 0.01, 100.0)?;
        range("watchdog_ms", self.watchdog_ms, 1.0, 60_000.0)?;
        range("scan_ms", self.scan_ms, 1.0, 100.0)?;
        if self.scan_ms.fract() != 0.0 {
            return Err(bad(
                "scan_ms",
                format!(
                    "{} is not a whole number of 1 ms physics steps",
                    self.scan_ms
                ),
            ));
        }
        if let Some(a) = self.operator_demand {
            range("operator_demand", a, -10.0, 10.0)?;
        }
        if let Some(l) = self.command_limit {
            range("command_limit", l, 0.0, 10.0)?;
        }
        range("max_lag_ms", self.max_lag_ms, 1.0, 10_000.0)?;
        range("idle_timeout_ms", self.idle_timeout_ms, 100.0, 3_600_000.0)?;
        if !(1..=MAX_CLIENTS).contains(&u64::from(self.max_clients_per_peer)) {
            return Err(bad(
                "max_clients_per_peer",
                format!(
                    "{} is out of range: use 1 ..= {} (the server's connection total)",
                    self.max_clients_per_peer, MAX_CLIENTS
                ),
            ));
        }
        if !(self.speed_loop_gain.is_finite()
            && self.speed_loop_gain > 0.0
            && self.speed_loop_gain <= 50.0)
        {
            return Err(bad(
                "speed_loop_gain",
                format!("{} is out of range: use (0, 50] 1/s", self.speed_loop_gain),
            ));
        }
        Ok(())
    }

    /// The parsed bind address.
    pub fn bind_addr(&self) -> Result<SocketAddr, SettingIssue> {
        self.bind.parse().map_err(|e| {
            bad(
                "bind",
                format!("{:?} is not an ip:port address ({e})", self.bind),
            )
        })
    }

    /// The watchdog on the crane clock [s].
    pub fn watchdog_crane_seconds(&self) -> f64 {
        self.watchdog_ms * self.speed / 1000.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let s = SimSettings::default();
        s.validate().unwrap();
        let text = toml::to_string(&s).unwrap();
        let back: SimSettings = toml::from_str(&text).unwrap();
        assert_eq!(back, s);
        assert!((s.watchdog_crane_seconds() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn watchdog_scales_with_speed() {
        let s = SimSettings {
            speed: 10.0,
            ..SimSettings::default()
        };
        assert!((s.watchdog_crane_seconds() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases = [
            ("bind = \"localhost\"", "sim.bind"),
            ("speed = 0.0", "sim.speed"),
            ("speed = 1000.0", "sim.speed"),
            ("watchdog_ms = 0.5", "sim.watchdog_ms"),
            ("scan_ms = 2.5", "sim.scan_ms"),
            ("operator_demand = nan", "sim.operator_demand"),
            ("command_limit = -1.0", "sim.command_limit"),
            ("max_lag_ms = 0.0", "sim.max_lag_ms"),
            ("idle_timeout_ms = 10.0", "sim.idle_timeout_ms"),
            ("max_clients_per_peer = 0", "sim.max_clients_per_peer"),
            ("max_clients_per_peer = 65", "sim.max_clients_per_peer"),
        ];
        for (text, key) in cases {
            let s: SimSettings = toml::from_str(text).unwrap();
            let e = s.validate().unwrap_err().to_string();
            assert!(e.starts_with(key), "{text}: {e}");
        }
        let e = toml::from_str::<SimSettings>("sped = 2.0").unwrap_err();
        assert!(e.to_string().contains("sped"), "{e}");
    }
}
