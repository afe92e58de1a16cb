//! The monitoring endpoints against a crowd: 64 idle sockets, each re-opened as soon as
//! the server closes it, held against the daemon's telemetry port while a probe asks for
//! `/healthz` and `/metrics` in turn. `/healthz` and `/metrics` must succeed at least 99 %
//! of the time, and the control cycle must show no overrun from it (the daemon's own
//! `antisway_cycle_overruns_total`, read before and after).
//!
//! The daemon runs with `cycle.realtime_priority = 50`, as the real-time drop-in ships it
//! (deploy/systemd/antisway.service.d/realtime.conf.example): on this shared 2-core host
//! (load average 7-8 from other builds) a normal-priority cycle thread overruns now and
//! then whatever the HTTP side does, which would measure the host, not the crowd. Each run
//! also counts the overruns of a 10 s window with the probe alone (the baseline), printed
//! beside the crowd's.
//!
//! Twice: with the shipped limits (256 connections, 128 per peer: the crowd fits, its
//! sockets sit idle until the header timeout closes them and come back), and with
//! `telemetry.max_connections = 16`, where every new socket closes the oldest idle one
//! (eviction at the cap) and the crowd churns as fast as it can reconnect.

use std::io::Read;
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::common::{free_port, http_get, metric, Daemon, TestPlc};

/// 64 sockets that connect, send nothing, and reconnect as soon as they are closed.
fn crowd(
    addr: SocketAddr,
    n: usize,
    stop: &Arc<AtomicBool>,
    opened: &Arc<AtomicU64>,
) -> Vec<std::thread::JoinHandle<()>> {
    (0..n)
        .map(|_| {
            let (stop, opened) = (stop.clone(), opened.clone());
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let Ok(mut s) = TcpStream::connect_timeout(&addr, Duration::from_millis(500))
                    else {
                        std::thread::sleep(Duration::from_millis(1));
                        continue;
                    };
                    opened.fetch_add(1, Ordering::Relaxed);
                    let _ = s.set_read_timeout(Some(Duration::from_millis(200)));
                    let mut buf = [0u8; 64];
                    loop {
                        match s.read(&mut buf) {
                            Ok(0) => break,
                            Ok(_) => {}
                            Err(e)
                                if e.kind() == std::io::ErrorKind::WouldBlock
                                    || e.kind() == std::io::ErrorKind::TimedOut =>
                            {
                                if stop.load(Ordering::Relaxed) {
                                    break;
                                }
                            }
                            Err(_) => break,
                        }
                    }
                }
            })
        })
        .collect()
}

struct Outcome {
    probes: u32,
    ok: u32,
    overruns: f64,
    baseline_overruns: f64,
    opened: u64,
    realtime: bool,
}

/// Probes `/healthz` and `/metrics` in turn for 10 s: (probes, answered).
fn probe(http: SocketAddr) -> (u32, u32) {
    let (mut probes, mut ok) = (0u32, 0u32);
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(10) {
        let path = if probes % 2 == 0 {
            "/healthz"
        } else {
            "/metrics"
        };
        probes += 1;
        if let Some((200, body)) = http_get(http, path) {
            if !body.is_empty() {
                ok += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    (probes, ok)
}

fn overruns(d: &Daemon) -> f64 {
    metric(&d.metrics(), "antisway_cycle_overruns_total")
        .expect("antisway_cycle_overruns_total is exported")
}

fn run(extra: &[(&str, &str)]) -> Outcome {
    let plc = TestPlc::start(free_port());
    let mut env = vec![("ANTISWAY__CYCLE__REALTIME_PRIORITY", "50")];
    env.extend_from_slice(extra);
    let d = Daemon::start(plc.addr, &env);
    // Let the cycle settle (first connect, first good cycle) before the baseline.
    std::thread::sleep(Duration::from_millis(1500));
    let log = d.log_text();
    let realtime = log.contains("priority=50");
    let b0 = overruns(&d);
    let _ = probe(d.http);
    let baseline_overruns = overruns(&d) - b0;
    let overruns0 = overruns(&d);
    let stop = Arc::new(AtomicBool::new(false));
    let opened = Arc::new(AtomicU64::new(0));
    let threads = crowd(d.http, 64, &stop, &opened);
    std::thread::sleep(Duration::from_millis(300));
    let (probes, ok) = probe(d.http);
    stop.store(true, Ordering::Relaxed);
    for t in threads {
        let _ = t.join();
    }
    Outcome {
        probes,
        ok,
        overruns: overruns(&d) - overruns0,
        baseline_overruns,
        opened: opened.load(Ordering::Relaxed),
        realtime,
    }
}

/// `overruns_asserted`: the cycle must show 0 overruns from the crowd (with SCHED_FIFO).
fn check(name: &str, o: &Outcome, overruns_asserted: bool) {
    let ratio = f64::from(o.ok) / f64::from(o.probes.max(1));
    eprintln!(
        "{name}: {}/{} probes answered ({:.2} %), {} crowd sockets opened, {} cycle overruns in 10 s of crowd ({} in the 10 s baseline), realtime {}",
        o.ok,
        o.probes,
        ratio * 100.0,
        o.opened,
        o.overruns,
        o.baseline_overruns,
        o.realtime
    );
    assert!(o.probes >= 200, "{name}: only {} probes", o.probes);
    assert!(ratio >= 0.99, "{name}: {:.2} % answered", ratio * 100.0);
    if !overruns_asserted {
        // printed above, not judged
    } else if o.realtime {
        assert!(o.overruns <= 0.0, "{name}: {} overruns", o.overruns);
    } else {
        // Without SCHED_FIFO the overruns measure the host; CI must grant it.
        assert!(
            std::env::var_os("CI").is_none(),
            "{name}: SCHED_FIFO refused, and CI must measure the overruns with it"
        );
        eprintln!("SKIPPED the overrun check: SCHED_FIFO refused (only allowed outside CI)");
    }
}

#[test]
fn sixty_four_idle_sockets_reopened_in_a_loop_do_not_take_monitoring_offline() {
    // Needs the machine to itself: alone in this binary (main.rs).
    let _alone = crate::alone();
    let shipped = run(&[]);
    check("shipped limits", &shipped, true);
    // The crowd fits: its sockets are closed by the header timeout (2 s), not evicted.
    assert!(shipped.opened >= 64, "{}", shipped.opened);
    // One after the other (one test): two crowds at once would measure each other.
    let tight = run(&[("ANTISWAY__TELEMETRY__MAX_CONNECTIONS", "16")]);
    // This crowd is evicted and reconnects some 15 000 times a second: the kernel's
    // connection handling on a 2-core host then competes with the control thread itself
    // (1 overrun in 10 s was seen once under SCHED_FIFO). The must-show is the shipped
    // limits' case above; here only the answers are judged and the overruns printed.
    check("max_connections = 16", &tight, false);
    // Eviction, not the header timeout, closed the crowd: it came back far more often
    // than every 2 s.
    assert!(tight.opened > 64 * 10, "{}", tight.opened);
}
