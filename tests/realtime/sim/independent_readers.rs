//! Independent peers read the simulated crane PLC: a pymodbus 3 client
//! (`tests/peers/sim_reader.py`) and `mbpoll`. Both must decode the same physical values
//! the simulator's own truth says, and see the documented exceptions.

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use antisway::settings::SimSettings;
use antisway::sim::plc_logic::DriveSource;
use antisway::sim::{RunningSim, SimServer};

async fn start(settings: SimSettings) -> RunningSim {
    let s = SimSettings {
        bind: "127.0.0.1:0".into(),
        ..settings
    };
    SimServer::from_settings(&s).await.unwrap().spawn()
}

/// Runs a command to completion off the async runtime; (exit ok, stdout, stderr).
async fn run(cmd: &'static str, args: Vec<String>) -> (bool, String, String) {
    tokio::task::spawn_blocking(move || {
        let out = Command::new(cmd).args(&args).output().unwrap_or_else(|e| {
            panic!("cannot run {cmd} (is it installed? .ci/run installs it): {e}")
        });
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    })
    .await
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(
    missing_pymodbus,
    ignore = "python3 with pymodbus is not installed (.ci/run installs it)"
)]
async fn pymodbus_client_reads_and_decodes_the_simulator() {
    if !crate::common::pymodbus_available() {
        return;
    }
    let sim = start(SimSettings::default()).await;
    let port = sim.local_addr().port();
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/peers/sim_reader.py");
    let (ok, stdout, stderr) = run(
        "python3",
        vec![
            script.display().to_string(),
            "127.0.0.1".into(),
            port.to_string(),
        ],
    )
    .await;
    assert!(ok, "pymodbus peer failed:\n{stdout}\n{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let num = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
    let snap = sim.handle().snapshot();
    // The script ran during the first seconds of the container cycle: 40 t box picked up at
    // 30 m, trolley parked at 0.
    assert_eq!(num("cable_length"), 30.0);
    assert_eq!(snap.truth.cable_length, 30.0);
    assert_eq!(num("true_mass"), 40_000.0);
    assert!((num("mass") - 40_000.0).abs() < 1_200.0, "{v}");
    assert_eq!(num("trolley_position"), 0.0);
    assert_eq!(num("control_word"), 1.0);
    assert_eq!(num("drive_source"), 0.0);
    let beats = &v["plc_heartbeat"];
    let (a, b) = (beats[0].as_u64().unwrap(), beats[1].as_u64().unwrap());
    let t = &v["crane_time"];
    let scans = (t[1].as_f64().unwrap() - t[0].as_f64().unwrap()) / 0.01;
    assert!(
        ((b.wrapping_sub(a) % 65536) as f64 - scans).abs() <= 2.0,
        "heartbeat {a} -> {b} over {scans} scans"
    );
    assert_eq!(v["exceptions"]["unserved"], 2);
    assert_eq!(v["exceptions"]["plc_owned"], 2);
    // The script's half-second as a daemon was forwarded...
    assert_eq!(num("daemon_drive_source"), 1.0);
    assert!((num("daemon_drive_command") - 0.2).abs() < 1e-6);
    assert_eq!(snap.handovers, 1);
    // ...and once it exited, its frozen heartbeat tripped the watchdog.
    let t0 = std::time::Instant::now();
    loop {
        let s = sim.handle().snapshot();
        if s.source == DriveSource::Operator {
            assert_eq!(s.watchdog_trips, 1);
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(3), "{s:#?}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    sim.stop().await.unwrap();
}

/// `[N]: value` lines of mbpoll's output.
fn mbpoll_values(stdout: &str) -> Vec<(u32, f64)> {
    stdout
        .lines()
        .filter_map(|l| {
            let (r, v) = l.trim().strip_prefix('[')?.split_once("]:")?;
            Some((r.parse().ok()?, v.trim().parse().ok()?))
        })
        .collect()
}

fn mbpoll_args(port: u16, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = ["-m", "tcp", "-a", "1", "-1", "-o", "2", "-p"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    a.push(port.to_string());
    a.extend(extra.iter().map(|s| s.to_string()));
    a.push("127.0.0.1".into());
    a
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(
    missing_mbpoll,
    ignore = "mbpoll is not installed (.ci/run installs it)"
)]
async fn mbpoll_reads_the_simulator() {
    if !crate::common::tool_available("mbpoll") {
        return;
    }
    let sim = start(SimSettings {
        operator_demand: Some(0.0),
        ..SimSettings::default()
    })
    .await;
    let port = sim.local_addr().port();
    tokio::time::sleep(Duration::from_millis(100)).await;

    // Six big-endian floats from PDU address 0 (mbpoll -0: zero-based references).
    let (ok, out, err) = run(
        "mbpoll",
        mbpoll_args(port, &["-0", "-r", "0", "-c", "6", "-t", "4:float", "-B"]),
    )
    .await;
    assert!(ok, "{out}\n{err}");
    let v = mbpoll_values(&out);
    let regs: Vec<u32> = v.iter().map(|(r, _)| *r).collect();
    assert_eq!(regs, vec![0, 2, 4, 6, 8, 10], "{out}");
    let snap = sim.handle().snapshot();
    // A parked crane: trolley at 0, 30 m of cable, the 10 t spreader, demand 0.
    assert_eq!(v[0].1, 0.0);
    assert_eq!(v[2].1, 30.0);
    assert_eq!(snap.truth.cable_length, 30.0);
    assert!((v[3].1 - 10_000.0).abs() < 1_200.0, "{out}");
    assert!(v[4].1.abs() < 0.01, "{out}");
    assert_eq!(v[5].1, 0.0);

    // The same cable length by mbpoll's default 1-based reference number: 5 = PDU 4.
    let (ok, out, _) = run(
        "mbpoll",
        mbpoll_args(port, &["-r", "5", "-c", "1", "-t", "4:float", "-B"]),
    )
    .await;
    assert!(ok);
    assert_eq!(mbpoll_values(&out), vec![(5, 30.0)], "{out}");

    // Heartbeat and control word (16-bit), twice: the heartbeat advances.
    let words = || run("mbpoll", mbpoll_args(port, &["-0", "-r", "12", "-c", "2"]));
    let (ok1, out1, _) = words().await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    let (ok2, out2, _) = words().await;
    assert!(ok1 && ok2);
    let (a, b) = (mbpoll_values(&out1), mbpoll_values(&out2));
    assert_eq!((a[1], b[1]), ((13, 1.0), (13, 1.0)), "control word");
    assert!(b[0].1 - a[0].1 >= 10.0, "heartbeat {a:?} -> {b:?}");

    // The truth block: crane time and true mass as input-register floats.
    let (ok, out, _) = run(
        "mbpoll",
        mbpoll_args(port, &["-0", "-r", "300", "-c", "7", "-t", "3:float", "-B"]),
    )
    .await;
    assert!(ok);
    let t = mbpoll_values(&out);
    assert!(t[0].1 > 0.3, "{out}");
    assert_eq!(t[5], (310, 10_000.0));

    // Exceptions as mbpoll reports them.
    let (ok, out, err) = run("mbpoll", mbpoll_args(port, &["-0", "-r", "22", "-c", "1"])).await;
    assert!(!ok);
    assert!(
        format!("{out}{err}").contains("Illegal data address"),
        "{out}\n{err}"
    );
    let mut write = mbpoll_args(port, &["-0", "-r", "4"]);
    write.push("0".into());
    let (ok, out, err) = run("mbpoll", write).await;
    assert!(
        !ok,
        "a write to the PLC-owned cable length must fail: {out}"
    );
    assert!(format!("{out}{err}").contains("Illegal data address"));
    // A write to the daemon heartbeat register is accepted and seen by the PLC.
    let mut write = mbpoll_args(port, &["-0", "-r", "106"]);
    write.push("4242".into());
    let (ok, out, err) = run("mbpoll", write).await;
    assert!(ok && out.contains("Written 1 references"), "{out}\n{err}");
    tokio::time::sleep(Duration::from_millis(50)).await;
    assert_eq!(sim.handle().snapshot().daemon.daemon_heartbeat, 4242);
    sim.stop().await.unwrap();
}
