//! The landing's two holds, on a crane that does what it is told: the trolley rests on the
//! target, the rope follows the hoist command exactly, and the load swings as a free
//! pendulum of a chosen amplitude (the sway handed in is that pendulum's, as the
//! controller's estimate would be).

use super::*;
use crate::control::path::{PathPlanner, PathRequest, Schedule};
use crate::control::ControllerSettings;

const DT: f64 = 0.01;

fn plan() -> (PathPlan, Profile, PathSettings, CraneParams) {
    let settings = PathSettings::default();
    let params = CraneParams::default();
    let mut planner =
        PathPlanner::new(settings.clone(), &ControllerSettings::default(), params).unwrap();
    // Quay at 37 m of rope, a stack allowing 16 m in the middle of the way.
    let bins: Vec<f64> = (0..64)
        .map(|i| {
            let x = -20.0 + 1.5 * (i as f64 + 0.5);
            if (18.0..24.0).contains(&x) {
                16.0
            } else {
                37.0
            }
        })
        .collect();
    let profile = Profile::new(-20.0, 1.5, bins).unwrap();
    let req = PathRequest {
        start: 0.0,
        start_length: 34.0,
        target: 40.0,
        target_length: 35.0,
        mass: 40_000.0,
        sway_sensor: true,
    };
    let plan = planner.plan(&req, &profile, Schedule::Overlapped).unwrap();
    (plan, profile, settings, params)
}

/// What the crane did: when the rope reached the touchdown height and the end length, and
/// the load's offset from the target at the end (`None`: it never got there).
#[derive(Debug)]
struct Landing {
    at_touchdown_height: Option<f64>,
    landed: Option<(f64, f64)>,
    /// The largest change of the hoist command from one cycle to the next [m/s], from the
    /// trolley's end of the plan until the rope is within 10 mm of the end length.
    largest_step: f64,
}

/// Runs the executor from the trolley's end of the plan for `seconds`, the load swinging
/// `amplitude` [m] at the pendulum's frequency.
fn land(amplitude: f64, seconds: f64) -> Landing {
    let (plan, profile, settings, params) = plan();
    let target = plan.request.target;
    let target_length = plan.request.target_length;
    let geometry = LoadGeometry::new(&params, &settings, plan.request.mass);
    let mut exec = PathExecutor::new(plan.clone(), profile, settings, &params);
    let mut lo = plan.request.start_length;
    let mut out = Landing {
        at_touchdown_height: None,
        landed: None,
        largest_step: 0.0,
    };
    let mut last_command: Option<f64> = None;
    let steps = (seconds / DT) as usize;
    for k in 0..steps {
        let t = k as f64 * DT;
        let pendulum = geometry.pendulum(lo);
        let omega = (params.g / pendulum).sqrt();
        let offset = amplitude * (omega * t).sin();
        let rate = amplitude * omega * (omega * t).cos();
        let inputs = ControllerInputs {
            trolley_position: target,
            trolley_velocity: 0.0,
            cable_length: lo,
            mass: plan.request.mass,
            sway_angle: None,
            operator_acceleration: 0.0,
            operator_speed_reference: None,
            enable: true,
            shadow: false,
            positioning: false,
            target_position: None,
            hoist_target: None,
            hoist_speed: None,
        };
        let phi = (offset / pendulum).asin();
        let phi_rate = rate / (pendulum * phi.cos());
        let c = exec.cycle(t, &inputs, phi, phi_rate);
        assert!(
            !exec.is_stopped(),
            "the monitor stopped the landing at {t:.2} s"
        );
        assert!(c.hoist_speed.is_finite());
        // (the holds; the end of the landing stops the hoist on the end length)
        if t > plan.trolley_end && lo < target_length - 0.01 {
            if let Some(l) = last_command {
                out.largest_step = out.largest_step.max((c.hoist_speed - l).abs());
            }
        }
        last_command = Some(c.hoist_speed);
        lo += c.hoist_speed * DT;
        if out.at_touchdown_height.is_none() && lo >= target_length - TOUCHDOWN_HEIGHT - 0.005 {
            out.at_touchdown_height = Some(t);
        }
        if out.landed.is_none() && lo >= target_length - 0.01 {
            out.landed = Some((t, offset));
        }
    }
    out
}

#[test]
fn a_small_swing_lands_over_the_target_whatever_its_phase() {
    // 25 mm of swing: within the landing's start (30 mm), more than the 15 mm the load may
    // be off at the touchdown. The second hold waits for the swing to bring it over the
    // target, then the last 0.15 m take 0.5 s: the load lands within 20 mm.
    let l = land(0.025, 90.0);
    let (landed, offset) = l.landed.expect("the load never landed");
    let held_from = l
        .at_touchdown_height
        .expect("never reached the touchdown height");
    assert!(offset.abs() <= 0.02, "{l:?}");
    assert!(landed >= held_from, "{l:?}");
    // The clock ramps into and out of the holds: the command never jumps by the landing
    // speed in one cycle (it did when the plan's clock stopped at once: 0.3 m/s).
    assert!(l.largest_step <= 0.05, "{l:?}");
}

#[test]
fn a_large_swing_never_starts_the_landing() {
    // 60 mm of swing, more than the residual's 50 mm: the hoist waits at the landing's
    // start (nothing here damps the swing, so it waits for good).
    let l = land(0.06, 90.0);
    assert!(l.at_touchdown_height.is_none(), "{l:?}");
    assert!(l.landed.is_none(), "{l:?}");
}

#[test]
fn the_landing_is_released_whatever_the_phase_it_began_in() {
    // The swing's phase at the landing's start moves where the touchdown hold ends; every
    // one of them lands within 20 mm.
    for amplitude in [0.005, 0.012, 0.02, 0.028] {
        let l = land(amplitude, 90.0);
        let (_, offset) = l.landed.expect("the load never landed");
        assert!(offset.abs() <= 0.02, "{amplitude}: {l:?}");
    }
}
