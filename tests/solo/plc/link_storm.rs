//! The PLC link against two hostile PLCs, each for 60 s, over real loopback TCP, with the
//! daemon as shipped (default settings: a 10 ms cycle, a 25 ms read budget,
//! `plc.request_timeout_ms` = 50, `plc.max_reconnects_per_minute` = 12):
//! - a PLC that answers every request correctly but 30 ms after it arrived (past the read
//!   budget, within the request timeout): a late reply, not a broken link;
//! - a PLC that accepts connections and never answers.
//!
//! Both run at once (two daemons, two peers) so the test costs one minute. For each:
//! - new TCP connections (counted by the peer when it accepts them): at most one per second
//!   on average, at most the budget in any 60 s window, and no two closer than the backoff
//!   allows (its jittered floor: half of 50 ms doubling per step, up to half the 1 s cap);
//! - at most 5 log lines per minute from the daemon;
//! - FAULT and bypass as before: not ready, `antisway_mode{mode="fault"}` = 1, and for the
//!   slow PLC (whose writes still arrive, late) the status word written has FAULT set and
//!   ACTIVE clear.
//!
//! The peers are raw TCP written here (std threads, frames built by hand), independent of
//! the daemon's codec.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::common::{metric, Daemon};

const STATUS: usize = 107;
const FAULT: u16 = 1 << 2;
const ACTIVE: u16 = 1;

/// How the peer answers.
#[derive(Debug, Clone, Copy)]
enum Behaviour {
    /// Every request answered correctly, this long after it arrived (one at a time).
    Late(Duration),
    /// Accepts and reads, never answers.
    Mute,
}

/// A hand-written Modbus TCP PLC on loopback. Holding registers 0..256 as the default map
/// expects them; `accepts` holds when each connection was accepted.
struct SlowPeer {
    addr: SocketAddr,
    regs: Arc<Mutex<Vec<u16>>>,
    accepts: Arc<Mutex<Vec<Instant>>>,
    writes: Arc<Mutex<u64>>,
}

fn set_f32(regs: &mut [u16], at: usize, v: f32) {
    let b = v.to_bits();
    regs[at] = (b >> 16) as u16;
    regs[at + 1] = b as u16;
}

impl SlowPeer {
    fn start(behaviour: Behaviour) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let mut regs = vec![0u16; 256];
        set_f32(&mut regs, 0, 10.0); // trolley position
        set_f32(&mut regs, 4, 25.0); // cable length
        set_f32(&mut regs, 6, 30_000.0); // mass
        for a in [14, 16, 18, 20] {
            set_f32(&mut regs, a, f32::NAN); // no target, hoist unknown, no speed reference
        }
        let regs = Arc::new(Mutex::new(regs));
        let accepts = Arc::new(Mutex::new(Vec::new()));
        let writes = Arc::new(Mutex::new(0));
        let peer = Self {
            addr,
            regs: regs.clone(),
            accepts: accepts.clone(),
            writes: writes.clone(),
        };
        // The PLC's heartbeat (register 12) advances every 10 ms.
        let hb = regs.clone();
        std::thread::spawn(move || loop {
            {
                let mut r = hb.lock().unwrap();
                r[12] = r[12].wrapping_add(1);
            }
            std::thread::sleep(Duration::from_millis(10));
        });
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                let Ok(stream) = stream else { break };
                accepts.lock().unwrap().push(Instant::now());
                let (regs, writes) = (regs.clone(), writes.clone());
                std::thread::spawn(move || serve(stream, behaviour, &regs, &writes));
            }
        });
        peer
    }

    fn accepts(&self) -> Vec<Instant> {
        self.accepts.lock().unwrap().clone()
    }

    fn status(&self) -> u16 {
        self.regs.lock().unwrap()[STATUS]
    }
}

fn serve(mut stream: TcpStream, behaviour: Behaviour, regs: &Mutex<Vec<u16>>, writes: &Mutex<u64>) {
    let _ = stream.set_nodelay(true);
    let delay = match behaviour {
        Behaviour::Mute => {
            let mut buf = [0u8; 512];
            while matches!(stream.read(&mut buf), Ok(n) if n > 0) {}
            return;
        }
        Behaviour::Late(d) => d,
    };
    loop {
        let mut head = [0u8; 7];
        if stream.read_exact(&mut head).is_err() {
            return;
        }
        let arrived = Instant::now();
        let len = usize::from(u16::from_be_bytes([head[4], head[5]]));
        let mut pdu = vec![0u8; len.saturating_sub(1)];
        if stream.read_exact(&mut pdu).is_err() {
            return;
        }
        let fc = pdu[0];
        let start = usize::from(u16::from_be_bytes([pdu[1], pdu[2]]));
        let qty = usize::from(u16::from_be_bytes([pdu[3], pdu[4]]));
        let body: Vec<u8> = {
            let mut r = regs.lock().unwrap();
            match fc {
                0x03 if start + qty <= r.len() => {
                    let mut v = vec![fc, (qty * 2) as u8];
                    v.extend(r[start..start + qty].iter().flat_map(|w| w.to_be_bytes()));
                    v
                }
                0x10 if start + qty <= r.len() && pdu.len() >= 6 + 2 * qty => {
                    for i in 0..qty {
                        r[start + i] = u16::from_be_bytes([pdu[6 + 2 * i], pdu[7 + 2 * i]]);
                    }
                    *writes.lock().unwrap() += 1;
                    pdu[..5].to_vec()
                }
                _ => vec![fc | 0x80, 0x02],
            }
        };
        let mut frame = head[..4].to_vec();
        frame.extend(((body.len() + 1) as u16).to_be_bytes());
        frame.push(head[6]);
        frame.extend(body);
        std::thread::sleep((arrived + delay).saturating_duration_since(Instant::now()));
        if stream.write_all(&frame).is_err() {
            return;
        }
    }
}

