//! `antisway simulate` as a process: the matrix flags (`--load-cell-error`, `--mode`,
//! `--sensorless`, `--drive-lag`, `--sensor-latency`, `--sensor-noise`), `--json` and
//! `--markdown` with them, and exit code 2 naming the flag for bad values.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_antisway");

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("config/scenarios/{name}.toml"))
}

fn simulate(args: &[&str]) -> Output {
    Command::new(BIN)
        .arg("simulate")
        .arg("--scenario")
        .arg(scenario("grid_50t_25m"))
        .args(args)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn json_lists_every_case_and_variant_with_the_plant_as_run() {
    let o = simulate(&[
        "--json",
        "--variants",
        "default,none",
        "--load-cell-error",
        "0,20",
        "--load-cell-error",
        "-20",
        "--mode",
        "target",
        "--sensorless",
        "--drive-lag",
        "0.2",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let runs = v.as_array().unwrap();
    assert_eq!(runs.len(), 6);
    let cases: Vec<&str> = runs.iter().map(|r| r["case"].as_str().unwrap()).collect();
    assert_eq!(
        cases,
        [
            "grid_50t_25m_lc+0_target_sensorless_lag0.2",
            "grid_50t_25m_lc+0_target_sensorless_lag0.2",
            "grid_50t_25m_lc+20_target_sensorless_lag0.2",
            "grid_50t_25m_lc+20_target_sensorless_lag0.2",
            "grid_50t_25m_lc-20_target_sensorless_lag0.2",
            "grid_50t_25m_lc-20_target_sensorless_lag0.2",
        ]
    );
    let errors: Vec<f64> = runs
        .iter()
        .map(|r| r["load_cell_error_percent"].as_f64().unwrap())
        .collect();
    assert_eq!(errors, [0.0, 0.0, 20.0, 20.0, -20.0, -20.0]);
    for r in runs {
        assert_eq!(r["scenario"], "grid_50t_25m");
        assert_eq!(r["mode"], "target");
        assert_eq!(r["sensor"], false);
        assert_eq!(r["drive_lag_s"], 0.2);
        assert!(r["meets_goal"].is_boolean());
        assert!(r["score"]["residual_sway"].is_number());
        assert!(r["score"]["transfer_time"].is_number());
        assert!(r["transfer_bound_s"].as_f64().unwrap() > 19.33);
        // A positioning move is judged against its target.
        assert_eq!(r["target"]["target"], 40.0);
        assert!(r["target"]["overshoot"].as_f64().unwrap() >= 0.0);
    }
    // The uncontrolled run is the PLC's own trapezoid: it ends on the target.
    let none = &runs[1];
    assert_eq!(none["variant"], "none");
    assert!(none["target"]["end_error"].as_f64().unwrap().abs() < 1e-3);
}

#[test]
fn tables_and_markdown_name_the_cases() {
    let text = stdout(&simulate(&[
        "--variants",
        "none",
        "--mode",
        "joystick",
        "--sensor-latency",
        "0.06",
        "--sensor-noise",
        "0.002",
    ]));
    assert!(
        text.contains("scenario grid_50t_25m_joystick_latency0.06_noise0.002:"),
        "{text}"
    );
    assert!(
        text.contains("joystick mode, sensor latency 0.06 s"),
        "{text}"
    );
    let md = stdout(&simulate(&[
        "--markdown",
        "--variants",
        "none,zv-eq47",
        "--load-cell-error",
        "-20",
        "--mode",
        "target",
    ]));
    assert!(md.contains("**grid_50t_25m_lc-20_target**"), "{md}");
    assert!(md.contains("| zv-eq47 |") && md.contains("|---|"), "{md}");
    assert!(
        md.contains("Target 40.000 m, end error / overshoot"),
        "{md}"
    );
    // Without overrides the scenario keeps its own name.
    let plain = stdout(&simulate(&["--variants", "none"]));
    assert!(plain.contains("scenario grid_50t_25m: "), "{plain}");
}

#[test]
fn out_files_of_each_load_cell_error_do_not_collide_and_json_stays_parseable() {
    let out = std::env::temp_dir().join(format!("antisway-matrix-{}", std::process::id()));
    let o = simulate(&[
        "--json",
        "--variants",
        "none",
        "--load-cell-error",
        "20,-20",
        "--out",
        out.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
    for case in ["grid_50t_25m_lc+20", "grid_50t_25m_lc-20"] {
        let csv = std::fs::read_to_string(out.join(format!("{case}_metrics.csv"))).unwrap();
        assert_eq!(csv.lines().count(), 2, "{csv}");
        assert!(csv.lines().next().unwrap().ends_with("target_overshoot_m"));
        assert!(out.join(format!("{case}_none.csv")).exists());
    }
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn bad_values_exit_2_naming_the_flag() {
    for (args, want) in [
        (&["--drive-lag", "-1"][..], "--drive-lag"),
        (&["--sensor-latency", "9"][..], "--sensor-latency"),
        (&["--sensor-noise", "nan"][..], "--sensor-noise"),
        (&["--load-cell-error", "0,-95"][..], "--load-cell-error"),
        (&["--load-cell-error", "ten"][..], "--load-cell-error"),
        (&["--mode", "sideways"][..], "--mode"),
        (&["--json", "--markdown"][..], "--markdown"),
    ] {
        let o = simulate(&[&["--variants", "none"][..], args].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

#[test]
fn path_mode_reports_the_move_and_its_baselines_and_refuses_a_scenario_without_a_profile() {
    let dir = std::env::temp_dir().join(format!("antisway-path-{}", std::process::id()));
    let path = |args: &[&str]| {
        Command::new(BIN)
            .arg("simulate")
            .args(args)
            .output()
            .unwrap()
    };
    let o = path(&[
        "--mode",
        "path",
        "--json",
        "--scenario",
        scenario("path_short_over_stack_65t").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let r = &v[0];
    assert_eq!(r["scenario"], "path_short_over_stack_65t");
    let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    // The measured path against its own baselines (docs/path.md).
    assert!(
        f("rigid_limit_s") <= f("path_s") && f("path_s") <= f("sequential_s"),
        "{r}"
    );
    assert!(f("least_clearance_m") >= 0.5, "{r}");
    assert_eq!(r["meets_bounds"], true);
    let svg = std::fs::read_to_string(dir.join("path_short_over_stack_65t_path_xz.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("load bottom, path mode"));
    let csv = std::fs::read_to_string(dir.join("path_short_over_stack_65t_path.csv")).unwrap();
    assert!(csv.starts_with("t,trolley_position,load_x,load_bottom,rope_length"));
    let _ = std::fs::remove_dir_all(&dir);
    let o = path(&[
        "--mode",
        "path",
        "--scenario",
        scenario("grid_20t_25m").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("has no [path] section"));
}
