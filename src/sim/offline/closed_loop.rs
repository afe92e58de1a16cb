//! Offline closed-loop runs: the plant at its physics step, a controller at its cycle
//! period, the PLC contract in between (the controller's command goes to the drive).
//!
//! The loop is the daemon's cycle without the network: read the measurements, run one
//! controller step, hold its command over one cycle period. The controllers put in the
//! loop (`variant`, `path_run`, `skilled_driver`) are behind the daemon's validator and
//! supervisor (`judged::Judged`), as on the crane.

use crate::control::{ControllerInputs, ControllerOutputs};
use crate::model::{elastic_omega_sq, Frequencies};

use super::inputs::controller_inputs;
use super::score::{self, Sample, Score, ScoreSpec, TargetScore};
use crate::sim::plant::scenario::{Scenario, ScenarioError};
use crate::sim::plant::Plant;

/// Anything that turns one cycle's inputs into a trolley acceleration command.
pub trait LoopController {
    fn cycle(&mut self, inputs: &ControllerInputs, dt: f64) -> ControllerOutputs;
}

/// A recorded run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    pub samples: Vec<Sample>,
    pub score: Score,
    /// For a program whose last travel is a positioning move: how it ended against its
    /// target (`None` for joystick moves and repeating programs).
    pub target: Option<TargetScore>,
}

/// Length of a run of `scenario` [s]: its `simulation.duration`, or the end of the operator
/// program (one pass for a repeating one) plus 70 s, time for a shaper's extra period and
/// the 30 s residual window.
pub fn run_duration(scenario: &Scenario, plant: &Plant) -> f64 {
    scenario.simulation.duration.unwrap_or_else(|| {
        let op = plant.operator();
        let end = op.cycle_duration();
        let gust = plant.gust().map_or(0.0, |g| g.end());
        end.max(gust) + 70.0
    })
}

/// Start of the first trolley move of the program [s] (0 without one).
fn move_start(plant: &Plant) -> f64 {
    // The program is a timetable: scan it at the quantum for the first non-zero demand.
    let op = plant.operator();
    let end = op.cycle_duration();
    let q = 0.001;
    let mut t = 0.0;
    while t < end {
        if op.acceleration(t + 0.5 * q) != 0.0 {
            return t;
        }
        t += q;
    }
    0.0
}

/// Runs `scenario` with `controller` in the loop (or, with `None`, the PLC's fallback
/// demand straight to the drive: no anti-sway) and scores it.
pub fn run(
    scenario: &Scenario,
    mut controller: Option<&mut dyn LoopController>,
) -> Result<Run, ScenarioError> {
    let mut plant = Plant::new(scenario)?;
    let cycle = scenario.simulation.cycle_period;
    let duration = run_duration(scenario, &plant);
    let n = (duration / cycle).ceil().max(1.0) as usize;
    let mut samples = Vec::with_capacity(n + 1);
    for _ in 0..=n {
        let m = plant.measurements();
        let truth = plant.truth();
        let (command, out) = match controller.as_mut() {
            Some(c) => {
                let out = c.cycle(&controller_inputs(&m, true, false), cycle);
                (out.acceleration, Some(out))
            }
            // No anti-sway: the PLC drives from its own demand (the operator's joystick, or
            // its trapezoid move in positioning mode), as it does when it does not forward.
            None => (m.fallback_acceleration, None),
        };
        samples.push(Sample {
            t: truth.time,
            trolley_position: truth.trolley.position,
            trolley_velocity: truth.trolley.velocity,
            command,
            operator_acceleration: m.fallback_acceleration,
            lateral_offset: truth.lateral_offset,
            sway_angle: truth.sway_angle,
            sway_angle_used: out.map_or(f64::NAN, |o| o.sway_angle),
            frequency_hz: out.map_or(f64::NAN, |o| o.frequency_hz),
            cable_length: truth.cable_length,
            mass: truth.mass,
            operator_position: truth.operator_position,
        });
        plant.step(command, cycle);
    }
    let start = move_start(&plant);
    let spec = ScoreSpec {
        move_start: start,
        operator_move_time: (plant.operator().last_travel_end() - start).max(0.0),
        gust_end: plant.gust().map(|g| g.end()),
        stop_speed: scenario.simulation.stop_speed,
        settle_band: scenario.simulation.settle_band,
    };
    let mut score = score::compute(&samples, &spec);
    let params = plant.params();
    score.period_at_stop = samples
        .iter()
        .find(|s| s.t >= score.stop_time)
        .or(samples.last())
        .map_or(f64::NAN, |s| {
            Frequencies::from_omega_sq(elastic_omega_sq(&params, s.cable_length, s.mass)).period
        });
    let target = plant.operator().final_positioning_travel().map(|p| {
        score::target_score(
            &samples,
            p.start,
            p.direction,
            scenario.trolley.initial_position + p.target_offset,
        )
    });
    Ok(Run {
        samples,
        score,
        target,
    })
}
