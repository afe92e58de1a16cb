//! Layered settings for `antisway run`, `antisway sim` and `antisway demo`.
//!
//! Layers, later ones win: built-in defaults -> one TOML file (`--config FILE`, else
//! `/etc/antisway/antisway.toml` if present, else `config/default.toml` if present) ->
//! environment variables `ANTISWAY__SECTION__KEY` (double underscore between levels, e.g.
//! `ANTISWAY__CYCLE__PERIOD_MS=5`, `ANTISWAY__PLC__MAP__MASS__ADDRESS=20`). Every other
//! `ANTISWAY_*` variable (`ANTISWAY_CYCLE_PERIOD_MS`, one underscore) is an error naming the
//! variable, with the spelling that would work: the prefix is reserved for settings.
//!
//! Unknown keys are rejected (a typo must not silently fall back to a default), and every
//! validation problem names its key, so the daemon can refuse to start with a message the
//! integrator can act on.
//!
//! The tree sits below the daemon and the simulator: it holds their section records and
//! the bounds on them, and imports only the owners of the other sections (`model`,
//! `control`, `plc`, `telemetry`). The one check only the simulator can make, that
//! `sim.scenario_file` is a scenario, is handed in ([`load_with`], [`Check`]).

pub mod cross;
pub mod error;
mod limits;
pub mod sections;
pub mod sim_section;
mod typed;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use config::{Config, File, FileFormat};
use serde::{Deserialize, Serialize};

use crate::control::path::{PathSettings, ProfileSource};
use crate::control::{ControlError, Controller, ControllerSettings};
use crate::model::CraneParams;

pub use error::{Issues, SettingIssue, SettingsError};
pub use sections::{CycleSettings, LogFormat, PlcSettings, RecorderSettings, TelemetrySettings};
pub use sim_section::{PlcPositioning, SimSettings};

/// Prefix of the environment overrides.
pub const ENV_PREFIX: &str = "ANTISWAY";
/// The system-wide settings file, used when `--config` is not given and it exists.
pub const SYSTEM_FILE: &str = "/etc/antisway/antisway.toml";
/// The repository's documented defaults, used when neither of the above exists.
pub const REPO_FILE: &str = "config/default.toml";

/// Physical upper bound of `controller.limits.max_acceleration` [m/s^2].
pub const MAX_ACCELERATION: f64 = 5.0;
/// Physical upper bound of `controller.limits.max_jerk` [m/s^3].
pub const MAX_JERK: f64 = 50.0;
/// Physical upper bound of `controller.limits.max_speed` [m/s] (the input bound is 10).
pub const MAX_SPEED: f64 = 10.0;
/// Physical upper bound of `controller.limits.max_correction` [m].
pub const MAX_CORRECTION: f64 = 10.0;

/// The whole settings tree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// `[crane]`: geometry and cable stiffness (symbols of docs/model.md).
    pub crane: CraneParams,
    /// `[controller]`: the SSC law, shaper, limits, sway source (see docs/tuning.md).
    pub controller: ControllerSettings,
    /// `[plc]`: Modbus TCP connection (and `[plc.map]`, the register map).
    pub plc: PlcSettings,
    /// `[cycle]`: control cycle period and input-trust bounds.
    pub cycle: CycleSettings,
    /// `[telemetry]`: metrics/health HTTP and logging.
    pub telemetry: TelemetrySettings,
    /// `[sim]`: the simulated PLC.
    pub sim: SimSettings,
    /// `[recorder]`: the flight recorder.
    pub recorder: RecorderSettings,
    /// `[path]`: path mode (control word bit 3): clearance, landing, the hoist, and the
    /// obstacle profile's bins and source (docs/path.md).
    pub path: PathSettings,
}

/// A key still accepted in a settings file but deprecated: what replaces it (logged once
/// at start, [`Settings::deprecated_keys`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Deprecated {
    /// The deprecated key.
    pub key: &'static str,
    /// What is in force instead.
    pub replaced_by: &'static str,
}