/// Log lines the daemon wrote (its stderr file).
fn lines(d: &Daemon) -> usize {
    d.log_text()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .count()
}

/// The connection rules over `accepts` (those within `span` after `t0`).
fn check_connections(name: &str, accepts: &[Instant], t0: Instant, span: Duration) {
    let inside: Vec<Instant> = accepts
        .iter()
        .copied()
        .filter(|&t| t >= t0 && t <= t0 + span)
        .collect();
    let n = inside.len();
    let per_s = n as f64 / span.as_secs_f64();
    eprintln!("{name}: {n} new connections in {span:?} ({per_s:.3}/s); all {accepts:?}");
    assert!(per_s <= 1.0, "{name}: {per_s} new connections per second");
    for (i, &s) in accepts.iter().enumerate() {
        let window = accepts[i..]
            .iter()
            .take_while(|&&t| t < s + Duration::from_secs(60))
            .count();
        assert!(
            window <= 12,
            "{name}: {window} connections within 60 s of #{i}"
        );
    }
    for (i, w) in accepts.windows(2).enumerate() {
        let gap = w[1] - w[0];
        // The backoff's jittered floor: the first delay is 25..50 ms, and it at least
        // doubles per attempt up to the 1 s cap (then 0.5..1 s).
        let floor = Duration::from_millis((25u64 << i.min(5)).min(500));
        assert!(
            gap >= floor,
            "{name}: connection {} came {gap:?} after the one before (floor {floor:?})",
            i + 1
        );
    }
}

#[test]
fn a_late_plc_and_a_mute_plc_for_60_s_each_neither_storm_nor_flood() {
    // Needs the machine to itself: alone in this binary (main.rs).
    let _alone = crate::alone();
    let late = SlowPeer::start(Behaviour::Late(Duration::from_millis(30)));
    let mute = SlowPeer::start(Behaviour::Mute);
    let d_late = Daemon::start(late.addr, &[]);
    let d_mute = Daemon::start(mute.addr, &[]);
    // The first lines (listening, settings, the first connect) are the start, not the
    // episode: count from when both are up.
    std::thread::sleep(Duration::from_secs(1));
    let t0 = Instant::now();
    let (late_lines0, mute_lines0) = (lines(&d_late), lines(&d_mute));
    let span = Duration::from_secs(60);
    std::thread::sleep(span);
    let (late_log, mute_log) = (d_late.log_text(), d_mute.log_text());
    let late_lines = lines(&d_late) - late_lines0;
    let mute_lines = lines(&d_mute) - mute_lines0;
    eprintln!("late PLC daemon log:\n{late_log}\nmute PLC daemon log:\n{mute_log}");

    check_connections("late PLC", &late.accepts(), t0, span);
    check_connections("mute PLC", &mute.accepts(), t0, span);
    // A late reply is not a broken link: one connection, kept for the whole minute.
    assert_eq!(
        late.accepts().len(),
        1,
        "late PLC: the connection was replaced"
    );
    assert!(
        *late.writes.lock().unwrap() > 100,
        "late PLC: the writes (late) stopped arriving"
    );

    assert!(late_lines <= 5, "late PLC: {late_lines} log lines in 60 s");
    assert!(mute_lines <= 5, "mute PLC: {mute_lines} log lines in 60 s");

    for (name, d) in [("late PLC", &d_late), ("mute PLC", &d_mute)] {
        let m = d.metrics();
        assert_eq!(
            metric(&m, "antisway_mode{mode=\"fault\"}"),
            Some(1.0),
            "{name}: not in FAULT:\n{m}"
        );
        assert_eq!(d.readyz().0, 503, "{name}: ready while faulted");
    }
    // Bypass: the late PLC still receives the status word, FAULT set, ACTIVE clear.
    let status = late.status();
    assert_eq!(
        status & (FAULT | ACTIVE),
        FAULT,
        "status word {status:#06x}"
    );
}
