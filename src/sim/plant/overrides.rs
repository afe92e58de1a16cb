//! Changes applied on top of a scenario file for matrix and robustness runs
//! (`antisway simulate --load-cell-error 20 --mode target --sensorless ...`).
//!
//! Why a separate layer and not more scenario files: the tender matrix is every grid point
//! times three load-cell errors times two operating modes times with/without sensor; writing
//! that out as files would be 108 near-copies that drift apart. An override changes exactly
//! one key of the file, the result is validated like a file (so a bad value names the key),
//! and the scenario's name gets a suffix so that tables and `--out` file names of the
//! variations do not collide.

use super::scenario::{Scenario, ScenarioError, RIGID_ROPE_STIFFNESS};

/// Trolley operating mode forced on every travel of a scenario's operator program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TravelMode {
    /// The operator drives with the joystick: the demand is the trapezoid's acceleration.
    Joystick,
    /// Every travel is a positioning move: the PLC publishes the end point as the target.
    Target,
}

impl TravelMode {
    /// The name used on the command line, in tables and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            TravelMode::Joystick => "joystick",
            TravelMode::Target => "target",
        }
    }
}

/// How the travels of a scenario's operator program are driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ProgramMode {
    /// No travel is a positioning move (also: no travel at all).
    Joystick,
    /// Every travel is a positioning move.
    Target,
    /// Some travels are, some are not (per-step `positioning`).
    Mixed,
}

impl ProgramMode {
    /// The mode of `scenario`'s operator program as written.
    pub fn of(scenario: &Scenario) -> Self {
        let op = &scenario.operator;
        let travels = op.steps.iter().filter(|s| s.travel.is_some());
        let (mut positioning, mut joystick) = (0usize, 0usize);
        for s in travels {
            if op.positioning || s.positioning {
                positioning += 1;
            } else {
                joystick += 1;
            }
        }
        match (positioning, joystick) {
            (0, _) => ProgramMode::Joystick,
            (_, 0) => ProgramMode::Target,
            _ => ProgramMode::Mixed,
        }
    }

    /// The name used in tables and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            ProgramMode::Joystick => "joystick",
            ProgramMode::Target => "target",
            ProgramMode::Mixed => "mixed",
        }
    }
}

/// Overrides of single scenario keys; `None` keeps the file's value.
///
/// Only the *plant* changes: the controller still assumes its own nominal values (drive lag,
/// sensor), which is the point of a robustness run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ScenarioOverrides {
    /// `load_cell.gain_error_percent` [%]: the reading is the true mass x (1 + e / 100).
    pub load_cell_error_percent: Option<f64>,
    /// `operator.positioning` (and, for joystick, every step's `positioning` cleared).
    pub mode: Option<TravelMode>,
    /// `sensor.present = false` when true (no sway sensor fitted).
    pub sensorless: bool,
    /// `trolley.lag` [s]: the true drive lag.
    pub drive_lag: Option<f64>,
    /// `sensor.latency` [s].
    pub sensor_latency: Option<f64>,
    /// `sensor.noise` [rad].
    pub sensor_noise: Option<f64>,
    /// `truth.period_error_percent` [%]: the plant's sway period this much off the model's.
    pub period_error_percent: Option<f64>,
    /// `truth.rope_stiffness` = [`RIGID_ROPE_STIFFNESS`]: a practically rigid rope.
    pub rigid_ropes: bool,
}

/// Formats a number for a scenario name: shortest form, no "-0".
fn short(v: f64) -> String {
    // Adding 0.0 turns -0.0 into 0.0.
    format!("{}", v + 0.0)
}

/// `prefix` and a signed value, e.g. `lc+20`, `period-2`.
fn signed(prefix: &str, v: f64) -> String {
    let s = short(v);
    if s.starts_with('-') {
        format!("{prefix}{s}")
    } else {
        format!("{prefix}+{s}")
    }
}

impl ScenarioOverrides {
    /// True when nothing is overridden.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// The suffixes appended to the scenario name, in a fixed order, e.g.
    /// `["lc+20", "target", "sensorless"]`.
    pub fn tags(&self) -> Vec<String> {
        let mut t = Vec::new();
        if let Some(e) = self.load_cell_error_percent {
            t.push(signed("lc", e));
        }
        if let Some(m) = self.mode {
            t.push(m.name().to_string());
        }
        if self.sensorless {
            t.push("sensorless".to_string());
        }
        if let Some(v) = self.drive_lag {
            t.push(format!("lag{}", short(v)));
        }
        if let Some(v) = self.sensor_latency {
            t.push(format!("latency{}", short(v)));
        }
        if let Some(v) = self.sensor_noise {
            t.push(format!("noise{}", short(v)));
        }
        if let Some(e) = self.period_error_percent {
            t.push(signed("period", e));
        }
        if self.rigid_ropes {
            t.push("rigid".to_string());
        }
        t
    }

