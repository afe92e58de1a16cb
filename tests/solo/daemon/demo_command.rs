//! `antisway demo` end to end (sim + daemon in one process), time-scaled with `--speed 5`
//! (the fastest at which the daemon still runs its shipped 10 ms crane cycle: 2 ms wall):
//! it finishes on its own, prints the side-by-side summary with the anti-sway run's residual
//! sway far below bypass and the moves' end points where they belong, and writes the SVG
//! plots and the CSV.

use crate::common::antisway;

#[test]
fn demo_runs_both_moves_and_writes_the_plot() {
    // Needs the machine to itself: alone in this binary (main.rs).
    let _alone = crate::alone();
    let out_dir = std::env::temp_dir().join(format!("antisway-demo-{}", std::process::id()));
    // The simulated PLC listens where sim.bind says (ANTISWAY__SIM__BIND), as the README
    // tells: a Modbus client reaches it there while the demo runs.
    let sim = std::net::SocketAddr::from(([127, 0, 0, 1], crate::common::free_port()));
    let child = antisway()
        .args(["demo", "--speed", "5", "--out"])
        .arg(&out_dir)
        .env(
            "ANTISWAY__TELEMETRY__BIND",
            format!("127.0.0.1:{}", crate::common::free_port()),
        )
        .env("ANTISWAY__SIM__BIND", sim.to_string())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let reached = crate::common::wait_until(std::time::Duration::from_secs(20), || {
        crate::common::Probe::connect(sim)
            .and_then(|mut p| p.holding(0, 2))
            .is_some()
    });
    let out = child.wait_with_output().unwrap();
    assert!(
        reached.is_some(),
        "no simulated PLC on {sim} during the demo"
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let row = text
        .lines()
        .find(|l| l.starts_with("| residual sway"))
        .unwrap_or_else(|| panic!("no summary in\n{text}"));
    // | residual sway (...) | 4144 mm | 4 mm | -100% | 4 mm | -100% |
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let mm = |c: &str| -> f64 { c.trim_end_matches(" mm").parse().unwrap() };
    let (bypass, active, target) = (mm(cells[2]), mm(cells[3]), mm(cells[5]));
    assert!(bypass > 1000.0, "{row}");
    // The tender goal: within 50 mm from 5 s after the stop, in both modes.
    assert!(active <= 50.0 && target <= 50.0, "{row}");
    // ... in the operator's time: transfer within the rigid-body minimum (19.33 s) + 0.5 T
    // (T = 9.91 s at 25 m / 50 t): 24.3 s. Measured 22.7 s joystick, 21.7 s target mode.
    let row = text
        .lines()
        .find(|l| l.starts_with("| transfer time"))
        .unwrap_or_else(|| panic!("no transfer row in\n{text}"));
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let s = |c: &str| -> f64 { c.trim_end_matches(" s").parse().unwrap() };
    let (bypass, active, target) = (s(cells[2]), s(cells[3]), s(cells[5]));
    assert!((bypass - 19.4).abs() < 0.3, "{row}");
    assert!(active <= 24.3 && target <= 24.3, "{row}");
    // Where the moves end: target mode within 20 mm of the target (measured 1..3 mm). The
    // joystick run samples the operator's demand once a cycle over a real-time loopback
    // link, so its end point spreads with the host's timing (1..4 mm at 2x and 4x on an idle
    // host, -61 mm once at 5x in a CI run): only a gross bound here; the 50 mm goal is
    // asserted in the deterministic harness (tests/offline/control/productive_matrix.rs, tests/offline/daemon/contract_cycles.rs).
    let row = text
        .lines()
        .find(|l| l.starts_with("| final position error"))
        .unwrap_or_else(|| panic!("no end-error row in\n{text}"));
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let m = |c: &str| -> f64 { c.trim_end_matches(" m").parse().unwrap() };
    let (joystick, target) = (m(cells[3]), m(cells[5]));
    assert!(joystick.abs() <= 0.2 && target.abs() <= 0.02, "{row}");
    assert!(text.contains(&format!("simulated PLC on {sim}")), "{text}");
    assert!(
        text.contains("mode active"),
        "live progress shows the mode:\n{text}"
    );
    // The path-mode move over Modbus: landed, clear of the profile on the plant's truth.
    let path_cell = |prefix: &str, unit: &str| -> f64 {
        let row = text
            .lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no {prefix:?} row in\n{text}"));
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        cells[2]
            .trim_end_matches(unit)
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("{row}"))
    };
    let cycle = path_cell("| path: cycle time", " s");
    let clearance = path_cell("| path: least true clearance", " m");
    let end = path_cell("| path: end error", " mm");
    let sway = path_cell("| path: sway over the landing", " mm");
    let landing = path_cell("| path: fastest lowering", " m/s");
    // Measured in the harness: 41.7 s, 0.76 m, 3 mm, 3 mm, 0.30 m/s.
    assert!(cycle <= 45.0, "path cycle time {cycle}");
    assert!(clearance >= 0.5, "path clearance {clearance}");
    assert!(
        end <= 20.0 && sway <= 50.0,
        "path end {end} mm, sway {sway} mm"
    );
    assert!(landing <= 0.31, "path landing {landing}");
    for f in [
        "path_xz.svg",
        "sway.svg",
        "sway_residual.svg",
        "trolley.svg",
        "command.svg",
        "runs.csv",
    ] {
        let p = out_dir.join(f);
        assert!(
            std::fs::metadata(&p)
                .map(|m| m.len() > 1000)
                .unwrap_or(false),
            "{}",
            p.display()
        );
    }
    // Every column of runs.csv carries its unit.
    let csv = std::fs::read_to_string(out_dir.join("runs.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap_or_default(),
        "run,t_s,trolley_position_m,trolley_velocity_m_per_s,lateral_offset_m,sway_angle_rad,\
         drive_command_m_per_s2,operator_acceleration_m_per_s2,frequency_hz"
    );
    // The plots mark the stops, the band and the residual windows, and the command plot
    // holds the operator's demand.
    let sway = std::fs::read_to_string(out_dir.join("sway.svg")).unwrap();
    for label in [
        "trolley stop, bypass",
        "trolley stop, anti-sway",
        "trolley stop, target mode",
        "±50 mm band",
        "residual window, anti-sway",
        "residual window, target mode",
    ] {
        assert!(sway.contains(label), "sway.svg has no {label:?}");
    }
    let command = std::fs::read_to_string(out_dir.join("command.svg")).unwrap();
    assert!(command.contains("operator&apos;s demand") || command.contains("operator's demand"));
    let _ = std::fs::remove_dir_all(&out_dir);
}
