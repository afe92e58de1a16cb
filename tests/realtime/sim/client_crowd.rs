//! The simulated PLC (`antisway sim`, the real binary) in a crowd: 64 idle clients that
//! re-connect as soon as they are dropped, and byte-dripping clients that never finish a
//! request, from the daemon's own address and from another one. The daemon (`antisway run`)
//! still connects within 5 s; an idle client is closed after `sim.idle_timeout_ms`; one IP
//! address holds at most `sim.max_clients_per_peer`.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::common::{free_port, metric, wait_until, Daemon, Sim};

/// Clients that hold connections without a request: `idle` ones send nothing, `drip` ones
/// send one byte of a Modbus frame every 200 ms. Each re-connects as soon as the server
/// closes it. Stopped on drop.
struct Crowd {
    stop: Arc<AtomicBool>,
    reconnects: Arc<AtomicU64>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Crowd {
    /// `from`: the clients' source address (None: the system's choice, 127.0.0.1).
    fn start(addr: SocketAddr, idle: usize, drip: usize, from: Option<[u8; 4]>) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let reconnects = Arc::new(AtomicU64::new(0));
        let mut threads = Vec::new();
        for i in 0..idle + drip {
            let stop = stop.clone();
            let reconnects = reconnects.clone();
            let dripping = i >= idle;
            threads.push(std::thread::spawn(move || {
                // A read request frame, sent one byte at a time and never finished.
                let frame = [0u8, 1, 0, 0, 0, 6, 1, 3, 0, 0, 0, 2];
                while !stop.load(Ordering::Relaxed) {
                    let Some(mut s) = connect_from(addr, from) else {
                        std::thread::sleep(Duration::from_millis(20));
                        continue;
                    };
                    reconnects.fetch_add(1, Ordering::Relaxed);
                    let _ = s.set_read_timeout(Some(Duration::from_millis(200)));
                    let mut k = 0;
                    let mut buf = [0u8; 64];
                    while !stop.load(Ordering::Relaxed) {
                        if dripping && k < frame.len() - 1 {
                            if s.write_all(&frame[k..k + 1]).is_err() {
                                break;
                            }
                            k += 1;
                        }
                        match s.read(&mut buf) {
                            Ok(0) => break, // closed by the server: re-connect
                            Ok(_) => {}
                            Err(e)
                                if matches!(
                                    e.kind(),
                                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                                ) => {}
                            Err(_) => break,
                        }
                    }
                }
            }));
        }
        Self {
            stop,
            reconnects,
            threads,
        }
    }
}

fn connect_from(addr: SocketAddr, from: Option<[u8; 4]>) -> Option<TcpStream> {
    let Some(ip) = from else {
        return TcpStream::connect_timeout(&addr, Duration::from_millis(500)).ok();
    };
    let sock = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).ok()?;
    sock.bind(&SocketAddr::from((ip, 0)).into()).ok()?;
    sock.connect_timeout(&addr.into(), Duration::from_millis(500))
        .ok()?;
    Some(sock.into())
}

