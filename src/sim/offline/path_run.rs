//! Offline path-mode runs: the path planner and executor, the positioning controller and
//! the plant following both commands, scored on the plant's truth.
//!
//! What is measured (docs/path.md):
//! - **true clearance**: the least distance from the load's corners to any obstacle or
//!   the ground, every cycle. The stack the load is picked up from and the one it lands
//!   on are not counted while the load is above them (its whole width within theirs);
//! - **cycle time**: from the request until both axes are at rest on the target (trolley
//!   within 20 mm and 10 mm/s, rope within 10 mm and 10 mm/s);
//! - **residual**: the largest payload offset from the trolley over the landing (the
//!   rope within `path.landing_height` of the target) and until the cycle time;
//! - **end error**: the payload's distance from the target at the cycle time;
//! - **landing speed**: the fastest lowering over the last `path.landing_height`.

use thiserror::Error;

use crate::control::path::{
    PathExecutor, PathPhase, PathPlanner, PathRefusal, PathRequest, PathSettings, Profile,
    ProfileError, Schedule,
};
use crate::control::{ControlError, Controller, ControllerSettings, SettingError};
use crate::sim::plant::scenario::{Scenario, ScenarioError};
use crate::sim::plant::ship_profile::PathSection;
use crate::sim::plant::Plant;

use super::closed_loop::LoopController;
use super::inputs::controller_inputs;
use super::judged::Judged;

/// Time run after the planned end [s].
const AFTER: f64 = 30.0;

