//! What an operator meets at the command line: `antisway health` for container
//! health checks, one clear error and exit 3 for a busy telemetry port, a killed PLC named as
//! such in the log, and `process_start_time_seconds` under systemd's `ProcSubset=pid`.

use std::net::TcpListener;
use std::process::{Command, Stdio};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::common::{antisway, free_port, http_get, metric, wait_until, Daemon, Sim};

/// A PLC address nothing listens on: the daemon serves HTTP and retries in FAULT.
fn nowhere() -> std::net::SocketAddr {
    std::net::SocketAddr::from(([127, 0, 0, 1], free_port()))
}

#[test]
fn health_exits_0_on_a_live_daemon_and_1_on_none() {
    let d = Daemon::start(nowhere(), &[]);
    let url = format!("http://{}/healthz", d.http);
    let out = antisway().args(["health", "--url", &url]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "ok");

    // Without --url: telemetry.bind from the settings (here the environment), 0.0.0.0 asked
    // on loopback, as in the container.
    let out = antisway()
        .arg("health")
        .env(
            "ANTISWAY__TELEMETRY__BIND",
            format!("0.0.0.0:{}", d.http.port()),
        )
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");

    // --ready: no PLC, so /readyz says 503 and health fails, naming the reason.
    let out = antisway()
        .args(["health", "--ready", "--url"])
        .arg(format!("http://{}/readyz", d.http))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("503") && err.contains("PLC not connected"),
        "{err}"
    );
    drop(d);

    let out = antisway()
        .args(["health", "--timeout-ms", "500", "--url"])
        .arg(format!("http://127.0.0.1:{}/healthz", free_port()))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unhealthy: no answer from"), "{err}");
}

#[test]
fn a_busy_telemetry_port_is_one_line_and_exit_3() {
    let held = TcpListener::bind("127.0.0.1:0").unwrap();
    let bind = held.local_addr().unwrap().to_string();
    for cmd in [vec!["run"], vec!["demo", "--speed", "10"]] {
        let out_dir = std::env::temp_dir().join(format!("antisway-busy-{}", std::process::id()));
        let sim_bind = format!("127.0.0.1:{}", free_port());
        let out = antisway()
            .args(&cmd)
            .args(if cmd[0] == "demo" {
                vec!["--out".to_string(), out_dir.display().to_string()]
            } else {
                vec![]
            })
            .env("ANTISWAY__TELEMETRY__BIND", &bind)
            .env("ANTISWAY__PLC__ADDRESS", nowhere().to_string())
            .env("ANTISWAY__SIM__BIND", &sim_bind)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{cmd:?}: {err}");
        let lines: Vec<&str> = err.lines().filter(|l| l.contains("error")).collect();
        assert_eq!(lines.len(), 1, "{cmd:?}: one error line:\n{err}");
        assert_eq!(
            lines[0].matches("cannot listen for telemetry HTTP").count(),
            1,
            "{cmd:?}: said once: {err}"
        );
        assert!(lines[0].contains(&bind), "{err}");
        // The demo stops at once instead of running the bypass move first.
        assert!(
            !String::from_utf8_lossy(&out.stdout).contains("| residual sway"),
            "{cmd:?}"
        );
        let _ = std::fs::remove_dir_all(&out_dir);
    }
    drop(held);
}

#[test]
fn a_killed_plc_is_logged_as_closed_not_as_an_os_error() {
    let mut sim = Sim::start(free_port(), &[], &[]);
    let d = Daemon::start(sim.addr, &[]);
    let connected = |d: &Daemon| metric(&d.metrics(), "antisway_plc_connected") == Some(1.0);
    assert!(wait_until(Duration::from_secs(10), || connected(&d)).is_some());
    sim.kill();
    assert!(
        wait_until(Duration::from_secs(10), || {
            d.log_text().contains("PLC connection dropped")
        })
        .is_some(),
        "{}",
        d.log_text()
    );
    let log = d.log_text();
    let dropped = log
        .lines()
        .find(|l| l.contains("PLC connection dropped"))
        .unwrap_or_default();
    // EOF/reset/EAGAIN when the read meets the closed socket, or the request timeout (or the
    // cycle's read budget) when it was in flight at the kill: each says what happened,
    // none is an errno.
    assert!(
        dropped.contains("PLC closed the connection / not answering")
            || dropped.contains("PLC not answering")
            || dropped.contains("no answer within"),
        "{dropped}"
    );
    assert!(
        !log.contains("os error 11") && !log.contains("os error 115"),
        "{log}"
    );
}

