use crate::plc::Signal;
use std::collections::HashMap;
use std::io::Write;

use super::*;

fn env(pairs: &[(&str, &str)]) -> HashMap<String, String> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

fn file(text: &str) -> tempfile_like::TempToml {
    tempfile_like::TempToml::new(text)
}

/// A throwaway TOML file under the target dir (no tempfile crate needed).
mod tempfile_like {
    use super::*;
    pub struct TempToml(pub PathBuf);
    impl TempToml {
        pub fn new(text: &str) -> Self {
            static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
            let n = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let p = std::env::temp_dir()
                .join(format!("antisway-settings-{}-{n}.toml", std::process::id()));
            let mut f = std::fs::File::create(&p).unwrap();
            f.write_all(text.as_bytes()).unwrap();
            Self(p)
        }
    }
    impl Drop for TempToml {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }
}

#[test]
fn defaults_are_valid_and_round_trip_through_toml() {
    let s = Settings::default();
    s.validate().unwrap();
    let text = s.to_toml().unwrap();
    let back: Settings = toml::from_str(&text).unwrap();
    assert_eq!(back, s);
    assert_eq!(s.cycle.period_ms, 10.0);
    assert_eq!(s.plc.address, "127.0.0.1:5020");
    assert_eq!(s.telemetry.bind, "127.0.0.1:9187");
}

#[test]
fn no_file_and_no_env_gives_defaults() {
    let l = load_from(None, &[], env(&[])).unwrap();
    assert_eq!(l.file, FileLayer::None);
    assert_eq!(l.settings, Settings::default());
}

#[test]
fn file_then_env_layering() {
    let f =
        file("[cycle]\nperiod_ms = 5\nrecovery_cycles = 7\n[plc]\naddress = \"127.0.0.1:1502\"\n");
    let l = load_from(
        Some(&f.0),
        &[],
        env(&[
            ("ANTISWAY__CYCLE__PERIOD_MS", "2"),
            ("ANTISWAY__TELEMETRY__LOG_FORMAT", "json"),
            ("ANTISWAY__CRANE__K", "2e6"),
            ("UNRELATED", "x"),
        ]),
    )
    .unwrap();
    assert_eq!(l.settings.cycle.period_ms, 2.0, "env beats file");
    assert_eq!(
        l.settings.cycle.recovery_cycles,
        Some(7),
        "file beats defaults"
    );
    assert_eq!(l.settings.plc.address, "127.0.0.1:1502");
    assert_eq!(l.settings.telemetry.log_format, LogFormat::Json);
    assert_eq!(l.settings.crane.k, 2e6);
    assert_eq!(
        l.settings.crane.d,
        CraneParams::default().d,
        "untouched key keeps default"
    );
}

#[test]
fn search_path_uses_first_existing_file() {
    let f = file("[sim]\nspeed = 4.0\n");
    let l = load_from(
        None,
        &[PathBuf::from("/nonexistent/x.toml"), f.0.clone()],
        env(&[]),
    )
    .unwrap();
    assert_eq!(l.file, FileLayer::Found(f.0.clone()));
    assert_eq!(l.settings.sim.speed, 4.0);
}

