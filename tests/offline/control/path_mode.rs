//! Path mode on the shipped profile scenarios: every move clear of the profile by the
//! plant's truth, landed sway-free on target, against the baselines run in the same test
//! (docs/path.md): (a) the sequential move, (b) a skilled driver's overlapped move with
//! today's joystick anti-sway, (c) the rigid load's physical limit.

use antisway::control::path::{PathSettings, Schedule};
use antisway::control::ControllerSettings;
use antisway::sim::offline::{path_run, skilled_driver};
use antisway::sim::plant::scenario::Scenario;

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(std::path::Path::new(&format!(
        "config/scenarios/{name}.toml"
    )))
    .unwrap()
}

/// The profile scenarios and, for each, the ceilings asked (docs/path.md):
/// - of the cycle time's ratio to the sequential move (a): 0.8;
/// - of its ratio to the skilled driver's move (b): 1.
///
/// A ceiling above what is asked is a known gap, and fails the test once the scenario
/// meets what is asked.
const SCENARIOS: [(&str, f64, f64); 6] = [
    ("path_quay_to_ship_65t", 0.8, 1.0),
    ("path_ship_to_quay_20t", 0.8, 1.0),
    ("path_hatch_cover_20t_sensorless", 0.8, 1.0),
    ("path_short_over_stack_65t", 0.8, 1.0),
    ("path_long_ship_to_quay_65t_sensorless", 0.8, 1.0),
    ("path_short_20t_sensorless", 0.8, 1.0),
];

