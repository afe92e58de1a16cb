//! The daemon and the simulator against what fault injection found them weak to, each
//! through the real interfaces (the daemon binary on loopback Modbus TCP against a
//! register-image PLC, real signals, real HTTP clients, the simulator binary under a low
//! open-file limit): a large operator demand, a PLC refusing writes, every catchable
//! signal, half-sent HTTP requests at SIGTERM, slowloris connections, `accept()` failures,
//! the wrong PLC at the address. Every test here failed on the code before its fix
//! (docs/reliability.md lists what each one was).

use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use crate::common::{free_port, http_get, metric, wait_until, Daemon, Probe, TestPlc};
use antisway::plc::StatusWord as W;

const CW: usize = 13;
const DEMAND: usize = 10;
const CMD: usize = 100;
const STATUS: usize = 107;

fn active_daemon(extra: &[(&str, &str)]) -> (TestPlc, Daemon) {
    let plc = TestPlc::start(free_port());
    // A register image has no trolley: it reads parked whatever is written, which is
    // consistent only with a command of 0 (a demand would be a velocity that never
    // follows the drive: `inconsistent_input`, docs/safety.md). Demand 0, parked.
    plc.image.set_f32(DEMAND, 0.0);
    let mut env = vec![("ANTISWAY__CYCLE__RECOVERY_CYCLES", "10")];
    env.extend_from_slice(extra);
    let d = Daemon::start(plc.addr, &env);
    plc.image.set_u16(CW, 0b01);
    assert!(
        wait_until(Duration::from_secs(5), || plc.image.u16(STATUS) & W::ACTIVE
            != 0)
        .is_some(),
        "never ACTIVE; log:\n{}",
        d.log_text()
    );
    (plc, d)
}

fn fault_count(d: &Daemon, reason: &str) -> Option<f64> {
    metric(
        &d.metrics(),
        &format!("antisway_faults_total{{reason=\"{reason}\"}}"),
    )
}

/// Over the wire: a PLC demand of 5 m/s^2 in bypass used to be written as 5.0. A demand
/// the validator accepts (within 2 x `controller.limits.max_acceleration`) is written
/// clamped to the limit and flagged; one beyond that is an invalid input (the one range
/// table, `plc/plausible.rs`): FAULT `invalid_input`, and the bypass writes 0, never the
/// rejected value.
#[test]
fn a_large_operator_demand_is_written_clamped_and_flagged() {
    let plc = TestPlc::start(free_port());
    plc.image.set_f32(DEMAND, 1.8);
    let d = Daemon::start(plc.addr, &[]);
    assert!(
        wait_until(Duration::from_secs(5), || plc.image.f32(CMD) != 0.0).is_some(),
        "no command written; log:\n{}",
        d.log_text()
    );
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(plc.image.f32(CMD), 1.0, "max_acceleration is 1 m/s^2");
    assert_ne!(plc.image.u16(STATUS) & W::COMMAND_LIMITED, 0);
    plc.image.set_f32(DEMAND, -1.9);
    assert!(wait_until(Duration::from_secs(2), || plc.image.f32(CMD) == -1.0).is_some());
    assert!(
        metric(&d.metrics(), "antisway_command_limited_total")
            .expect("antisway_command_limited_total is exported")
            > 10.0
    );
    assert_eq!(
        fault_count(&d, "invalid_input"),
        Some(0.0),
        "{}",
        d.metrics()
    );
    // 5 m/s^2 is beyond the range: rejected, counted once, and 0 written.
    plc.image.set_f32(DEMAND, 5.0);
    assert!(
        wait_until(Duration::from_secs(2), || {
            plc.image.f32(CMD) == 0.0 && fault_count(&d, "invalid_input") == Some(1.0)
        })
        .is_some(),
        "command {}, metrics:\n{}",
        plc.image.f32(CMD),
        d.metrics()
    );
    assert_ne!(plc.image.u16(STATUS) & W::FAULT, 0);
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(plc.image.f32(CMD), 0.0);
    assert_eq!(fault_count(&d, "invalid_input"), Some(1.0));
}

