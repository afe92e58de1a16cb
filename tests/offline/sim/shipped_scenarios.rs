//! The simulator's closed-loop must-shows (docs/simulate.md), measured on the nonlinear plant with the real
//! controller in the loop (physics at 1 ms, controller at 10 ms), using the scenario files
//! shipped in config/scenarios/.
//!
//! Residual sway = max |payload x - trolley u| from 5 s to 30 s after the trolley stops.

use std::path::{Path, PathBuf};

use antisway::sim::closed_loop::Run;
use antisway::sim::variant::{run_variant, Variant};
use antisway::sim::{Plant, Scenario};

fn scenario_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios")
}

fn load(name: &str) -> Scenario {
    Scenario::from_file(&scenario_dir().join(format!("{name}.toml"))).unwrap()
}

fn grid() -> Vec<String> {
    let mut v = Vec::new();
    for m in [20, 50, 80] {
        for l in [15, 25, 35] {
            v.push(format!("grid_{m}t_{l}m"));
        }
    }
    v
}

fn run(s: &Scenario, v: Variant) -> Run {
    let r = run_variant(s, v).unwrap();
    assert!(
        r.score.window_complete,
        "{} {v}: residual window cut",
        s.name
    );
    r
}

#[test]
fn every_shipped_scenario_loads_and_runs_open_loop() {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(scenario_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::from_file(&path).unwrap();
            let mut p = Plant::new(&s).unwrap();
            for _ in 0..2000 {
                let m = p.measurements();
                assert!(m.trolley_position.is_finite() && m.mass > 0.0);
                p.step(m.operator_acceleration, 0.01);
            }
            names.push(s.name);
        }
    }
    for n in grid() {
        assert!(names.contains(&n), "missing {n}");
    }
    for n in [
        "hoist_while_travelling",
        "load_cell_error_80t",
        "sensorless",
        "gust",
        "container_cycle",
    ] {
        assert!(names.iter().any(|x| x == n), "missing {n}");
    }
}

#[test]
fn container_cycle_repeats_and_returns_the_trolley() {
    let s = load("container_cycle");
    let mut p = Plant::new(&s).unwrap();
    let c = p.operator().cycle_duration();
    let mut masses = std::collections::BTreeSet::new();
    let mut max_u: f64 = 0.0;
    while p.time() < 2.0 * c - 0.005 {
        let m = p.measurements();
        p.step(m.operator_acceleration, 0.01);
        masses.insert(p.truth().mass as i64);
        max_u = max_u.max(p.truth().trolley.position);
    }
    assert!(!p.operator_done(), "a repeating program never ends");
    assert_eq!(masses.into_iter().collect::<Vec<_>>(), vec![10_000, 40_000]);
    assert!((max_u - 40.0).abs() < 1e-3, "{max_u}");
    let t = p.truth();
    assert!(t.trolley.position.abs() < 1e-3, "{}", t.trolley.position);
    assert!((t.cable_length - 30.0).abs() < 1e-6, "{}", t.cable_length);
}

#[test]
fn open_loop_reference_numbers() {
    // No control, 80 t at 15 m: the uncontrolled residual the controllers are judged by.
    let r = run(&load("grid_80t_15m"), Variant::None);
    let m = r.score;
    assert!(
        (m.transfer_time - 19.33).abs() < 0.15,
        "{}",
        m.transfer_time
    );
    assert!(m.final_position_error.abs() < 1e-3);
    assert!(m.residual_sway > 0.5, "{}", m.residual_sway);
}

/// Must-show 1: Eq. 47-tuned shapers beat Eq. 1-tuned ones on every grid scenario, by 3x on
/// 80 t / 15 m.
#[test]
fn eq47_shapers_beat_eq1_shapers_on_the_grid() {
    let mut table = String::new();
    for name in grid() {
        let s = load(&name);
        for (e1, e47) in [
            (Variant::ZvEq1, Variant::ZvEq47),
            (Variant::ZvdEq1, Variant::ZvdEq47),
        ] {
            let r1 = run(&s, e1).score.residual_sway;
            let r47 = run(&s, e47).score.residual_sway;
            table += &format!(
                "{name} {e1} {:.0} mm, {e47} {:.0} mm\n",
                r1 * 1e3,
                r47 * 1e3
            );
            assert!(r47 < r1, "{table}");
            if name == "grid_80t_15m" {
                assert!(r47 * 3.0 <= r1, "{table}");
            }
        }
    }
    println!("{table}");
}

/// Must-show 2a and 3: SSC feedback alone halves the residual sway on every grid scenario
/// and ends within 5 cm of where the operator's own motion ends.
#[test]
fn ssc_halves_residual_sway_and_does_not_drift() {
    let mut table = String::new();
    for name in grid() {
        let s = load(&name);
        let none = run(&s, Variant::None).score;
        let ssc = run(&s, Variant::SscEq47).score;
        table += &format!(
            "{name}: none {:.0} mm, ssc {:.0} mm (fixed window: {:.0} mm), final error {:.1} mm\n",
            none.residual_sway * 1e3,
            ssc.residual_sway * 1e3,
            ssc.residual_sway_fixed_window * 1e3,
            ssc.final_position_error * 1e3
        );
        assert!(ssc.residual_sway <= 0.5 * none.residual_sway, "{table}");
        assert!(ssc.final_position_error.abs() <= 0.05, "{table}");
    }
    println!("{table}");
}