/// What the skilled driver (b) must do besides keeping the clearance and the landing
/// speed: land within these of the path move's bounds (50 mm residual, 20 mm end), as a
/// driver sees them; and be done within this long [s].
const DRIVER_RESIDUAL: f64 = 0.1;
const DRIVER_END: f64 = 0.05;
const DRIVER_TIME: f64 = 120.0;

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
    let mut drivers = Vec::new();
    eprintln!("| scenario | path [s] | (a) sequential [s] | path/(a) | (b) driver [s] | path/(b) | (c) rigid limit [s] | clearance [m] | residual [mm] | end [mm] | landing [m/s] |");
    for (name, ratio_gap, driver_gap) in SCENARIOS {
        let s = scenario(name);
        let over = path_run::run(&s, &c, &p, Schedule::Overlapped).unwrap();
        let seq = path_run::run(&s, &c, &p, Schedule::Sequential).unwrap();
        let driver = skilled_driver::run(&s, &c, &p).unwrap();
        let rigid = path_run::rigid_limit(&s, &c, &p).unwrap();
        let o = &over.score;
        let b = &driver.run.score;
        let ratio = o.cycle_time / seq.score.cycle_time;
        let vs_driver = o.cycle_time / b.cycle_time;
        eprintln!(
            "| {name} | {:.2} | {:.2} | {ratio:.3} | {:.2} | {vs_driver:.3} | {rigid:.2} | {:.3} | {:.1} | {:.1} | {:.3} |",
            o.cycle_time,
            seq.score.cycle_time,
            b.cycle_time,
            o.least_clearance,
            1e3 * o.residual,
            1e3 * o.end_error,
            o.landing_speed
        );
        drivers.push(format!(
            "| {name} | {:.2} | {:.3} | {:.1} | {:.1} | {:.3} | {} | {:.1} | {:.2} | {:.1} | {:.0} | {:.1} | {} |",
            b.cycle_time,
            b.least_clearance,
            1e3 * b.residual,
            1e3 * b.end_error,
            b.landing_speed,
            driver.corrections,
            driver.height_margin,
            driver.release_lead,
            driver.arrived,
            1e3 * driver.arrival_swing,
            driver.landing_at,
            driver.lower_in_stop
        ));
        if !at_least(b.least_clearance, p.clearance) {
            problems.push(format!(
                "{name} driver: true clearance {:.3} m",
                b.least_clearance
            ));
        }
        if !at_most(b.landing_speed, p.landing_speed + 1e-6) {
            problems.push(format!(
                "{name} driver: landing at {:.3} m/s",
                b.landing_speed
            ));
        }
        if !(at_most(b.residual, DRIVER_RESIDUAL)
            && at_most(b.end_error, DRIVER_END)
            && at_most(b.cycle_time, DRIVER_TIME))
        {
            problems.push(format!("{name} driver: not a skilled landing: {b:?}"));
        }
        if !at_most(vs_driver, driver_gap) {
            problems.push(format!(
                "{name}: path/driver {vs_driver:.3}, worse than the gap"
            ));
        }
        if driver_gap > 1.0 && vs_driver <= 1.0 {
            problems.push(format!(
                "{name}: path/driver {vs_driver:.3} meets 1: the known gap is closed, promote it"
            ));
        }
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
    eprintln!("| (b) skilled driver | time [s] | clearance [m] | residual [mm] | end [mm] | landing [m/s] | corrections | margin [m] | release lead [m] | trolley at rest [s] | swing then [mm] | landing from [s] | lowers in the stop |");
    for d in &drivers {
        eprintln!("{d}");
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

/// A case the randomised hunt found (seed 3): 20 t without a sensor over a 24 m stack.
/// The controller's own solve of the frequency-robust move from the measured rope (0.3 mm
/// off the plan's) landed on another of its solutions, left 0.65 m of swing in the cruise
/// that nothing measured, and the lowering the prediction had found clear took the load
/// 0.24 m into a stack. The controller now runs the plan that was checked.
#[test]
fn a_sensorless_move_runs_the_plan_its_clearance_was_checked_on() {
    let s = random_scenario(
        7.124803459514638,
        33.589232275207955,
        (12.647825597246314, 8.953720325023578),
        &[
            (0.580556685868187, 9.203551835845591, 20.78534501505191),
            (0.2829629674599265, 2.0, 24.298831004280437),
        ],
        20000.0,
        false,
    );
    let c = ControllerSettings::default();
    let p = PathSettings::default();
    let run = path_run::run(&s, &c, &p, Schedule::Overlapped).unwrap();
    let r = &run.score;
    println!("{r:?}");
    assert!(at_least(r.least_clearance, p.clearance), "{r:?}");
    assert!(!r.stopped, "{r:?}");
    assert!(
        at_most(r.residual, 0.05) && at_most(r.end_error, 0.02),
        "{r:?}"
    );
    // The lowering starts in the travel, over the stack's side: the case that needs it.
    assert!(at_most(r.lowering, 13.0), "{r:?}");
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
    /// keeps the clearance from everything at every instant (the plant's truth), and with
    /// a sway sensor lands within 25 mm of the target with at most 50 mm of sway.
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
                // The landings, for docs/path.md: PATH_LANDINGS=1 ... -- --nocapture.
                if std::env::var("PATH_LANDINGS").is_ok() {
                    eprintln!(
                        "landing sensor {sensor} end {:.4} m residual {:.4} m clearance {:.3} m",
                        run.score.end_error, run.score.residual, run.score.least_clearance
                    );
                }
                proptest::prop_assert!(
                    run.score.least_clearance >= PathSettings::default().clearance,
                    "true clearance {:.3} m ({:?})",
                    run.score.least_clearance,
                    run.score
                );
                // With a sensor the landing's holds see the swing: over seeds 1-12 x 300
                // (551 moves with a sensor) the worst ended 20.6 mm off, none with more
                // than 50 mm of sway (docs/path.md "Measured"). Without one they see the
                // model's estimate only, and the landing is not asserted.
                if sensor {
                    proptest::prop_assert!(
                        run.score.end_error <= 0.025 && run.score.residual <= 0.05,
                        "landed {:.4} m off with {:.4} m of sway ({:?})",
                        run.score.end_error,
                        run.score.residual,
                        run.score
                    );
                }
            }
            Err(path_run::PathRunError::Refused(_)) => {}
            Err(e) => proptest::prop_assert!(false, "{e}"),
        }
    }
}

