//! `antisway sim` as a process: the announced port serves the map with the command-line
//! settings, SIGTERM stops it cleanly, bad settings exit 2 naming the key.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::time::Duration;

use tokio_modbus::prelude::*;

const BIN: &str = env!("CARGO_BIN_EXE_antisway");

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sim_process_serves_and_stops_on_sigterm() {
    let mut child = Command::new(BIN)
        .args([
            "sim",
            "--bind",
            "127.0.0.1:0",
            "--speed",
            "5",
            "--control-word",
            "0x3",
            "--demand",
            "-0.1",
        ])
        .env_remove("ANTISWAY__SIM__SPEED")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut first = String::new();
    out.read_line(&mut first).unwrap();
    // "antisway sim: Modbus TCP on 127.0.0.1:PORT (scenario ..., speed 5x, watchdog 100 ms
    // wall = 500 ms crane, control word 0x3)"
    let addr: SocketAddr = first
        .split_whitespace()
        .nth(5)
        .and_then(|a| a.parse().ok())
        .unwrap_or_else(|| panic!("no address in {first:?}"));
    assert!(
        first.contains("speed 5x") && first.contains("= 500 ms crane"),
        "{first}"
    );

    let mut ctx = tcp::connect_slave(addr, Slave(1)).await.unwrap();
    tokio::time::sleep(Duration::from_millis(100)).await;
    let w = ctx.read_holding_registers(10, 4).await.unwrap().unwrap();
    let demand = f32::from_bits((u32::from(w[0]) << 16) | u32::from(w[1]));
    assert_eq!(demand, -0.1);
    assert_eq!(w[3], 3, "control word from --control-word 0x3");
    drop(ctx);

    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    let mut last = String::new();
    out.read_line(&mut last).unwrap();
    assert!(
        last.starts_with("antisway sim: stopped at crane time"),
        "{last}"
    );
}

#[test]
fn bad_settings_exit_2_naming_the_key() {
    let run = |args: &[&str], env: &[(&str, &str)]| {
        let mut c = Command::new(BIN);
        c.arg("sim").args(args);
        for (k, v) in env {
            c.env(k, v);
        }
        let out = c.output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, err) = run(&["--speed", "1000", "--bind", "127.0.0.1:0"], &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("sim.speed"), "{err}");
    let (code, err) = run(&["--bind", "nowhere"], &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("sim.bind"), "{err}");
    let (code, err) = run(
        &["--bind", "127.0.0.1:0"],
        &[("ANTISWAY__SIM__SCAN_MS", "2.5")],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("sim.scan_ms"), "{err}");
    let (code, err) = run(
        &[
            "--bind",
            "127.0.0.1:0",
            "--scenario",
            "/nonexistent/scenario.toml",
        ],
        &[],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("/nonexistent/scenario.toml"), "{err}");
}