#[derive(Debug, Error)]
pub enum PathRunError {
    #[error("scenario {0} has no [path] section")]
    NoPath(String),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Settings(#[from] SettingError),
    #[error(transparent)]
    Profile(#[from] ProfileError),
    #[error("controller: {0}")]
    Controller(#[from] ControlError),
    #[error("path refused: {0}")]
    Refused(#[from] PathRefusal),
}

/// One cycle of a path run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSample {
    pub t: f64,
    pub trolley: f64,
    /// Payload centre of mass x [m].
    pub load_x: f64,
    /// Lowest point of the load above the quay [m].
    pub load_bottom: f64,
    pub rope: f64,
    pub hoist_rate: f64,
    /// True clearance [m].
    pub clearance: f64,
    pub lateral_offset: f64,
}

/// The score of one path run.
#[derive(Debug, Clone, PartialEq)]
pub struct PathScore {
    /// Planned duration [s].
    pub planned: f64,
    /// Measured cycle time [s] (NaN: never at rest on the target).
    pub cycle_time: f64,
    pub least_clearance: f64,
    pub residual: f64,
    pub end_error: f64,
    pub landing_speed: f64,
    /// The monitor stopped the move.
    pub stopped: bool,
    pub clear_length: f64,
    pub release: f64,
    pub lowering: f64,
}

impl PathScore {
    /// Nothing measured yet.
    pub fn unscored() -> Self {
        Self {
            planned: f64::NAN,
            cycle_time: f64::NAN,
            least_clearance: f64::INFINITY,
            residual: 0.0,
            end_error: f64::NAN,
            landing_speed: 0.0,
            stopped: false,
            clear_length: f64::NAN,
            release: f64::NAN,
            lowering: f64::NAN,
        }
    }
}

/// The plant's truth of a path move, cycle by cycle: the same measure for the path move
/// and for every baseline run on the plant (see the module's header).
#[derive(Debug, Clone)]
pub struct Meter {
    sec: PathSection,
    half_width: f64,
    /// The supports under the start and the target.
    skip: Vec<usize>,
    target_length: f64,
    landing_height: f64,
}

impl Meter {
    /// The meter of the move of `sec` from trolley position `x0` to its target, landed at
    /// rope length `target_length`.
    pub fn new(sec: &PathSection, path: &PathSettings, x0: f64, target_length: f64) -> Self {
        let hw = 0.5 * path.load_width;
        Self {
            sec: sec.clone(),
            half_width: hw,
            skip: [sec.supports(x0, hw), sec.supports(sec.target, hw)].concat(),
            target_length,
            landing_height: path.landing_height,
        }
    }

    /// Measures the plant now into `score` and returns the cycle's sample. `lowered`: the
    /// move has begun its lowering (the landing and the cycle's end are judged from then).
    pub fn observe(&self, plant: &Plant, lowered: bool, score: &mut PathScore) -> PathSample {
        let sec = &self.sec;
        let truth = plant.truth();
        let t = truth.time;
        let corners = sec.corners(plant.model(), &truth.payload, self.half_width);
        // A support is not an obstacle while the load is wholly above it.
        let clearance = sec.true_clearance(&corners, &self.skip);
        let bottom = corners.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
        score.least_clearance = score.least_clearance.min(clearance);
        let landing = truth.cable_length >= self.target_length - self.landing_height && lowered;
        if landing && score.cycle_time.is_nan() {
            score.residual = score.residual.max(truth.lateral_offset.abs());
            score.landing_speed = score.landing_speed.max(truth.hoist_rate);
        }
        if score.cycle_time.is_nan()
            && lowered
            && (truth.trolley.position - sec.target).abs() <= 0.02
            && truth.trolley.velocity.abs() <= 0.01
            && (truth.cable_length - self.target_length).abs() <= 0.01
            && truth.hoist_rate.abs() <= 0.01
        {
            score.cycle_time = t - sec.request_at;
            score.end_error = (truth.payload.x - sec.target).abs();
        }
        PathSample {
            t,
            trolley: truth.trolley.position,
            load_x: truth.payload.x,
            load_bottom: bottom,
            rope: truth.cable_length,
            hoist_rate: truth.hoist_rate,
            clearance,
            lateral_offset: truth.lateral_offset,
        }
    }
}

/// A path run: its score and its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct PathRun {
    pub score: PathScore,
    pub samples: Vec<PathSample>,
}

/// The scenario's path section.
pub fn section(scenario: &Scenario) -> Result<&PathSection, PathRunError> {
    scenario
        .path
        .as_ref()
        .ok_or_else(|| PathRunError::NoPath(scenario.name.clone()))
}

/// The profile the simulated PLC publishes for `scenario` with `path`'s bin geometry.
pub fn published_profile(
    scenario: &Scenario,
    path: &PathSettings,
) -> Result<Profile, PathRunError> {
    let sec = section(scenario)?;
    let params = scenario.crane.params().map_err(ScenarioError::from)?;
    Ok(Profile::new(
        path.profile_start,
        path.bin_width,
        sec.bins(&params, path.profile_start, path.bin_width, path.bins),
    )?)
}

/// `scenario` with the load resting on its support at the start, and the hoist target
/// that lands it on the support under the target.
pub fn resting(scenario: &Scenario, path: &PathSettings) -> Result<(Scenario, f64), PathRunError> {
    let sec = section(scenario)?;
    let plant = Plant::new(scenario)?;
    let hw = 0.5 * path.load_width;
    let model = plant.model();
    let start = sec.resting_length(model, scenario.trolley.initial_position, hw);
    let target = sec.resting_length(model, sec.target, hw);
    let mut s = scenario.clone();
    s.hoist.initial_length = start;
    Ok((s, target))
}

/// The path planner for `scenario`'s crane.
pub fn planner(
    scenario: &Scenario,
    controller: &ControllerSettings,
    path: &PathSettings,
) -> Result<PathPlanner, PathRunError> {
    let params = scenario.crane.params().map_err(ScenarioError::from)?;
    Ok(PathPlanner::new(path.clone(), controller, params)?)
}

/// The physical limit of `scenario`'s path move: a rigid load at the trolley's limits
/// ([`PathPlanner::rigid_limit`]) from the load resting on its support [s].
pub fn rigid_limit(
    scenario: &Scenario,
    controller: &ControllerSettings,
    path: &PathSettings,
) -> Result<f64, PathRunError> {
    let (resting, target_length) = resting(scenario, path)?;
    let profile = published_profile(scenario, path)?;
    let target = section(scenario)?.target;
    let request = PathRequest {
        start: scenario.trolley.initial_position,
        start_length: resting.hoist.initial_length,
        target,
        target_length,
        mass: scenario.payload.mass,
        sway_sensor: scenario.sensor.present,
    };
    Ok(planner(scenario, controller, path)?.rigid_limit(&request, &profile)?)
}

/// Runs the path move of `scenario` on `schedule`.
pub fn run(
    scenario: &Scenario,
    controller: &ControllerSettings,
    path: &PathSettings,
    schedule: Schedule,
) -> Result<PathRun, PathRunError> {
    let (scenario, target_length) = resting(scenario, path)?;
    let sec = section(&scenario)?.clone();
    let profile = published_profile(&scenario, path)?;
    let params = scenario.crane.params().map_err(ScenarioError::from)?;
    let cycle = scenario.simulation.cycle_period;
    let mut plant = Plant::new(&scenario)?;
    let mut settings = controller.clone();
    settings.operator_ramp = scenario.operator.ramp;
    let ctl = Controller::new(params, settings.clone(), cycle)?;
    // Its inputs judged as the daemon judges them (the controller judges none itself).
    let mut ctl = Judged::new(ctl, params);
    let x0 = scenario.trolley.initial_position;
    let meter = Meter::new(&sec, path, x0, target_length);
    let mut executor: Option<PathExecutor> = None;
    let mut planner = planner(&scenario, &settings, path)?;
    let mut samples = Vec::new();
    let mut sway = 0.0;
    let mut sway_rate = 0.0;
    let mut score = PathScore::unscored();
    let mut horizon = sec.request_at + 600.0;
    loop {
        let m = plant.measurements();
        let truth = plant.truth();
        let t = truth.time;
        if t > horizon {
            break;
        }
        let base = controller_inputs(&m, true, false);
        if executor.is_none() && t >= sec.request_at - 1e-9 {
            let req = PathRequest {
                start: m.trolley_position,
                start_length: m.cable_length,
                target: sec.target,
                target_length,
                mass: m.mass,
                sway_sensor: m.sway_angle.is_some(),
            };
            let plan = planner.plan(&req, &profile, schedule)?;
            score.planned = plan.duration;
            score.clear_length = plan.clear_length;
            score.release = plan.release;
            score.lowering = plan.lowering;
            horizon = sec.request_at + plan.duration + AFTER;
            executor = Some(PathExecutor::new(
                plan,
                profile.clone(),
                path.clone(),
                &params,
            ));
        }
        let (inputs, hoist_speed, phase) = match executor.as_mut() {
            Some(e) => {
                let c = e.cycle(t - sec.request_at, &base, sway, sway_rate);
                if let Some(f) = c.hoist_schedule {
                    ctl.schedule_hoist(f);
                }
                if let Some(p) = c.trolley_plan {
                    ctl.schedule_plan(p);
                }
                (c.inputs, c.hoist_speed, Some(c.phase))
            }
            None => {
                let mut i = base;
                i.positioning = true;
                i.target_position = Some(x0);
                (i, 0.0, None)
            }
        };
        score.stopped |= phase == Some(PathPhase::Stopped);
        let out = ctl.cycle(&inputs, cycle);
        sway = out.sway_angle;
        sway_rate = out.sway_rate;
        let lowered = executor.is_some() && t > sec.request_at + score.lowering;
        samples.push(meter.observe(&plant, lowered, &mut score));
        plant.step_with_hoist(out.acceleration, hoist_speed, cycle);
    }
    Ok(PathRun { score, samples })
}
