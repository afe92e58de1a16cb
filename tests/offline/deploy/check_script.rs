//! `deploy/check.sh` (systemd-analyze verify + security, promtool config/rules/tests, dashboard
//! PromQL, docker-compose config) as part of `cargo test`, so CI cannot forget it.

use std::process::Command;

use crate::common::tool_available;

#[test]
fn deploy_files_validate() {
    let tools = [
        "systemd-analyze",
        "promtool",
        "amtool",
        "docker-compose",
        "python3",
    ];
    // Every tool is looked up (each missing one is named), then the check runs if all are.
    if !tools.map(tool_available).iter().all(|&found| found) {
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/check.sh");
    let out = Command::new("bash").arg(script).output().unwrap();
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "deploy/check.sh failed:\n{log}");
    assert!(log.contains("deploy/check.sh: all checks passed"), "{log}");
}

/// The check is not a rubber stamp: a unit with a typo, a missing RestartPreventExitStatus=2
/// or a RUST_LOG override fails it, naming the problem; for both shipped units.
#[test]
#[cfg_attr(
    missing_systemd_analyze,
    ignore = "systemd-analyze is not installed (.ci/run installs it)"
)]
fn a_broken_unit_fails_the_check() {
    if !tool_available("systemd-analyze") {
        return;
    }
    for unit in ["antisway.service", "antisway@.service"] {
        let good = std::fs::read_to_string(format!(
            "{}/deploy/systemd/{unit}",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        for (what, from, to, expect) in [
            ("bad Type", "Type=notify", "Type=notifyy", "service type"),
            (
                "unknown key",
                "Restart=on-failure",
                "Restart=on-failure\nRestartt=always",
                "Restartt",
            ),
            (
                "restart loop on a bad setting",
                "RestartPreventExitStatus=2\n",
                "",
                "RestartPreventExitStatus=2 missing",
            ),
            (
                "RUST_LOG override",
                "Group=antisway\n",
                "Group=antisway\nEnvironment=RUST_LOG=info\n",
                "RUST_LOG",
            ),
        ] {
            let dir = std::env::temp_dir().join(format!(
                "antisway-unit-{}-{}-{}",
                std::process::id(),
                unit.len(),
                what.len()
            ));
            std::fs::create_dir_all(&dir).unwrap();
            let path = dir.join(unit);
            assert!(good.contains(from), "{unit}: {from}");
            std::fs::write(&path, good.replacen(from, to, 1)).unwrap();
            let out = Command::new("bash")
                .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/check.sh"))
                .env("ANTISWAY_CHECK_UNIT", &path)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(
                !out.status.success(),
                "{unit}, {what}: check.sh passed a broken unit"
            );
            assert!(err.contains(expect), "{unit}, {what}: {err}");
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}