/// A PLC answering every write with exception 02 or 06 used to leave the daemon ACTIVE and
/// ready, with nothing logged and no fault counted.
#[test]
fn a_refused_write_is_a_fault_not_ready_counted_and_logged_once() {
    let (plc, mut d) = active_daemon(&[]);
    assert_eq!(d.readyz().0, 200);
    plc.reject_writes.store(2, Ordering::Relaxed);
    let took = wait_until(Duration::from_secs(3), || {
        fault_count(&d, "write_rejected") == Some(1.0) && d.readyz().0 == 503
    });
    assert!(
        took.is_some(),
        "no write_rejected fault; metrics:\n{}\nlog:\n{}",
        d.metrics(),
        d.log_text()
    );
    // the reason changes its code (busy): the same episode
    plc.reject_writes.store(6, Ordering::Relaxed);
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(fault_count(&d, "write_rejected"), Some(1.0));
    assert!(d.readyz().1.contains("fault"), "{:?}", d.readyz());
    plc.reject_writes.store(0, Ordering::Relaxed);
    // writes arrive again: FAULT written first (the PLC bypasses), then ACTIVE after the
    // hysteresis
    assert!(
        wait_until(Duration::from_secs(2), || plc.image.u16(STATUS) & W::FAULT
            != 0)
        .is_some()
    );
    assert!(wait_until(Duration::from_secs(3), || d.readyz().0 == 200).is_some());
    assert!(
        wait_until(Duration::from_secs(3), || plc.image.u16(STATUS) & W::ACTIVE
            != 0)
        .is_some()
    );
    let log = d.log_text();
    assert_eq!(
        log.matches("PLC refused the command write;").count(),
        1,
        "one line per episode:\n{log}"
    );
    assert_eq!(d.terminate(), Some(0));
}

/// SIGHUP, SIGUSR1 and SIGQUIT used to kill the daemon without the bypass write. HUP
/// and USR2 are ignored with a log line, USR1 writes the flight recording; QUIT and the other terminating signals stop
/// like SIGTERM (bypass written, exit 0).
#[test]
fn every_catchable_signal_is_ignored_with_a_log_line_or_stops_with_the_bypass() {
    let (plc, mut d) = active_daemon(&[]);
    for sig in ["HUP", "USR1", "USR2"] {
        let pid = d.child.id().to_string();
        Command::new("kill")
            .args([&format!("-{sig}"), &pid])
            .status()
            .unwrap();
        std::thread::sleep(Duration::from_millis(300));
        assert!(d.child_alive(), "SIG{sig} killed the daemon");
        // USR1 writes the flight recording (docs/commissioning.md); HUP and USR2 are
        // ignored. Each is logged and none stops the daemon.
        let expected = if sig == "USR1" {
            "SIGUSR1 received: writing the flight recording".to_string()
        } else {
            format!("SIG{sig} received: ignored")
        };
        assert!(d.log_text().contains(&expected), "{sig}: {}", d.log_text());
        assert_ne!(plc.image.u16(STATUS) & W::ACTIVE, 0, "still ACTIVE");
    }
    drop(d);
    drop(plc);
    // 37 = SIGRTMIN + 3 on Linux (glibc's SIGRTMIN is 34): a real-time signal
    for sig in ["QUIT", "ALRM", "XCPU", "37"] {
        let (plc, mut d) = active_daemon(&[]);
        assert_eq!(d.signal(sig), Some(0), "SIG{sig}: log:\n{}", d.log_text());
        assert_eq!(
            plc.image.u16(STATUS),
            0,
            "SIG{sig}: bypass status written before the exit"
        );
        assert!(d.log_text().contains("received: stopping (bypass first)"));
    }
}

/// SIGTERM used to hang while a client held a half-sent HTTP request (the server waited
/// for it). The daemon exits within a second whatever HTTP clients do.
#[test]
fn sigterm_exits_within_a_second_while_clients_hold_half_sent_requests() {
    let (plc, mut d) = active_daemon(&[]);
    let mut held = Vec::new();
    for i in 0..10 {
        let mut s = TcpStream::connect(d.http).unwrap();
        if i % 2 == 0 {
            s.write_all(b"GET /metrics HTTP/1.1\r\nHost: x\r\n")
                .unwrap();
        }
        held.push(s);
    }
    std::thread::sleep(Duration::from_millis(100));
    let t0 = Instant::now();
    let code = d.terminate();
    let took = t0.elapsed();
    assert_eq!(code, Some(0), "log:\n{}", d.log_text());
    assert!(took < Duration::from_secs(1), "exit took {took:?}");
    assert_eq!(plc.image.u16(STATUS), 0, "bypass status written");
}