#[test]
fn out_of_range_value_names_the_key() {
    let f = file("[cycle]\nperiod_ms = 0\n");
    let e = load_from(Some(&f.0), &[], env(&[]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cycle.period_ms: must be between 1 and 1000, got 0"),
        "{e}"
    );
}

#[test]
fn every_problem_is_listed() {
    let f = file("[cycle]\nperiod_ms = 0.5\n[plc]\naddress = \"plc\"\nbackoff_min_ms = 5000\n[crane]\nk = -1\n");
    let e = load_from(Some(&f.0), &[], env(&[]))
        .unwrap_err()
        .to_string();
    for key in [
        "cycle.period_ms",
        "plc.address",
        "plc.backoff_max_ms",
        "crane.k",
    ] {
        assert!(e.contains(&format!("{key}:")), "missing {key} in {e}");
    }
}

#[test]
fn unknown_key_in_file_is_rejected_and_named() {
    let f = file("[cycle]\nperiod_msec = 5\n");
    let e = load_from(Some(&f.0), &[], env(&[]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cycle.period_msec: unknown key"), "{e}");
    let f = file("[cycel]\nperiod_ms = 5\n");
    let e = load_from(Some(&f.0), &[], env(&[]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cycel"), "{e}");
}

#[test]
fn bad_env_override_is_named() {
    let e = load_from(None, &[], env(&[("ANTISWAY__CYCLE__PERIOD_MS", "0")]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cycle.period_ms"), "{e}");
    let e = load_from(None, &[], env(&[("ANTISWAY__CYCLE__PERIOD_MS", "fast")]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cycle.period_ms"), "{e}");
    let e = load_from(None, &[], env(&[("ANTISWAY__CYCLE__BOGUS", "1")]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cycle.bogus: unknown key"), "{e}");
    let e = load_from(None, &[], env(&[("ANTISWAY__CRANE__K", "NaN")]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("crane.k"), "{e}");
}

#[test]
fn missing_explicit_file_is_an_error() {
    let e = load_from(Some(Path::new("/nonexistent/antisway.toml")), &[], env(&[]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/antisway.toml"), "{e}");
}

#[test]
fn a_map_in_the_file_replaces_the_default_map() {
    let f = file(
        "[plc.map]\nunit_id = 3\n[plc.map.trolley_position]\naddress = 0\n[plc.map.trolley_velocity]\naddress = 2\n\
         [plc.map.cable_length]\naddress = 4\n[plc.map.mass]\naddress = 6\n[plc.map.operator_acceleration]\naddress = 10\n\
         [plc.map.plc_heartbeat]\naddress = 12\n[plc.map.control_word]\naddress = 13\n[plc.map.acceleration_command]\naddress = 100\n\
         [plc.map.daemon_heartbeat]\naddress = 106\n[plc.map.status_word]\naddress = 107\n",
    );
    let l = load_from(
        Some(&f.0),
        &[],
        env(&[("ANTISWAY__PLC__MAP__MASS__SCALE", "10")]),
    )
    .unwrap();
    let m = &l.settings.plc.map;
    assert_eq!(m.unit_id, 3);
    assert!(
        m.spec(Signal::SwayAngle).is_none(),
        "no sway sensor: left out of the map"
    );
    assert_eq!(
        m.spec(Signal::Mass).unwrap().scale,
        10.0,
        "env still overrides map keys"
    );
}

#[test]
fn map_errors_name_the_key() {
    let e = load_from(
        None,
        &[],
        env(&[("ANTISWAY__PLC__MAP__MASS__ADDRESS", "2")]),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("plc.map.mass.address"), "{e}");
    let e = load_from(
        None,
        &[],
        env(&[("ANTISWAY__PLC__MAP__MASS__WORD_ORDER", "xyzw")]),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("plc.map.mass.word_order"), "{e}");
}

#[test]
fn controller_section_is_layered_and_checked() {
    let f = file("[controller]\ngain = 0.3\n[controller.limits]\nmax_jerk = 2.0\n");
    let l = load_from(
        Some(&f.0),
        &[],
        env(&[("ANTISWAY__CONTROLLER__SHAPER", "zvd")]),
    )
    .unwrap();
    assert_eq!(l.settings.controller.gain, 0.3);
    assert_eq!(l.settings.controller.limits.max_jerk, 2.0);
    assert_eq!(
        l.settings.controller.shaper,
        crate::control::ShaperKind::Zvd
    );
    let e = load_from(None, &[], env(&[("ANTISWAY__CONTROLLER__GAIN", "1.5")]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("controller.gain: must be in (0, 1), got 1.5"),
        "{e}"
    );
    let e = load_from(
        None,
        &[],
        env(&[("ANTISWAY__CONTROLLER__CABLE_LENGTH_MIN", "1.9")]),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("controller.cable_length_min"), "{e}");
}

/// Every key (dotted path) of a TOML table.
fn keys(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => keys(sub, &path, out),
            _ => out.push(path),
        }
    }
}

#[test]
fn config_default_toml_is_the_defaults_and_documents_every_key() {
    let text = std::fs::read_to_string(REPO_FILE).unwrap();
    let parsed: Settings = toml::from_str(&text).unwrap();
    assert_eq!(
        parsed,
        Settings::default(),
        "config/default.toml drifted from the built-in defaults"
    );
    let mut want = Vec::new();
    keys(
        &toml::Table::try_from(Settings::default()).unwrap(),
        "",
        &mut want,
    );
    let mut have = Vec::new();
    keys(&toml::from_str(&text).unwrap(), "", &mut have);
    want.sort();
    have.sort();
    assert_eq!(have, want, "config/default.toml must list every key");
    // every `key = value` line has a comment line right above it
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim();
        if !t.is_empty() && !t.starts_with('#') && !t.starts_with('[') {
            let above = lines.get(i.wrapping_sub(1)).map(|s| s.trim()).unwrap_or("");
            assert!(
                above.starts_with('#'),
                "line {}: `{t}` has no comment above it",
                i + 1
            );
        }
    }
}

/// Defect: `period_ms = true` was taken as 1.0, `recovery_cycles = 1.5` as 2 and
/// `heartbeat_timeout_ms = "500"` as 500, in the file and in the environment. Each is an
/// error naming its key.
#[test]
fn wrong_value_types_are_errors_naming_the_key_in_file_and_env() {
    let cases = [
        ("cycle", "period_ms", "true", "TRUE"),
        ("cycle", "recovery_cycles", "1.5", "1.5"),
        ("cycle", "heartbeat_timeout_ms", "\"500\"", "five hundred"),
        ("plc", "address", "5020", ""),
    ];
    for (section, key, file_value, env_value) in cases {
        let full = format!("{section}.{key}");
        let f = file(&format!("[{section}]\n{key} = {file_value}\n"));
        let e = load_from(Some(&f.0), &[], env(&[]))
            .unwrap_err()
            .to_string();
        assert!(e.contains(&full), "file {full} = {file_value}: {e}");
        if !env_value.is_empty() {
            let var = format!(
                "ANTISWAY__{}__{}",
                section.to_uppercase(),
                key.to_uppercase()
            );
            let e = load_from(None, &[], env(&[(&var, env_value)]))
                .unwrap_err()
                .to_string();
            assert!(e.contains(&full), "env {var}={env_value}: {e}");
        }
    }
    // the right types still load, an integer for a float key included
    let f = file("[cycle]\nperiod_ms = 5\nrecovery_cycles = 3\n");
    let l = load_from(
        Some(&f.0),
        &[],
        env(&[("ANTISWAY__CYCLE__HEARTBEAT_TIMEOUT_MS", "400")]),
    )
    .unwrap();
    assert_eq!(l.settings.cycle.period_ms, 5.0);
    assert_eq!(l.settings.cycle.heartbeat_timeout_ms, 400.0);
    // a string key keeps the text as written
    let l = load_from(
        None,
        &[],
        env(&[("ANTISWAY__PLC__ADDRESS", "127.0.0.1:1502")]),
    )
    .unwrap();
    assert_eq!(l.settings.plc.address, "127.0.0.1:1502");
}

/// Defect: `controller.limits.max_acceleration = 1e6` was accepted.
#[test]
fn command_limits_have_physical_upper_bounds() {
    for (key, v) in [
        ("max_acceleration", "1e6"),
        ("max_jerk", "1000.0"),
        ("max_speed", "50.0"),
        ("max_correction", "100.0"),
    ] {
        let f = file(&format!("[controller.limits]\n{key} = {v}\n"));
        let e = load_from(Some(&f.0), &[], env(&[]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("controller.limits.{key}")),
            "{key}: {e}"
        );
    }
}

#[test]
fn cycle_timing_and_realtime_keys_are_checked_by_name() {
    let f = file(
        "[cycle]\nmax_coast_ms = 80\nrecovery_ms = -1\nrealtime_priority = 120\ncpu_affinity = [4096]\n",
    );
    let e = load_from(Some(&f.0), &[], env(&[]))
        .unwrap_err()
        .to_string();
    for key in [
        "cycle.max_coast_ms: must be <= cycle.max_input_age_ms (50 ms)",
        "cycle.recovery_ms:",
        "cycle.realtime_priority:",
        "cycle.cpu_affinity: CPU 4096",
    ] {
        assert!(e.contains(key), "missing {key} in {e}");
    }
    // The old cycle count still works and means cycles of the period.
    let f = file("[cycle]\nperiod_ms = 5\nrecovery_cycles = 10\n");
    let l = load_from(Some(&f.0), &[], env(&[])).unwrap();
    assert!((l.settings.cycle.recovery_s() - 0.05).abs() < 1e-12);
    assert!((Settings::default().cycle.recovery_s() - 0.2).abs() < 1e-12);
}

/// `controller.recovery_time` is deprecated: still accepted (a number; a wrong type is an
/// error like any key's), named with what replaces it, and used nowhere.
#[test]
fn the_controllers_recovery_time_is_accepted_deprecated_and_unused() {
    assert!(Settings::default().deprecated_keys().is_empty());
    let f = file("[controller]\nrecovery_time = 3.0\n[cycle]\nrecovery_ms = 150\n");
    let l = load_from(Some(&f.0), &[], env(&[])).unwrap();
    assert_eq!(l.settings.controller.recovery_time, Some(3.0));
    assert!((l.settings.cycle.recovery_s() - 0.15).abs() < 1e-12);
    let d = l.settings.deprecated_keys();
    assert_eq!(d.len(), 1);
    assert_eq!(d[0].key, "controller.recovery_time");
    assert!(d[0].replaced_by.contains("cycle.recovery_ms"), "{d:?}");
    let f = file("[controller]\nrecovery_time = \"1\"\n");
    let e = load_from(Some(&f.0), &[], env(&[]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller.recovery_time"), "{e}");
    let f = file("[cycle]\nrecovery_cycles = 10\n");
    let l = load_from(Some(&f.0), &[], env(&[])).unwrap();
    assert_eq!(l.settings.deprecated_keys()[0].key, "cycle.recovery_cycles");
}

#[test]
fn input_trust_window_keys_are_checked_by_name() {
    let f = file(
        "[cycle]\nperiod_ms = 1\nmax_mode_changes_per_s = 0\nmode_steady_ms = -5\ninvalid_window_ms = 5000\nmax_invalid_share = 1.5\n",
    );
    let e = load_from(Some(&f.0), &[], env(&[]))
        .unwrap_err()
        .to_string();
    for key in [
        "cycle.max_mode_changes_per_s: must be between 1 and 50, got 0",
        "cycle.mode_steady_ms:",
        "cycle.invalid_window_ms: must span at most 1024 cycles",
        "cycle.max_invalid_share:",
    ] {
        assert!(e.contains(key), "missing {key} in {e}");
    }
    // From the environment too, and a fraction is no count.
    let e = load_from(
        None,
        &[],
        env(&[("ANTISWAY__CYCLE__MAX_MODE_CHANGES_PER_S", "2.5")]),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("cycle.max_mode_changes_per_s"), "{e}");
    let l = load_from(
        None,
        &[],
        env(&[("ANTISWAY__CYCLE__MAX_MODE_CHANGES_PER_S", "8")]),
    )
    .unwrap();
    assert_eq!(l.settings.cycle.max_mode_changes_per_s, 8);
    assert_eq!(Settings::default().cycle.invalid_window_reads(), 100);
}

#[test]
fn link_and_telemetry_crowd_limits_are_checked_and_named() {
    let f =
        file("[plc]\nmax_reconnects_per_minute = 0\n[telemetry]\nmax_connections_per_peer = 0\n");
    let e = load_from(Some(&f.0), &[], env(&[]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("plc.max_reconnects_per_minute: must be between 1 and 600, got 0"),
        "{e}"
    );
    assert!(
        e.contains("telemetry.max_connections_per_peer: must be between 1 and 4096, got 0"),
        "{e}"
    );
    let f = file("[plc]\nmax_reconnects_per_minute = 601\n");
    let e = load_from(Some(&f.0), &[], env(&[]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("plc.max_reconnects_per_minute:"), "{e}");
    let ok = load_from(None, &[], env(&[])).unwrap();
    assert_eq!(ok.settings.plc.max_reconnects_per_minute, 12);
    assert_eq!(ok.settings.telemetry.max_connections, 256);
    assert_eq!(ok.settings.telemetry.max_connections_per_peer, 128);
}

/// One place says which period is which: the ticker waits the wall period, the controller
/// integrates the crane period (`time_scale` crane seconds per wall second).
#[test]
fn the_cycle_period_accessors_separate_wall_and_crane_time() {
    let f = file("[cycle]\nperiod_ms = 10.0\ntime_scale = 4.0\n");
    let s = load_from(Some(&f.0), &[], env(&[])).unwrap().settings;
    assert!((s.cycle.wall_period_s() - 0.010).abs() <= 1e-12);
    assert!((s.cycle.crane_period_s() - 0.040).abs() <= 1e-12);
    assert_eq!(s.cycle.wall_period(), std::time::Duration::from_millis(10));
    let d = Settings::default();
    assert_eq!(d.cycle.wall_period_s(), d.cycle.crane_period_s());
}
