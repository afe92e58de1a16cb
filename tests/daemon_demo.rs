//! `antisway demo` end to end (sim + daemon in one process), time-scaled with `--speed 10`:
//! it finishes on its own, prints the side-by-side summary with the anti-sway run's residual
//! sway far below bypass, and writes the SVG plots and the CSV.

mod common;

use common::antisway;

#[test]
fn demo_runs_both_moves_and_writes_the_plot() {
    let out_dir = std::env::temp_dir().join(format!("antisway-demo-{}", std::process::id()));
    let out = antisway()
        .args(["demo", "--speed", "10", "--out"])
        .arg(&out_dir)
        .env(
            "ANTISWAY__TELEMETRY__BIND",
            format!("127.0.0.1:{}", common::free_port()),
        )
        .output()
        .unwrap();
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
    // | residual sway (...) | 4144 mm | 56 mm | -99% |
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let mm = |c: &str| -> f64 { c.trim_end_matches(" mm").parse().unwrap() };
    let (bypass, active) = (mm(cells[2]), mm(cells[3]));
    assert!(bypass > 1000.0, "{row}");
    assert!(active <= 0.2 * bypass, "{row}");
    assert!(
        text.contains("mode active"),
        "live progress shows the mode:\n{text}"
    );
    for f in ["sway.svg", "trolley.svg", "runs.csv"] {
        let p = out_dir.join(f);
        assert!(
            std::fs::metadata(&p)
                .map(|m| m.len() > 1000)
                .unwrap_or(false),
            "{}",
            p.display()
        );
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}
