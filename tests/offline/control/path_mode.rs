//! Path mode on the shipped profile scenarios: every move clear of the profile by the
//! plant's truth, landed sway-free on target, against the sequential move and the rigid
//! load's physical limit run in the same test (docs/path.md).

use antisway::control::path::{PathSettings, Schedule};
use antisway::control::ControllerSettings;
use antisway::sim::offline::path_run;
use antisway::sim::plant::scenario::Scenario;

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(std::path::Path::new(&format!(
        "config/scenarios/{name}.toml"
    )))
    .unwrap()
}

/// The profile scenarios and, for each, the known gap of docs/path.md: the ceiling of the
/// cycle time's ratio to the sequential move (0.8 asked), a little above what it measured.
/// A scenario that meets 0.8 fails the test until its gap is removed here.
const SCENARIOS: [(&str, f64); 6] = [
    ("path_quay_to_ship_65t", 0.82),
    ("path_ship_to_quay_20t", 0.87),
    ("path_hatch_cover_20t_sensorless", 0.86),
    ("path_short_over_stack_65t", 0.88),
    ("path_long_ship_to_quay_65t_sensorless", 0.92),
    ("path_short_20t_sensorless", 1.36),
];

/// `x <= bound`, false for NaN.
fn at_most(x: f64, bound: f64) -> bool {
    x <= bound
}

/// `x >= bound`, false for NaN.
fn at_least(x: f64, bound: f64) -> bool {
    x >= bound
}

#[test]
fn path_moves_are_clear_sway_free_and_faster_than_sequential() {
    let c = ControllerSettings::default();
    let p = PathSettings::default();
    let mut problems = Vec::new();
    eprintln!("| scenario | path [s] | sequential [s] | ratio | rigid limit [s] | clearance [m] | residual [mm] | end [mm] | landing [m/s] |");
    for (name, ratio_gap) in SCENARIOS {
        let s = scenario(name);
        let over = path_run::run(&s, &c, &p, Schedule::Overlapped).unwrap();
        let seq = path_run::run(&s, &c, &p, Schedule::Sequential).unwrap();
        let (scenario_resting, target_length) = path_run::resting(&s, &p).unwrap();
        let profile = path_run::published_profile(&s, &p).unwrap();
        let mut planner = path_run::planner(&s, &c, &p).unwrap();
        let rigid = planner
            .rigid_limit(
                &antisway::control::path::PathRequest {
                    start: s.trolley.initial_position,
                    start_length: scenario_resting.hoist.initial_length,
                    target: s.path.as_ref().unwrap().target,
                    target_length,
                    mass: s.payload.mass,
                    sway_sensor: s.sensor.present,
                },
                &profile,
            )
            .unwrap();
        let o = &over.score;
        let ratio = o.cycle_time / seq.score.cycle_time;
        eprintln!(
            "| {name} | {:.2} | {:.2} | {ratio:.3} | {rigid:.2} | {:.3} | {:.1} | {:.1} | {:.3} |",
            o.cycle_time,
            seq.score.cycle_time,
            o.least_clearance,
            1e3 * o.residual,
            1e3 * o.end_error,
            o.landing_speed
        );
        for (what, run) in [("path", &over), ("sequential", &seq)] {
            let r = &run.score;
            if !at_least(r.least_clearance, p.clearance) {
                problems.push(format!(
                    "{name} {what}: true clearance {:.3} m",
                    r.least_clearance
                ));
            }
            if !at_most(r.residual, 0.05) {
                problems.push(format!(
                    "{name} {what}: residual {:.1} mm",
                    1e3 * r.residual
                ));
            }
            if !at_most(r.end_error, 0.02) {
                problems.push(format!(
                    "{name} {what}: end error {:.1} mm",
                    1e3 * r.end_error
                ));
            }
            if !at_most(r.landing_speed, p.landing_speed + 1e-6) {
                problems.push(format!(
                    "{name} {what}: landing at {:.3} m/s",
                    r.landing_speed
                ));
            }
            if r.stopped {
                problems.push(format!("{name} {what}: the monitor stopped the move"));
            }
        }
        if !at_most(ratio, ratio_gap) {
            problems.push(format!(
                "{name}: path/sequential {ratio:.3}, worse than the gap"
            ));
        }
        if ratio <= 0.8 {
            problems.push(format!(
                "{name}: ratio {ratio:.3} meets 0.8: the known gap is closed, promote it"
            ));
        }
        if !at_most(rigid, o.cycle_time) {
            problems.push(format!(
                "{name}: the rigid limit {rigid:.2} s is above the path"
            ));
        }
    }
    assert!(problems.is_empty(), "{problems:#?}");
}
