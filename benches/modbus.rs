//! One control cycle's Modbus traffic on loopback: read the input block, write the output
//! block (default map: FC 03 of 20 registers at 0, FC 16 of 8 registers at 100), our
//! `plc::Session` against the simulated crane PLC (`sim::SimServer`, tokio-modbus, its
//! plant stepping every wall millisecond) in the same process.
//!
//! Prints criterion's estimate, then a table of per-cycle median / p99 / p99.9 from
//! individually timed cycles, and the same traffic from a pymodbus 3.16 sync client
//! (tests/peers/pymodbus_cycle.py) against the same server in the same run, with ratios.
//!
//!     cargo bench --bench modbus
//!     ANTISWAY_BENCH_CYCLES=50000 cargo bench --bench modbus   # more samples

use std::hint::black_box;
use std::process::Command;
use std::time::{Duration, Instant};

use antisway::plc::{
    PlcInputs, PlcOutputs, RegisterMap, Session, SessionSettings, Signal, StatusWord,
};
use antisway::settings::SimSettings;
use antisway::sim::{RunningSim, SimServer};
use criterion::Criterion;

struct Stats {
    n: usize,
    median: f64,
    p99: f64,
    p999: f64,
}

fn stats(mut us: Vec<f64>) -> Stats {
    us.sort_by(f64::total_cmp);
    let q = |p: f64| us[((p * us.len() as f64) as usize).min(us.len() - 1)];
    Stats {
        n: us.len(),
        median: q(0.5),
        p99: q(0.99),
        p999: q(0.999),
    }
}

fn outputs(i: u16) -> PlcOutputs {
    PlcOutputs {
        acceleration_command: 0.25,
        frequency_hz: 0.0995,
        sway_angle: 0.01,
        daemon_heartbeat: i,
        // Not ACTIVE: the operator keeps the drive, the plant is not pushed around.
        status_word: StatusWord(0),
        hoist_speed_command: 0.0,
    }
}

async fn cycle(session: &mut Session, i: u16) -> PlcInputs {
    let inputs = session.read_inputs().await.expect("read");
    session.write_outputs(&outputs(i)).await.expect("write");
    inputs
}

/// Start the simulator (built-in container cycle, default map) on a free port, on `rt`.
/// Keep the returned value alive: dropping it stops the server.
fn start_server(rt: &tokio::runtime::Runtime) -> (RunningSim, u16) {
    let settings = SimSettings {
        bind: "127.0.0.1:0".into(),
        ..SimSettings::default()
    };
    let sim = rt.block_on(async {
        SimServer::from_settings(&settings)
            .await
            .expect("simulator")
            .spawn()
    });
    let port = sim.local_addr().port();
    (sim, port)
}

fn connect(rt: &tokio::runtime::Runtime, port: u16) -> Session {
    let mut session = Session::new(
        SessionSettings {
            address: format!("127.0.0.1:{port}"),
            request_timeout: Duration::from_secs(1),
            ..SessionSettings::default()
        },
        &RegisterMap::default(),
    )
    .expect("session");
    rt.block_on(session.connect()).expect("connect");
    // The container cycle starts with the load at 30 m of cable.
    assert_eq!(
        rt.block_on(cycle(&mut session, 0))
            .number(Signal::CableLength),
        30.0
    );
    session
}

/// Individually timed cycles (after a 10 % warm-up), inside one `block_on`.
fn timed(rt: &tokio::runtime::Runtime, session: &mut Session, cycles: usize) -> Stats {
    let s = rt.block_on(async {
        for k in 0..(cycles / 10) {
            cycle(session, k as u16).await;
        }
        let mut us = Vec::with_capacity(cycles);
        for k in 0..cycles {
            let t = Instant::now();
            black_box(cycle(session, k as u16).await);
            us.push(t.elapsed().as_secs_f64() * 1e6);
        }
        stats(us)
    });
    let c = session.counters();
    assert_eq!(c.errors.total(), 0, "{c:?}");
    s
}

fn current_thread() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime")
}

fn main() {
    let cycles: usize = std::env::var("ANTISWAY_BENCH_CYCLES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    let loadavg = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();

    // A: client and server share one current-thread runtime (one OS thread).
    let rt_a = current_thread();
    let (_sim_a, port_a) = start_server(&rt_a);
    let mut session_a = connect(&rt_a, port_a);

    // B: the server runs on its own thread and runtime, like a separate PLC process; the
    // pymodbus baseline talks to this one.
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let rt = current_thread();
        let (_sim, port) = start_server(&rt);
        tx.send(port).expect("port");
        rt.block_on(std::future::pending::<()>());
    });
    let port_b = rx.recv().expect("server B port");
    let rt_b = current_thread();
    let mut session_b = connect(&rt_b, port_b);

    let mut criterion = Criterion::default()
        .configure_from_args()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    let mut i = 0u16;
    criterion.bench_function("modbus_cycle/shared_thread", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            black_box(rt_a.block_on(cycle(&mut session_a, i)))
        })
    });
    criterion.bench_function("modbus_cycle/server_thread", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            black_box(rt_b.block_on(cycle(&mut session_b, i)))
        })
    });

    let ours_a = timed(&rt_a, &mut session_a, cycles);
    let ours_b = timed(&rt_b, &mut session_b, cycles);

    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/peers/pymodbus_cycle.py");
    let py_cycles = (cycles / 4).max(1000);
    let py = Command::new("python3")
        .arg(script)
        .arg(port_b.to_string())
        .arg(py_cycles.to_string())
        .output();
    let py = match py {
        Ok(out) if out.status.success() => {
            let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("pymodbus JSON");
            Some(Stats {
                n: v["n"].as_u64().unwrap_or(0) as usize,
                median: v["median_us"].as_f64().unwrap_or(f64::NAN),
                p99: v["p99_us"].as_f64().unwrap_or(f64::NAN),
                p999: v["p999_us"].as_f64().unwrap_or(f64::NAN),
            })
        }
        Ok(out) => {
            eprintln!(
                "pymodbus baseline failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            None
        }
        Err(e) => {
            eprintln!("pymodbus baseline not run (python3: {e})");
            None
        }
    };

    println!();
    println!(
        "one cycle = FC03 20 regs + FC16 8 regs, loopback, simulated PLC (tokio-modbus) in-process"
    );
    println!("load average at start: {}", loadavg.trim());
    println!(
        "{:<44} {:>7} {:>10} {:>10} {:>10}",
        "client (server)", "cycles", "median us", "p99 us", "p99.9 us"
    );
    let row = |name: &str, s: &Stats| {
        println!(
            "{:<44} {:>7} {:>10.1} {:>10.1} {:>10.1}",
            name, s.n, s.median, s.p99, s.p999
        )
    };
    row("antisway Session (same thread as server)", &ours_a);
    row("antisway Session (server on its own thread)", &ours_b);
    if let Some(p) = &py {
        row("pymodbus 3.16 sync client (own thread srv)", p);
        println!(
            "pymodbus / antisway (server on its own thread): median x{:.1}, p99 x{:.1}",
            p.median / ours_b.median,
            p.p99 / ours_b.p99
        );
    }
    for (name, s) in [("same thread", &ours_a), ("own thread", &ours_b)] {
        println!(
            "target p99 < 200 us ({name}): {}",
            if s.p99 < 200.0 { "met" } else { "NOT met" }
        );
    }
    criterion.final_summary();
}