impl Settings {
    /// The deprecated keys these settings set, each with what replaces it.
    pub fn deprecated_keys(&self) -> Vec<Deprecated> {
        let mut keys = Vec::new();
        if self.cycle.recovery_cycles.is_some() {
            keys.push(Deprecated {
                key: "cycle.recovery_cycles",
                replaced_by:
                    "cycle.recovery_ms (recovery_cycles x period_ms is used while it is set)",
            });
        }
        if self.controller.recovery_time.is_some() {
            keys.push(Deprecated {
                key: "controller.recovery_time",
                replaced_by:
                    "cycle.recovery_ms (the one recovery hysteresis; recovery_time is ignored)",
            });
        }
        keys
    }

    /// Checks every value; the error lists every problem, each naming its key. What only a
    /// layer above can check is not checked here: see [`Settings::validate_with`].
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.validate_with(&no_check)
    }

    /// [`Settings::validate`] with `above`, a check only a layer above the settings can
    /// make (the simulator reads `sim.scenario_file`), run after the sections' own checks
    /// and before the controller's cross-checks, its problems in the same list.
    pub fn validate_with(&self, above: &Check) -> Result<(), SettingsError> {
        let mut issues = Issues::default();
        if let Err(e) = self.crane.validated() {
            issues.push(crane_key(&e), e.to_string());
        }
        if let Err(e) = self.controller.validate() {
            issues.push(e.key, format!("must be {}, got {}", e.requirement, e.value));
        }
        // Physical upper bounds of the command limits (a quay-crane trolley drive is rated
        // well below these; a larger value is a unit or typing mistake).
        let l = &self.controller.limits;
        for (key, v, max) in [
            (
                "controller.limits.max_acceleration",
                l.max_acceleration,
                MAX_ACCELERATION,
            ),
            ("controller.limits.max_jerk", l.max_jerk, MAX_JERK),
            ("controller.limits.max_speed", l.max_speed, MAX_SPEED),
            (
                "controller.limits.max_correction",
                l.max_correction,
                MAX_CORRECTION,
            ),
        ] {
            if v.is_finite() && v > max {
                issues.push(
                    key,
                    format!("must be at most {max} (physical bound), got {v}"),
                );
            }
        }
        self.plc.check(&mut issues);
        if let Err(e) = self.path.validate() {
            issues.push(e.key, format!("must be {}, got {}", e.requirement, e.value));
        } else if self.path.profile_source == ProfileSource::Plc {
            if let Err(e) =
                crate::plc::ProfileBlock::new(&self.plc.profile, &self.plc.map, self.path.bins)
            {
                issues.push(format!("plc.profile.{}", e.key), e.message);
            }
        }
        let ramp = self.plc.drive.acceleration;
        if ramp.is_finite() && ramp > l.max_acceleration {
            issues.push(
                "plc.drive.acceleration",
                format!(
                    "must be at most controller.limits.max_acceleration ({}), got {ramp}: the \
                     operator's own motion must be one the command may follow",
                    l.max_acceleration
                ),
            );
        }
        // Output encodings against the ranges written, the crane id register against the map.
        cross::check(self, &mut issues);
        self.cycle.check(&mut issues);
        self.telemetry.check(&mut issues);
        self.recorder.check(&mut issues);
        if let Err(issue) = self.sim.validate() {
            issues.list.push(issue);
        }
        above(self, &mut issues);
        if issues.list.is_empty() {
            // Cross-checks only the controller can make (reeving limit, root analysis).
            let period = self.cycle.crane_period_s();
            if let Err(e) = Controller::new(self.crane, self.controller.clone(), period) {
                let key = match &e {
                    ControlError::Setting(s) => s.key,
                    ControlError::Crane(_) => "crane",
                    ControlError::CableRangeBelowReeving { .. } => "controller.cable_length_min",
                    ControlError::CyclePeriod(_) => "cycle.period_ms",
                    ControlError::NoRoot { .. } => "controller.gain",
                    ControlError::Law(crate::control::law::two_dof::LawError::Lqr(_)) => {
                        "controller.lqr"
                    }
                    ControlError::Law(crate::control::law::two_dof::LawError::Planner(s)) => s.key,
                };
                issues.push(key, e.to_string());
            }
        }
        issues.into_result()
    }

    /// The effective settings as TOML (what `check-config` prints).
    pub fn to_toml(&self) -> Result<String, SettingsError> {
        toml::to_string_pretty(self).map_err(|e| SettingsError::Parse(e.to_string()))
    }
}