/// Known gap: after the 20 t ship-to-quay move, the load left hanging on the target's
/// rope (the simulated plant has no contact: the load does not set down) keeps swinging
/// and the trolley moves with it, for as long as the run lasts: up to 84 mm from 10 s
/// after the landing on, the trolley +-60 mm (47 mm and +-19 mm while the landing waited
/// 4.8 s at its start for the swing to pass the target: the load now lands about 5 s
/// earlier, with the swing that wait used to let the feedback work on). The move lowers
/// 23 m at 3 m/s in the trolley's stop and leaves the plant's rope bounce and payload
/// rotation ringing (undamped on this plant's ropes: at 45-47 s the payload turns
/// +-35 mrad at about 1.6 Hz, +-4 mrad in the sensor's reading over a pendulum angle of
/// -1 mrad, which the observer follows), and the nonlinear plant trades their energy with
/// the pendulum's: without any trolley motion the sensorless 20 t hatch-cover move's load
/// goes from 5 mm at 33 s to 33 mm at 46 s and back to 11 mm at 61 s (the trolley still
/// within 0.5 mm; sensorless, nothing sees it). With the sensor the feedback acts on it,
/// but does not win. A 40 m grid move at 35 m of rope (no long lowering) stays within 3 mm
/// at rest for 125 s (docs/path.md "Known gaps"). Every row is bounded as measured; the
/// gap's row fails once it is closed.
#[test]
fn known_gap_after_the_20t_ship_to_quay_move_the_load_keeps_swinging_at_rest() {
    let c = ControllerSettings::default();
    let p = PathSettings::default();
    let mut problems = Vec::new();
    // (scenario, the most swing at rest [m] allowed, as measured with a margin; the gap's
    // least)
    let rows = [
        ("path_quay_to_ship_65t", 0.01, None),
        ("path_ship_to_quay_20t", 0.10, Some(0.03)),
        ("path_hatch_cover_20t_sensorless", 0.05, None),
        ("path_short_over_stack_65t", 0.01, None),
        ("path_long_ship_to_quay_65t_sensorless", 0.01, None),
        ("path_short_20t_sensorless", 0.02, None),
    ];
    for (name, most, gap) in rows {
        let s = scenario(name);
        let request_at = path_run::section(&s).unwrap().request_at;
        let run = path_run::run(&s, &c, &p, Schedule::Overlapped).unwrap();
        let landed = request_at + run.score.cycle_time;
        let from = landed + 10.0;
        let at_rest: Vec<_> = run.samples.iter().filter(|x| x.t >= from).collect();
        let swing = at_rest
            .iter()
            .map(|x| x.lateral_offset.abs())
            .fold(0.0, f64::max);
        let creep = at_rest
            .iter()
            .map(|x| x.trolley)
            .fold(f64::NEG_INFINITY, f64::max)
            - at_rest
                .iter()
                .map(|x| x.trolley)
                .fold(f64::INFINITY, f64::min);
        let end = at_rest.last().map_or(f64::NAN, |x| x.t);
        eprintln!(
            "{name}: landed {landed:.2} s; from {from:.1} s to {end:.1} s the load swings up to {:.1} mm, the trolley within {:.1} mm",
            swing * 1e3,
            creep * 1e3
        );
        if !at_rest
            .iter()
            .all(|x| x.lateral_offset.is_finite() && x.trolley.is_finite())
        {
            problems.push(format!("{name}: a sample at rest is not finite"));
        }
        if at_rest.len() < 500 {
            problems.push(format!("{name}: only {} samples at rest", at_rest.len()));
        }
        if !at_most(swing, most) {
            problems.push(format!("{name}: {swing} m of swing at rest > {most}"));
        }
        if let Some(least) = gap {
            if !at_least(swing, least) {
                problems.push(format!(
                    "{name}: {swing} m of swing at rest: the known gap is closed, promote it"
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{problems:#?}");
}
