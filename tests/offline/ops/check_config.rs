//! `antisway run` / `antisway check-config` refuse bad settings with exit code 2 and the key
//! named, before anything is started (no socket bound, no PLC contacted).

use crate::common::{antisway, free_port};

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!(
        "antisway-cfgtest-{}-{name}.toml",
        std::process::id()
    ));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_config_file_exits_2_naming_the_key() {
    let p = write("bad-period", "[cycle]\nperiod_ms = 0\n");
    for cmd in ["run", "check-config"] {
        let out = antisway().args([cmd, "--config"]).arg(&p).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd}: {err}");
        assert!(
            err.contains("cycle.period_ms: must be between 1 and 1000, got 0"),
            "{cmd}: {err}"
        );
    }
    let p = write("typo", "[plc]\nadress = \"127.0.0.1:502\"\n");
    let out = antisway()
        .args(["run", "--config"])
        .arg(&p)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("plc.adress: unknown key"), "{err}");
}

#[test]
fn bad_environment_override_exits_2_naming_the_key() {
    // The telemetry port must stay free: nothing is started on a bad setting.
    let port = free_port();
    let out = antisway()
        .arg("run")
        .env("ANTISWAY__TELEMETRY__BIND", format!("127.0.0.1:{port}"))
        .env("ANTISWAY__CONTROLLER__GAIN", "1.7")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("controller.gain: must be in (0, 1), got 1.7"),
        "{err}"
    );
    assert!(
        std::net::TcpListener::bind(("127.0.0.1", port)).is_ok(),
        "port was taken"
    );

    let out = antisway()
        .arg("check-config")
        .env("ANTISWAY__PLC__REQUEST_TIMEOUT_MS", "soon")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("plc.request_timeout_ms"), "{err}");
}

#[test]
fn check_config_prints_the_effective_settings() {
    let p = write("good", "[cycle]\nperiod_ms = 5\n");
    let out = antisway()
        .args(["check-config", "--config"])
        .arg(&p)
        .env("ANTISWAY__SIM__SPEED", "3")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    let parsed: toml::Table = toml::from_str(&text).unwrap();
    assert_eq!(parsed["cycle"]["period_ms"].as_float(), Some(5.0));
    assert_eq!(parsed["sim"]["speed"].as_float(), Some(3.0));
    assert_eq!(
        parsed["plc"]["map"]["status_word"]["address"].as_integer(),
        Some(107)
    );
}

/// The `[sim]` section is checked the same way by every command that loads the settings:
/// its ranges by the settings tree, its scenario file by the simulator's own check, both
/// in the one list of problems (exit 2, nothing started).
#[test]
fn a_bad_sim_section_is_refused_alike_by_check_config_run_and_sim() {
    let cases = [
        (
            "sim-speed",
            "[sim]\nspeed = 0.0\n",
            vec!["sim.speed: 0 is out of range: use 0.01 ..= 100"],
        ),
        (
            "sim-scenario",
            "[sim]\nscenario_file = \"/nonexistent/antisway-scenario.toml\"\n",
            vec!["sim.scenario_file: cannot read scenario file /nonexistent/antisway-scenario.toml"],
        ),
        (
            "sim-both",
            "[cycle]\nperiod_ms = 0\n[sim]\nscenario_file = \"/nonexistent/antisway-scenario.toml\"\n",
            vec![
                "cycle.period_ms: must be between 1 and 1000, got 0\nsim.scenario_file: cannot read scenario file",
            ],
        ),
    ];
    for (name, text, expected) in cases {
        let p = write(name, text);
        let mut first: Option<String> = None;
        for cmd in ["check-config", "run", "sim"] {
            let out = antisway().args([cmd, "--config"]).arg(&p).output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr).to_string();
            assert_eq!(out.status.code(), Some(2), "{name} {cmd}: {err}");
            for e in &expected {
                assert!(err.contains(e), "{name} {cmd}: {err}");
            }
            match &first {
                None => first = Some(err),
                Some(f) => assert_eq!(&err, f, "{name}: {cmd} differs from check-config"),
            }
        }
    }
}