fn crane_key(e: &crate::model::ModelError) -> String {
    use crate::model::ModelError;
    match e {
        ModelError::NotFinite { name, .. } | ModelError::NotPositive { name, .. } => {
            format!("crane.{name}")
        }
        ModelError::SheavesNotTrapezoid { .. } => "crane.d".into(),
        ModelError::CableTooShort { .. } => "crane".into(),
    }
}

/// A check of the whole tree that only a layer above the settings can make: it adds its
/// problems, each naming its key, to the list (`sim::plc::sim_config::check_scenario_file`).
pub type Check = dyn Fn(&Settings, &mut Issues);

/// The check that checks nothing: what [`load`] and [`load_from`] run above the tree's own.
pub fn no_check(_: &Settings, _: &mut Issues) {}

/// Where the file layer came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FileLayer {
    /// `--config FILE`.
    Explicit(PathBuf),
    /// [`SYSTEM_FILE`] or [`REPO_FILE`], found on disk.
    Found(PathBuf),
    /// No file: built-in defaults and the environment only.
    None,
}

/// Loaded and validated settings with their provenance.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub settings: Settings,
    pub file: FileLayer,
}

/// Loads the settings from the real process environment. See [`load_from`].
pub fn load(explicit: Option<&Path>) -> Result<Loaded, SettingsError> {
    load_with(explicit, &no_check)
}

/// [`load`], validated with `above` too ([`Settings::validate_with`]): what the commands
/// of the `antisway` binary load, with the simulator's check of its scenario file.
pub fn load_with(explicit: Option<&Path>, above: &Check) -> Result<Loaded, SettingsError> {
    let env: HashMap<String, String> = std::env::vars().collect();
    load_from_with(
        explicit,
        &[PathBuf::from(SYSTEM_FILE), PathBuf::from(REPO_FILE)],
        env,
        above,
    )
}

/// Loads defaults -> file -> environment and validates.
///
/// `explicit` is `--config`; otherwise the first existing path of `search` is used.
/// `env` is the environment (injectable for tests); only `ANTISWAY__*` entries are used.
pub fn load_from(
    explicit: Option<&Path>,
    search: &[PathBuf],
    env: HashMap<String, String>,
) -> Result<Loaded, SettingsError> {
    load_from_with(explicit, search, env, &no_check)
}