/// `unshare` (util-linux) with a private mount and pid namespace and procfs mounted with
/// `subset=pid`, as systemd's `ProcSubset=pid` does: /proc/stat is gone.
fn procsubset_works() -> bool {
    if !crate::common::tool_available("unshare") {
        return false;
    }
    let probe = Command::new("unshare")
        .args(["-m", "-p", "-f", "--propagation", "private", "sh", "-c"])
        .arg("mount -t proc -o subset=pid proc /proc && test ! -e /proc/stat && test -e /proc/self/stat")
        .output();
    let ok = probe.map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        // Needs root (CI runs as root); a developer account cannot make the namespaces.
        eprintln!("SKIPPED: cannot mount procfs with subset=pid here (not root?)");
    }
    ok
}

#[test]
fn process_start_time_is_the_launch_time_under_procsubset_pid() {
    if !procsubset_works() {
        return;
    }
    let port = free_port();
    let before = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let mut child = Command::new("unshare")
        .args(["-m", "-p", "-f", "--kill-child", "--propagation", "private"])
        .args(["sh", "-c"])
        .arg(format!(
            "mount -t proc -o subset=pid proc /proc && exec {} run",
            env!("CARGO_BIN_EXE_antisway")
        ))
        .current_dir(std::env::temp_dir())
        .env_remove("RUST_LOG")
        .env("ANTISWAY__PLC__ADDRESS", nowhere().to_string())
        .env("ANTISWAY__TELEMETRY__BIND", format!("127.0.0.1:{port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    let mut body = String::new();
    let up = wait_until(Duration::from_secs(10), || {
        body = http_get(addr, "/metrics")
            .map(|(_, b)| b)
            .unwrap_or_default();
        !body.is_empty()
    });
    let _ = child.kill();
    let _ = child.wait();
    assert!(up.is_some(), "daemon under unshare never served /metrics");
    let after = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let start = metric(&body, "process_start_time_seconds").unwrap();
    // The old code left it at 0 when /proc/stat was hidden.
    assert!(
        start >= before - 1.0 && start <= after,
        "start {start} not within [{before}, {after}]"
    );
}

/// `antisway sim --metrics ADDR`: the simulator's own endpoint (scraped in the compose stack
/// and the end-to-end test) counts connected clients and reports the scan time.
#[test]
fn the_simulator_serves_its_own_metrics() {
    let maddr = std::net::SocketAddr::from(([127, 0, 0, 1], free_port()));
    let sim = Sim::start(free_port(), &["--metrics", &maddr.to_string()], &[]);
    let up = wait_until(Duration::from_secs(10), || {
        http_get(maddr, "/healthz").is_some_and(|(c, b)| c == 200 && b == "ok")
    });
    assert!(up.is_some(), "no /healthz on {maddr}");
    let mut probe = crate::common::Probe::connect(sim.addr).unwrap();
    assert!(probe.holding(0, 4).is_some());
    let text = http_get(maddr, "/metrics").unwrap().1;
    assert_eq!(
        metric(&text, "antisway_sim_connected_clients"),
        Some(1.0),
        "{text}"
    );
    assert!(metric(&text, "antisway_sim_requests_total").unwrap() >= 1.0);
    assert!(metric(&text, "antisway_sim_scans_total").unwrap() >= 1.0);
    // The first timed scan comes with the plant loop's first tick.
    let mut scan = 0.0;
    let timed = wait_until(Duration::from_secs(10), || {
        let t = http_get(maddr, "/metrics").unwrap_or_default().1;
        scan = metric(&t, "antisway_sim_scan_duration_seconds").unwrap_or(0.0);
        scan > 0.0
    });
    assert!(timed.is_some() && scan < 1.0, "scan time {scan}");
    if crate::common::tool_available("promtool") {
        crate::common::promtool_check(&text);
    }
    drop(probe);
    let gone = wait_until(Duration::from_secs(5), || {
        metric(
            &http_get(maddr, "/metrics").unwrap_or_default().1,
            "antisway_sim_connected_clients",
        ) == Some(0.0)
    });
    assert!(gone.is_some(), "a closed client is still counted");
}