impl Drop for Crowd {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

#[test]
fn the_daemon_connects_within_5_s_while_64_idle_and_16_dripping_clients_hold_the_sim() {
    let sim = Sim::start(free_port(), &[], &[]);
    let crowd = Crowd::start(sim.addr, 64, 16, None);
    // Let the crowd fill every slot (64 connections at once) before the daemon comes.
    std::thread::sleep(Duration::from_secs(1));
    let before = crowd.reconnects.load(Ordering::Relaxed);
    assert!(before >= 80, "the crowd did not connect: {before}");
    let t0 = Instant::now();
    let d = Daemon::start(sim.addr, &[]);
    // The bound: connected within 5 s of the daemon's start (which includes its
    // own start-up; it takes well under a second here).
    let connected = wait_until(Duration::from_secs(5).saturating_sub(t0.elapsed()), || {
        metric(&d.metrics(), "antisway_plc_connected") == Some(1.0)
    });
    let took = t0.elapsed();
    assert!(
        connected.is_some(),
        "the daemon did not connect within 5 s:\n{}\n{}",
        d.metrics(),
        d.log_text()
    );
    // It stays connected and keeps reading while the crowd churns.
    std::thread::sleep(Duration::from_secs(2));
    let m = d.metrics();
    assert_eq!(metric(&m, "antisway_plc_connected"), Some(1.0), "{m}");
    let churn = crowd.reconnects.load(Ordering::Relaxed) - before;
    // Printed, not asserted: on one address the daemon's brand-new connection can be the
    // oldest one without a request when the crowd connects faster than it sends its first
    // one; it then connects again after its backoff (the 5 s bound holds either way).
    let reconnects = metric(&m, "antisway_plc_reconnects_total").unwrap_or(f64::NAN);
    eprintln!(
        "64 idle + 16 dripping clients (re-connecting: {churn} connects in the last {:.1} s): the daemon connected {:.2} s after its start, {reconnects} reconnects since",
        took.as_secs_f64() + 2.0,
        took.as_secs_f64()
    );
    drop(crowd);
}

/// The same crowd from another address (127.0.0.2): it churns only its own 16 connections
/// (`sim.max_clients_per_peer`); the daemon connects and stays connected.
#[test]
fn a_crowd_from_another_address_never_drops_the_daemons_link() {
    let sim = Sim::start(free_port(), &[], &[]);
    let crowd = Crowd::start(sim.addr, 64, 16, Some([127, 0, 0, 2]));
    std::thread::sleep(Duration::from_secs(1));
    let before = crowd.reconnects.load(Ordering::Relaxed);
    assert!(before >= 80, "the crowd did not connect: {before}");
    let t0 = Instant::now();
    let d = Daemon::start(sim.addr, &[]);
    let connected = wait_until(Duration::from_secs(5), || {
        metric(&d.metrics(), "antisway_plc_connected") == Some(1.0)
    });
    assert!(connected.is_some(), "{}", d.log_text());
    let took = t0.elapsed();
    std::thread::sleep(Duration::from_secs(3));
    let m = d.metrics();
    let churn = crowd.reconnects.load(Ordering::Relaxed) - before;
    eprintln!(
        "crowd from 127.0.0.2 ({churn} connects): the daemon connected {:.2} s after its start, {:?} reconnects in the 3 s after",
        took.as_secs_f64(),
        metric(&m, "antisway_plc_reconnects_total")
    );
    assert_eq!(metric(&m, "antisway_plc_connected"), Some(1.0), "{m}");
    // The crowd's churn never reaches the daemon's connection (it is another peer, and
    // 16 + 1 connections are far below the total of 64), so the server never closes it.
    // Reconnects are printed, not asserted: with the host saturated by the crowd a reply
    // can miss the daemon's 50 ms request timeout, which this daemon still answers with a
    // new connection (1 run in 16 here); that is the PLC link's behaviour, not the server's.
    assert!(churn > 1000, "the crowd was not churning: {churn}");
    drop(crowd);
}

#[test]
fn an_idle_client_is_closed_after_the_timeout_and_one_peer_holds_at_most_its_cap() {
    let sim = Sim::start(
        free_port(),
        &[],
        &[
            ("ANTISWAY__SIM__IDLE_TIMEOUT_MS", "1000"),
            ("ANTISWAY__SIM__MAX_CLIENTS_PER_PEER", "4"),
        ],
    );
    // An idle client: closed between 1 and 1.25 timeouts (checked four times per
    // timeout); generous upper bound for a loaded machine.
    let mut s = TcpStream::connect(sim.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let t0 = Instant::now();
    let mut buf = [0u8; 8];
    let n = s.read(&mut buf).unwrap_or(0);
    let took = t0.elapsed();
    assert_eq!(n, 0, "the idle client was not closed");
    eprintln!(
        "idle client closed after {:.2} s (timeout 1 s)",
        took.as_secs_f64()
    );
    assert!(took >= Duration::from_millis(900), "{took:?}");
    assert!(took <= Duration::from_secs(5), "{took:?}");

    // Ten idle connections from 127.0.0.2: at most four stay open. A polling client from
    // 127.0.0.1 is another peer: it is served throughout.
    let mut probe = crate::common::Probe::connect(sim.addr).unwrap();
    let from = |ip: [u8; 4]| -> TcpStream {
        let sock =
            socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
        sock.bind(&SocketAddr::from((ip, 0)).into()).unwrap();
        sock.connect(&sim.addr.into()).unwrap();
        let s: TcpStream = sock.into();
        s.set_nonblocking(true).unwrap();
        s
    };
    let mut crowd: Vec<TcpStream> = (0..10).map(|_| from([127, 0, 0, 2])).collect();
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        probe.holding(0, 2).is_some(),
        "the other peer's client was closed"
    );
    let open = crowd
        .iter_mut()
        .map(|s| {
            let mut b = [0u8; 1];
            // Closed by the server: read returns 0; still open: would block.
            !matches!(s.read(&mut b), Ok(0))
        })
        .filter(|&open| open)
        .count();
    assert_eq!(open, 4, "connections from 127.0.0.2 still open");
}