/// Whether the peer has closed `s` (EOF or reset) within `wait`.
fn closed_by_peer(s: &mut TcpStream, wait: Duration) -> bool {
    s.set_read_timeout(Some(wait)).unwrap();
    let mut buf = [0u8; 256];
    loop {
        match s.read(&mut buf) {
            Ok(0) => return true,
            Ok(_) => continue, // a response (e.g. 408/400) before the close
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return false
            }
            Err(_) => return true,
        }
    }
}

/// 500 slowloris connections used to stay open (no header timeout, no cap). Now the
/// connections beyond the cap are refused, the others are closed after the header timeout,
/// /metrics answers during the attack, and the PLC link never notices (no fault, no
/// reconnect).
#[test]
fn slowloris_and_idle_connections_are_closed_and_the_plc_link_holds() {
    let (plc, mut d) = active_daemon(&[
        ("ANTISWAY__TELEMETRY__HEADER_TIMEOUT_MS", "300"),
        ("ANTISWAY__TELEMETRY__MAX_CONNECTIONS", "16"),
    ]);
    let m0 = d.metrics();
    let overruns0 = metric(&m0, "antisway_cycle_overruns_total")
        .expect("antisway_cycle_overruns_total is exported");
    let cycles0 = metric(&m0, "antisway_cycles_total").expect("antisway_cycles_total is exported");
    let mut conns = Vec::new();
    for i in 0..300 {
        let Ok(mut s) = TcpStream::connect(d.http) else {
            continue;
        };
        if i % 2 == 0 {
            let _ = s.write_all(b"GET /metrics HTTP/1.1\r\nX-Slow: ");
        }
        conns.push(s);
    }
    // concurrent scrapers while the slow clients hold on
    let http = d.http;
    let scrapers: Vec<_> = (0..8)
        .map(|_| {
            std::thread::spawn(move || {
                let t0 = Instant::now();
                let mut ok = 0;
                while t0.elapsed() < Duration::from_secs(2) {
                    if let Some((200, _)) = http_get(http, "/metrics") {
                        ok += 1;
                    }
                }
                ok
            })
        })
        .collect();
    std::thread::sleep(Duration::from_millis(1200));
    let open: usize = conns
        .iter_mut()
        .map(|s| usize::from(!closed_by_peer(s, Duration::from_millis(20))))
        .sum();
    assert_eq!(
        open,
        0,
        "{open} of {} held connections still open",
        conns.len()
    );
    let scrapes: u32 = scrapers.into_iter().map(|t| t.join().unwrap()).sum();
    assert!(scrapes > 0, "no /metrics answer during the attack");
    let m = d.metrics();
    // The link holds: no FAULT and ACTIVE throughout (below). On a starved 2-core host one
    // read can time out (the simulator shares the cores with 8 scrapers): the session then
    // resets the link, and the cycle coasts through it (seen once in CI: 1 timeout, 1
    // reconnect, 1 coasted cycle, 0 faults). More than that would be the attack's doing.
    let reconnects = metric(&m, "antisway_plc_reconnects_total").unwrap_or(f64::NAN);
    eprintln!("PLC reconnects during the HTTP attack: {reconnects}");
    assert!(reconnects <= 1.0, "{m}");
    let faults: f64 = m
        .lines()
        .filter(|l| l.starts_with("antisway_faults_total{"))
        .filter_map(|l| l.rsplit_once(' ')?.1.parse::<f64>().ok())
        .sum();
    assert_eq!(faults, 0.0, "{m}");
    assert_ne!(plc.image.u16(STATUS) & W::ACTIVE, 0);
    let overruns = metric(&m, "antisway_cycle_overruns_total")
        .expect("antisway_cycle_overruns_total is exported")
        - overruns0;
    let cycles =
        metric(&m, "antisway_cycles_total").expect("antisway_cycles_total is exported") - cycles0;
    eprintln!(
        "cycle overruns during the HTTP attack: {overruns} of {cycles} cycles ({scrapes} \
         scrapes served)"
    );
    // The cycle runs on its own thread: the attack must not stall it (before, the loop
    // shared the HTTP runtime). A few late cycles are the 2-core host's: 8 scraper threads,
    // 300 sockets and the daemon share it (3-4 of ~200 cycles seen). Whether a cycle is
    // late is timing, not behaviour: the bound is loose.
    assert!(
        cycles > 100.0,
        "the cycle stalled: {cycles} cycles in the attack"
    );
    assert!(
        overruns <= 0.1 * cycles,
        "the HTTP attack delayed control cycles: {overruns} of {cycles}"
    );
    assert!(d.child_alive());
    assert_eq!(d.terminate(), Some(0));
}