/// [`load_from`], validated with `above` too ([`Settings::validate_with`]).
pub fn load_from_with(
    explicit: Option<&Path>,
    search: &[PathBuf],
    env: HashMap<String, String>,
    above: &Check,
) -> Result<Loaded, SettingsError> {
    let file = match explicit {
        Some(p) => {
            if !p.is_file() {
                return Err(SettingsError::File {
                    path: p.display().to_string(),
                    reason: "not found (or not a regular file); check --config".into(),
                });
            }
            FileLayer::Explicit(p.to_path_buf())
        }
        None => search
            .iter()
            .find(|p| p.is_file())
            .map(|p| FileLayer::Found(p.clone()))
            .unwrap_or(FileLayer::None),
    };
    let text = match &file {
        FileLayer::Explicit(p) | FileLayer::Found(p) => {
            Some(std::fs::read_to_string(p).map_err(|e| SettingsError::File {
                path: p.display().to_string(),
                reason: e.to_string(),
            })?)
        }
        FileLayer::None => None,
    };
    let file_has_map = text
        .as_deref()
        .and_then(|t| toml::from_str::<toml::Table>(t).ok())
        .and_then(|t| t.get("plc")?.as_table()?.get("map").cloned())
        .is_some();
    let mut builder = Config::builder().add_source(File::from_str(
        &defaults_toml(file_has_map)?,
        FileFormat::Toml,
    ));
    // Types are checked against the defaults before the `config` crate merges (it would
    // convert `true` or `"500"` into a number silently): see `typed.rs`.
    let mut reference = toml::Table::try_from(Settings::default())
        .map_err(|e| SettingsError::Parse(format!("built-in defaults: {e}")))?;
    // Optional keys have no default value to take the type from: give it here.
    if let Some(toml::Value::Table(cycle)) = reference.get_mut("cycle") {
        cycle
            .entry("recovery_cycles")
            .or_insert(toml::Value::Integer(0));
    }
    if let Some(toml::Value::Table(controller)) = reference.get_mut("controller") {
        controller
            .entry("recovery_time")
            .or_insert(toml::Value::Float(0.0));
    }
    let mut issues = Issues::default();
    if let Some(text) = &text {
        if let Ok(layer) = toml::from_str::<toml::Table>(text) {
            let origin = match &file {
                FileLayer::Explicit(p) | FileLayer::Found(p) => p.display().to_string(),
                FileLayer::None => "file".into(),
            };
            typed::check_layer(&reference, &layer, &origin, &mut issues);
        }
        builder = builder.add_source(File::from_str(text, FileFormat::Toml));
    }
    // Only `ANTISWAY__*` variables, each parsed by the type of its key; any other
    // `ANTISWAY_*` variable names no key and is refused (a mistyped override must not
    // leave the default in force unnoticed).
    typed::stray_env(&reference, &env, ENV_PREFIX, &mut issues);
    let env_layer = typed::env_layer(&reference, &env, ENV_PREFIX, &mut issues);
    issues.into_result()?;
    let env_text = toml::to_string(&env_layer)
        .map_err(|e| SettingsError::Parse(format!("environment: {e}")))?;
    builder = builder.add_source(File::from_str(&env_text, FileFormat::Toml));
    let merged = builder.build().map_err(|e| parse_error(&file, e))?;
    let settings: Settings = merged
        .try_deserialize()
        .map_err(|e| parse_error(&file, e))?;
    settings.validate_with(above)?;
    Ok(Loaded { settings, file })
}

/// The built-in defaults as a TOML layer; without `[plc.map]` when the file brings its own
/// map (a map is replaced as a whole, never merged signal by signal with the default one).
fn defaults_toml(without_map: bool) -> Result<String, SettingsError> {
    let err = |e: &dyn std::fmt::Display| SettingsError::Parse(format!("built-in defaults: {e}"));
    let mut table = toml::Table::try_from(Settings::default()).map_err(|e| err(&e))?;
    if without_map {
        if let Some(toml::Value::Table(plc)) = table.get_mut("plc") {
            plc.remove("map");
        }
    }
    toml::to_string(&table).map_err(|e| err(&e))
}

fn parse_error(file: &FileLayer, e: config::ConfigError) -> SettingsError {
    let origin = match file {
        FileLayer::Explicit(p) | FileLayer::Found(p) => {
            format!(" (layers: defaults, {}, environment)", p.display())
        }
        FileLayer::None => " (layers: defaults, environment)".into(),
    };
    SettingsError::Parse(format!("{}{origin}", name_unknown_key(&e.to_string())))
}

/// Rewrites serde's "unknown field `x`, expected one of ... for key `sec`" into
/// "sec.x: unknown key; expected one of ..." so the full key comes first, like every other
/// settings error.
fn name_unknown_key(msg: &str) -> String {
    let Some(rest) = msg.strip_prefix("unknown field `") else {
        return msg.to_string();
    };
    let Some((field, rest)) = rest.split_once('`') else {
        return msg.to_string();
    };
    let rest = rest.trim_start_matches(',').trim();
    let (expected, section) = match rest.rsplit_once(" for key `") {
        Some((exp, sec)) => (exp, sec.trim_end_matches('`')),
        None => (rest, ""),
    };
    let key = if section.is_empty() {
        field.to_string()
    } else {
        format!("{section}.{field}")
    };
    format!("{key}: unknown key; {expected}")
}

#[cfg(test)]
mod tests;
