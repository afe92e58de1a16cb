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
    ("path_quay_to_ship_65t", 0.83),
    ("path_ship_to_quay_20t", 0.89),
    ("path_hatch_cover_20t_sensorless", 0.83),
    ("path_short_over_stack_65t", 0.87),
    ("path_long_ship_to_quay_65t_sensorless", 0.93),
    ("path_short_20t_sensorless", 0.95),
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
        let rigid = path_run::rigid_limit(&s, &c, &p).unwrap();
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
        if ratio_gap > 0.8 && ratio <= 0.8 {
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

fn env_number<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok()?.parse().ok()
}

/// A random profile scenario: the load on a stack at `x0`, a target stack, up to three
/// stacks between, 20-65 t, with or without a sway sensor.
fn random_scenario(
    x0: f64,
    distance: f64,
    tops: (f64, f64),
    between: &[(f64, f64, f64)],
    mass: f64,
    sensor: bool,
) -> Scenario {
    let xt = x0 + distance;
    let mut obstacles = vec![
        format!(
            r#"{{ from = {:.3}, to = {:.3}, top = {:.3} }}"#,
            x0 - 2.5,
            x0 + 2.5,
            tops.0
        ),
        format!(
            r#"{{ from = {:.3}, to = {:.3}, top = {:.3} }}"#,
            xt - 2.5,
            xt + 2.5,
            tops.1
        ),
    ];
    let (lo, hi) = (x0.min(xt) + 3.0, x0.max(xt) - 3.0);
    for &(at, width, top) in between {
        let from = lo + at * (hi - lo).max(0.0);
        let to = (from + width).min(hi);
        if to > from + 0.5 {
            obstacles.push(format!(
                r#"{{ from = {from:.3}, to = {to:.3}, top = {top:.3} }}"#
            ));
        }
    }
    let text = format!(
        r#"
name = "random_path"
[payload]
mass = {mass}
[hoist]
initial_length = 30.0
max_speed = 3.0
[trolley]
initial_position = {x0}
[sensor]
present = {sensor}
noise = 0.0005
latency = 0.02
sample_period = 0.02
[[operator.steps]]
wait = 1.0
[path]
rail_height = 45.0
target = {xt}
obstacles = [{}]
"#,
        obstacles.join(", ")
    );
    Scenario::from_toml_str(&text, "random").unwrap()
}

proptest::proptest! {
    // A fixed seed, so CI judges the same profiles every run; a longer hunt:
    // PROPTEST_CASES=200 PATH_SEED=7.
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: env_number("PROPTEST_CASES").unwrap_or(24),
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            env_number("PATH_SEED").unwrap_or(20_261_224),
        ),
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// Whatever the profile, the target and the load: the move is refused, or the load
    /// keeps the clearance from everything at every instant (the plant's truth).
    #[test]
    fn a_path_move_is_refused_or_collision_free(
        x0 in -5.0..10.0f64,
        distance in proptest::prop_oneof![-50.0..-10.0f64, 10.0..50.0f64],
        tops in (1.0..20.0f64, 1.0..20.0f64),
        between in proptest::collection::vec((0.0..1.0f64, 2.0..10.0f64, 3.0..30.0f64), 0..4),
        mass in 20e3..65e3f64,
        sensor in proptest::bool::ANY,
    ) {
        let s = random_scenario(x0, distance, tops, &between, mass, sensor);
        match path_run::run(&s, &ControllerSettings::default(), &PathSettings::default(), Schedule::Overlapped) {
            Ok(run) => {
                proptest::prop_assert!(
                    run.score.least_clearance >= PathSettings::default().clearance,
                    "true clearance {:.3} m ({:?})",
                    run.score.least_clearance,
                    run.score
                );
            }
            Err(path_run::PathRunError::Refused(_)) => {}
            Err(e) => proptest::prop_assert!(false, "{e}"),
        }
    }
}