/// Must-show 2b: after a gust with the trolley at rest (nothing for a shaper to shape).
/// The residual window is 5 s .. 30 s after the gust ends, the same for every variant.
///
/// The shipped defaults (kc = 0.6, c = 0.20, docs/tuning.md) were chosen with this case in
/// view: kc = 0.5, c = 0.26 left 318 mm against 445 mm uncontrolled (only 29 % less).
#[test]
fn ssc_halves_sway_after_a_gust() {
    let s = load("gust");
    let none = run(&s, Variant::None).score;
    let ssc = run(&s, Variant::SscEq47).score;
    let zv = run(&s, Variant::ZvEq47).score;
    println!(
        "gust: none {:.0} mm, zv-eq47 {:.0} mm, ssc {:.0} mm",
        none.residual_sway * 1e3,
        zv.residual_sway * 1e3,
        ssc.residual_sway * 1e3
    );
    assert!(none.residual_sway > 0.2, "{}", none.residual_sway);
    // A shaper has nothing to act on: it leaves the gust's sway as it is.
    assert!((zv.residual_sway - none.residual_sway).abs() < 0.01 * none.residual_sway);
    assert!(ssc.residual_sway <= 0.5 * none.residual_sway);
    assert!(
        ssc.final_position_error.abs() <= 0.05,
        "{}",
        ssc.final_position_error
    );
}

/// Must-show 4: stable while hoisting 15 -> 35 m during the move, tau retuned per cycle.
#[test]
fn ssc_stays_stable_while_hoisting() {
    let s = load("hoist_while_travelling");
    let none = run(&s, Variant::None);
    let ssc = run(&s, Variant::SscEq47);
    println!(
        "hoist: none residual {:.0} mm, ssc residual {:.0} mm, final error {:.1} mm",
        none.score.residual_sway * 1e3,
        ssc.score.residual_sway * 1e3,
        ssc.score.final_position_error * 1e3
    );
    assert!(ssc.score.residual_sway < none.score.residual_sway);
    // Throughout: in every 10 s window after the move the controlled sway is the smaller one.
    let t_end = ssc.samples.last().unwrap().t;
    let mut t = ssc.score.stop_time;
    while t + 10.0 <= t_end {
        let peak = |r: &Run| {
            r.samples
                .iter()
                .filter(|x| x.t >= t && x.t < t + 10.0)
                .map(|x| x.lateral_offset.abs())
                .fold(0.0, f64::max)
        };
        assert!(peak(&ssc) < peak(&none), "window at {t} s");
        t += 10.0;
    }
    assert!(ssc.score.final_position_error.abs() <= 0.05);
}

/// The sensorless SSC still damps (no must-show number in the issue; half is the bar used).
#[test]
fn sensorless_ssc_damps() {
    let s = load("sensorless");
    let none = run(&s, Variant::None).score;
    let ssc = run(&s, Variant::SscEq47).score;
    println!(
        "sensorless: none {:.0} mm, ssc (estimate) {:.0} mm",
        none.residual_sway * 1e3,
        ssc.residual_sway * 1e3
    );
    assert!(ssc.residual_sway <= 0.5 * none.residual_sway);
}

/// A shaped move ends where the operator's own move ends, also while hoisting.
///
/// A shaper that reads its demand history at delays following the current (growing) period
/// no longer integrates to the demand's zero net speed change (an earlier controller drifted
/// by 17..42 m here); the shaper now shapes position, velocity and acceleration together.
#[test]
fn shaped_moves_do_not_drift_while_hoisting() {
    let s = load("hoist_while_travelling");
    for v in [Variant::ZvEq47, Variant::ZvdEq47, Variant::SscZvEq47] {
        let m = run_variant(&s, v).unwrap().score;
        assert!(
            m.final_position_error.abs() <= 0.05,
            "{v}: final position error {:.3} m",
            m.final_position_error
        );
    }
}

/// The command line: table on stdout, CSV and SVG with --out, exit code 2 for bad input.
#[test]
fn simulate_command_writes_tables_csv_and_plots() {
    let exe = env!("CARGO_BIN_EXE_antisway");
    let out = std::env::temp_dir().join(format!("antisway-simulate-{}", std::process::id()));
    let scenario = scenario_dir().join("grid_50t_25m.toml");
    let r = std::process::Command::new(exe)
        .args(["simulate", "--variants", "none,zv-eq47", "--scenario"])
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        stdout.contains("zv-eq47") && stdout.contains("residual"),
        "{stdout}"
    );
    let metrics = std::fs::read_to_string(out.join("grid_50t_25m_metrics.csv")).unwrap();
    assert_eq!(metrics.lines().count(), 3, "{metrics}");
    let series = std::fs::read_to_string(out.join("grid_50t_25m_zv-eq47.csv")).unwrap();
    assert!(series.lines().count() > 8000);
    let svg = std::fs::read_to_string(out.join("grid_50t_25m_sway.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("zv-eq47"));
    std::fs::remove_dir_all(&out).ok();

    let bad = std::process::Command::new(exe)
        .args(["simulate", "--variants", "nope", "--scenario"])
        .arg(&scenario)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let missing = std::process::Command::new(exe)
        .args(["simulate", "--scenario", "/nonexistent/x.toml"])
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/x.toml"));
}