    /// Human-readable list of the overrides (appended to the scenario description).
    fn describe(&self) -> Vec<String> {
        let mut d = Vec::new();
        if let Some(e) = self.load_cell_error_percent {
            d.push(format!("load cell {:+} %", e + 0.0));
        }
        if let Some(m) = self.mode {
            d.push(format!("{} mode", m.name()));
        }
        if self.sensorless {
            d.push("no sway sensor".to_string());
        }
        if let Some(v) = self.drive_lag {
            d.push(format!("drive lag {} s", short(v)));
        }
        if let Some(v) = self.sensor_latency {
            d.push(format!("sensor latency {} s", short(v)));
        }
        if let Some(v) = self.sensor_noise {
            d.push(format!("sensor noise {} rad", short(v)));
        }
        if let Some(e) = self.period_error_percent {
            d.push(format!("plant sway period {:+} % off the model", e + 0.0));
        }
        if self.rigid_ropes {
            d.push("rigid ropes".to_string());
        }
        d
    }

    /// `scenario` with these overrides, validated (a bad value is reported with its
    /// scenario key, e.g. `trolley.lag`). The name gets the [`tags`](Self::tags) appended
    /// with `_`, the description the overrides in words.
    pub fn apply(&self, scenario: &Scenario) -> Result<Scenario, ScenarioError> {
        let mut s = scenario.clone();
        if self.is_empty() {
            return Ok(s);
        }
        if let Some(e) = self.load_cell_error_percent {
            s.load_cell.gain_error_percent = e;
        }
        match self.mode {
            Some(TravelMode::Target) => s.operator.positioning = true,
            Some(TravelMode::Joystick) => {
                s.operator.positioning = false;
                for step in &mut s.operator.steps {
                    step.positioning = false;
                }
            }
            None => {}
        }
        if self.sensorless {
            s.sensor.present = false;
        }
        if let Some(v) = self.drive_lag {
            s.trolley.lag = v;
        }
        if let Some(v) = self.sensor_latency {
            s.sensor.latency = v;
        }
        if let Some(v) = self.sensor_noise {
            s.sensor.noise = v;
        }
        if let Some(e) = self.period_error_percent {
            s.truth.period_error_percent = e;
        }
        if self.rigid_ropes {
            s.truth.rope_stiffness = Some(RIGID_ROPE_STIFFNESS);
        }
        s.validate()?;
        for tag in self.tags() {
            s.name.push('_');
            s.name.push_str(&tag);
        }
        let words = self.describe().join(", ");
        s.description = if s.description.is_empty() {
            words
        } else {
            format!("{}; {words}", s.description)
        };
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
name = "t"
description = "50 t"
[payload]
mass = 50000.0
[hoist]
initial_length = 25.0
[load_cell]
gain_error_percent = 5.0
[[operator.steps]]
wait = 1.0
[[operator.steps]]
travel = { distance = 40.0, speed = 3.0, acceleration = 0.5 }
positioning = true
"#;

    fn base() -> Scenario {
        Scenario::from_toml_str(TEXT, "inline").unwrap()
    }

    #[test]
    fn nothing_overridden_is_the_file() {
        let s = base();
        assert_eq!(ScenarioOverrides::default().apply(&s).unwrap(), s);
        assert_eq!(ProgramMode::of(&s), ProgramMode::Target);
    }

    #[test]
    fn overrides_change_their_keys_and_name_the_case() {
        let o = ScenarioOverrides {
            load_cell_error_percent: Some(-20.0),
            mode: Some(TravelMode::Joystick),
            sensorless: true,
            drive_lag: Some(0.2),
            sensor_latency: Some(0.06),
            sensor_noise: Some(0.002),
            period_error_percent: Some(-2.0),
            rigid_ropes: true,
        };
        let s = o.apply(&base()).unwrap();
        assert_eq!(s.load_cell.gain_error_percent, -20.0);
        assert!(!s.operator.positioning && s.operator.steps.iter().all(|x| !x.positioning));
        assert_eq!(ProgramMode::of(&s), ProgramMode::Joystick);
        assert!(!s.sensor.present);
        assert_eq!(s.trolley.lag, 0.2);
        assert_eq!(s.sensor.latency, 0.06);
        assert_eq!(s.sensor.noise, 0.002);
        assert_eq!(s.truth.period_error_percent, -2.0);
        assert_eq!(s.truth.rope_stiffness, Some(RIGID_ROPE_STIFFNESS));
        assert_eq!(
            s.name,
            "t_lc-20_joystick_sensorless_lag0.2_latency0.06_noise0.002_period-2_rigid"
        );
        assert!(
            s.description.starts_with("50 t; load cell -20 %"),
            "{}",
            s.description
        );
        let t = ScenarioOverrides {
            load_cell_error_percent: Some(-0.0),
            mode: Some(TravelMode::Target),
            ..ScenarioOverrides::default()
        };
        let mut joy = base();
        joy.operator.steps[1].positioning = false;
        let s = t.apply(&joy).unwrap();
        assert_eq!(s.name, "t_lc+0_target");
        assert_eq!(ProgramMode::of(&s), ProgramMode::Target);
    }

    #[test]
    fn bad_override_names_the_key() {
        let o = ScenarioOverrides {
            drive_lag: Some(-1.0),
            ..ScenarioOverrides::default()
        };
        let e = o.apply(&base()).unwrap_err();
        assert!(e.to_string().contains("trolley.lag"), "{e}");
        let o = ScenarioOverrides {
            load_cell_error_percent: Some(-95.0),
            ..ScenarioOverrides::default()
        };
        let e = o.apply(&base()).unwrap_err();
        assert!(
            e.to_string().contains("load_cell.gain_error_percent"),
            "{e}"
        );
    }
}