/// The simulator used to exit on an accept() error ("Too many open files"). Now it
/// backs off and keeps serving; its existing clients' state is the simulator's own.
#[test]
fn the_simulator_keeps_serving_when_accept_fails() {
    let port = free_port();
    let bind = format!("127.0.0.1:{port}");
    let exe = env!("CARGO_BIN_EXE_antisway");
    let mut cmd = Command::new("sh");
    cmd.args([
        "-c",
        &format!("ulimit -n 40 && exec {exe} sim --bind {bind}"),
    ])
    .current_dir(std::env::temp_dir())
    .stdout(Stdio::null())
    .stderr(Stdio::null());
    let mut child = cmd.spawn().unwrap();
    let addr: std::net::SocketAddr = bind.parse().unwrap();
    assert!(wait_until(Duration::from_secs(10), || Probe::connect(addr).is_some()).is_some());
    // exhaust its descriptors
    let mut held = Vec::new();
    for _ in 0..80 {
        if let Ok(s) = TcpStream::connect_timeout(&addr, Duration::from_millis(200)) {
            held.push(s);
        }
    }
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        matches!(child.try_wait(), Ok(None)),
        "the simulator exited: {:?}",
        child.try_wait()
    );
    drop(held);
    let served = wait_until(Duration::from_secs(5), || {
        Probe::connect(addr)
            .and_then(|mut p| p.holding(0, 2))
            .is_some()
    });
    assert!(served.is_some(), "the simulator does not serve any more");
    assert!(matches!(child.try_wait(), Ok(None)));
    let _ = child.kill();
    let _ = child.wait();
}

/// The daemon used to trust whatever answered at `plc.address`. With
/// `plc.expected_crane_id` set, a PLC whose crane id register holds another value is a FAULT
/// `wrong_plc`: never ACTIVE, nothing written to it, counted and logged once; the right id
/// connects.
#[test]
fn a_plc_with_the_wrong_crane_id_is_never_written_and_never_active() {
    let plc = TestPlc::start(free_port());
    plc.image.set_f32(DEMAND, 0.2);
    plc.image.set_u16(CW, 0b01);
    plc.image.set_u16(22, 7);
    let d = Daemon::start(
        plc.addr,
        &[
            ("ANTISWAY__PLC__EXPECTED_CRANE_ID", "3"),
            ("ANTISWAY__CYCLE__RECOVERY_CYCLES", "10"),
        ],
    );
    assert!(
        wait_until(Duration::from_secs(3), || fault_count(&d, "wrong_plc")
            == Some(1.0))
        .is_some(),
        "no wrong_plc fault; log:\n{}",
        d.log_text()
    );
    std::thread::sleep(Duration::from_millis(500));
    for a in 100..108 {
        assert_eq!(plc.image.u16(a), 0, "register {a} written on the wrong PLC");
    }
    assert_eq!(d.readyz().0, 503);
    assert_eq!(fault_count(&d, "wrong_plc"), Some(1.0));
    assert!(d
        .log_text()
        .contains("wrong PLC: crane id register 22 reads 7"));
    // the right crane
    plc.image.set_u16(22, 3);
    assert!(
        wait_until(Duration::from_secs(5), || plc.image.u16(STATUS) & W::ACTIVE
            != 0)
        .is_some(),
        "never ACTIVE with the right crane id; log:\n{}",
        d.log_text()
    );
}
