//! What the simulated crane PLC (`antisway sim`, `antisway demo`) takes from the one
//! settings tree: [`SimConfig`] (the `[sim]` record, the register map, the drive's ramp,
//! path mode and the `[crane]` overrides), the scenario it runs, and the one check of the
//! tree only the simulator can make (that `sim.scenario_file` is a scenario).
//!
//! The `[sim]` record itself, with its range checks, is the settings tree's
//! (`settings::SimSettings`): the tree sits below the simulator and is loaded without it.

use super::error::SimError;
use crate::control::feedforward::operator_ramp::DriveRamp;
use crate::model::CraneParams;
use crate::plc::RegisterMap;
use crate::settings::{Issues, Settings, SimSettings};
use crate::sim::plant::scenario::{
    CraneSection, OperatorInterface, OperatorSection, Scenario, Step,
};

/// Everything the simulator takes from the settings: `[sim]`, `[plc.map]` and `[crane]`,
/// taken from the one settings tree ([`SimConfig::from_settings`]) so that `antisway sim`
/// loads its file the same way `antisway run` does.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SimConfig {
    pub settings: SimSettings,
    /// The register map to serve (`[plc.map]`, a file map replaces the default as a whole).
    pub map: RegisterMap,
    /// Crane geometry overrides (`[crane]`), applied over the scenario's own `[crane]` so
    /// that the simulated crane is the one the daemon is configured for.
    pub crane: CraneSection,
    /// `[plc.drive]`: the PLC's ramp on the speed reference (replaces the scenario's
    /// `operator.ramp`, so the simulated PLC ramps as the daemon assumes).
    pub drive: DriveRamp,
    /// `[path]`: the profile's bin geometry and the load's width (path scenarios).
    pub path: crate::control::path::PathSettings,
    /// `[plc.profile]`: where the profile block is served.
    pub profile: crate::plc::ProfileBlockSpec,
}

impl SimConfig {
    /// The simulator's part of the tree (`antisway sim --config` loads it with
    /// `settings::load_with`, the same layers as `antisway run`). `[crane]` values that
    /// differ from the built-in crane override the scenario's crane; the others leave the
    /// scenario's own `[crane]` (if any) in force.
    pub fn from_settings(settings: &Settings) -> Self {
        let d = CraneParams::default();
        let c = &settings.crane;
        let pick = |v: f64, default: f64| (v != default).then_some(v);
        SimConfig {
            settings: settings.sim.clone(),
            map: settings.plc.map.clone(),
            drive: settings.plc.drive,
            path: settings.path.clone(),
            profile: settings.plc.profile.clone(),
            crane: CraneSection {
                d: pick(c.d, d.d),
                w: pick(c.w, d.w),
                r: pick(c.r, d.r),
                k: pick(c.k, d.k),
                gyration_radius: pick(c.gyration_radius, d.gyration_radius),
                g: pick(c.g, d.g),
            },
        }
    }

    /// The scenario to run: [`scenario_for`] with the `[crane]` overrides on top.
    pub fn scenario(&self) -> Result<Scenario, SimError> {
        let mut s = scenario_for(&self.settings)?;
        let c = &self.crane;
        let sc = &mut s.crane;
        for (dst, src) in [
            (&mut sc.d, c.d),
            (&mut sc.w, c.w),
            (&mut sc.r, c.r),
            (&mut sc.k, c.k),
            (&mut sc.gyration_radius, c.gyration_radius),
            (&mut sc.g, c.g),
        ] {
            if src.is_some() {
                *dst = src;
            }
        }
        s.operator.ramp = self.drive;
        s.validate()?;
        Ok(s)
    }
}

/// The built-in operator program: the repeating container cycle.
pub const DEFAULT_SCENARIO: &str = include_str!("../../../config/scenarios/container_cycle.toml");

/// The scenario the sim runs for these settings: the file (or the built-in container
/// cycle), with the settings' sensor and fixed-demand overrides applied.
pub fn scenario_for(settings: &SimSettings) -> Result<Scenario, SimError> {
    let base = if settings.scenario_file.is_empty() {
        Scenario::from_toml_str(DEFAULT_SCENARIO, "built-in container_cycle.toml")?
    } else {
        Scenario::from_file(std::path::Path::new(&settings.scenario_file))?
    };
    Ok(apply_overrides(base, settings))
}

/// The check of the settings tree only the simulator can make: a `sim.scenario_file` that
/// is not a scenario is a bad setting of that key (`antisway check-config`, `run` and
/// `sim` refuse it, exit 2). Handed to `settings::load_with`, which runs it after the
/// sections' own checks; it adds nothing while `[sim]` itself is out of range.
pub fn check_scenario_file(settings: &Settings, issues: &mut Issues) {
    if settings.sim.validate().is_ok() && !settings.sim.scenario_file.is_empty() {
        if let Err(e) = scenario_for(&settings.sim) {
            issues.push("sim.scenario_file", e.to_string());
        }
    }
}

/// Applies `sensor_present` and `operator_demand` to a scenario.
pub fn apply_overrides(mut scenario: Scenario, settings: &SimSettings) -> Scenario {
    if let Some(present) = settings.sensor_present {
        scenario.sensor.present = present;
    }
    if let Some(interface) = settings.operator_interface {
        scenario.operator.interface = interface;
    }
    if settings.operator_demand.is_some() {
        // A parked crane: no travel, hoist or load change; the demand is the fixed value.
        scenario.operator = OperatorSection {
            repeat: true,
            time_quantum: scenario.operator.time_quantum,
            positioning: false,
            interface: OperatorInterface::Acceleration,
            ramp: scenario.operator.ramp,
            steps: vec![Step {
                wait: 1.0,
                ..Step::default()
            }],
        };
    }
    scenario
}
