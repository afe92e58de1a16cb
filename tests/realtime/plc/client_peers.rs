//! Our Modbus client session against independent peers over real loopback TCP:
//! - a pymodbus 3.16 server (tests/peers/plc_server.py) with a non-default map (other
//!   addresses, input registers, CDAB floats, scaled integers, an absent sway sensor via the
//!   0x8000 sentinel, discrete/coil bits) that encodes with its own Python code and decodes
//!   our writes the same way;
//! - the same server stopped and restarted on the same port (reconnect);
//! - a TCP server that accepts and never answers (timeout);
//! - a scripted TCP server that answers each request with a chosen frame: exceptions,
//!   another transaction or unit id, a short byte count, a write echo that does not match,
//!   an answer sent twice.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::process::{Child, Command, Stdio};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

use antisway::plc::Signal;
use antisway::plc::{ErrorKind, PlcError, PlcOutputs, RegisterMap, Session, SessionSettings};

/// The TOML twin of the layout documented in tests/peers/plc_server.py.
const RETROFIT_MAP: &str = include_str!("../../peers/plc_server_map.toml");

fn retrofit_map() -> RegisterMap {
    toml::from_str(RETROFIT_MAP).unwrap()
}

use crate::common::free_port;

/// The pymodbus peer; killed on drop. Its JSON lines arrive on `lines`.
struct Peer {
    child: Child,
    lines: mpsc::Receiver<serde_json::Value>,
}

impl Peer {
    fn start(port: u16) -> Peer {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/peers/plc_server.py");
        let mut child = Command::new("python3")
            .arg(script)
            .arg(port.to_string())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("python3 with pymodbus 3.16 is needed for the peer tests");
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if let Ok(v) = serde_json::from_str::<serde_json::Value>(&line) {
                    if tx.send(v).is_err() {
                        break;
                    }
                }
            }
        });
        let peer = Peer { child, lines };
        let ready = peer.next_line(Duration::from_secs(20));
        assert_eq!(
            ready["ready"],
            u64::from(port),
            "peer did not start: {ready}"
        );
        peer
    }

    fn next_line(&self, within: Duration) -> serde_json::Value {
        self.lines
            .recv_timeout(within)
            .expect("no line from the pymodbus peer")
    }

    fn stop(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn settings(port: u16) -> SessionSettings {
    SessionSettings {
        address: format!("127.0.0.1:{port}"),
        connect_timeout: Duration::from_millis(500),
        request_timeout: Duration::from_millis(500),
        backoff_min: Duration::from_millis(20),
        backoff_max: Duration::from_millis(200),
        ..SessionSettings::default()
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[tokio::test]
#[cfg_attr(
    missing_pymodbus,
    ignore = "python3 with pymodbus is not installed (.ci/run installs it)"
)]
async fn decodes_a_non_default_map_from_pymodbus_and_pymodbus_verifies_our_writes() {
    if !crate::common::pymodbus_available() {
        return;
    }
    let port = free_port();
    let peer = Peer::start(port);
    let mut session = Session::new(settings(port), &retrofit_map()).unwrap();

    let inputs = session.read_inputs().await.unwrap();
    assert_eq!(inputs.number(Signal::TrolleyPosition), 41.25); // exact in f32
    assert!(
        close(inputs.number(Signal::TrolleyVelocity), -2.345, 1e-12),
        "{inputs:?}"
    );
    assert!(
        close(inputs.number(Signal::CableLength), 31.337, 1e-9),
        "{inputs:?}"
    );
    assert_eq!(inputs.number(Signal::Mass), 40_750.0);
    assert!(
        inputs.optional(Signal::SwayAngle).is_some_and(f64::is_nan),
        "0x8000 means no sway reading: NaN, for the daemon to judge"
    );
    assert_eq!(inputs.number(Signal::OperatorAcceleration), 0.25);
    assert_eq!(inputs.word(Signal::PlcHeartbeat), 17);
    assert!(inputs.control_word().enable() && !inputs.control_word().shadow());
    assert_eq!(
        inputs.optional(Signal::TargetPosition),
        None,
        "not in this map"
    );
    // Holding 40, input 300..=304, input 310..=313, discrete 20: the 305..=309 gap (which
    // the peer rejects) is wider than max_gap, so four requests.
    assert_eq!(session.counters().requests, 4);

    let outputs = PlcOutputs {
        acceleration_command: -0.4375,
        frequency_hz: 0.1234,
        sway_angle: 0.012,
        daemon_heartbeat: 4321,
        status_word: antisway::plc::StatusWord(0b1000_0001),
        hoist_speed_command: 0.0,
    };
    session.write_outputs(&outputs).await.unwrap();
    // Coil block first, the heartbeat's block last.
    let first = peer.next_line(Duration::from_secs(5));
    assert_eq!(first["fc"], 15, "{first}");
    assert_eq!(first["status_active"], true);
    let second = peer.next_line(Duration::from_secs(5));
    assert_eq!(second["fc"], 16, "{second}");
    assert_eq!(second["acceleration_command"].as_f64(), Some(-0.4375));
    assert!(close(
        second["frequency_hz"].as_f64().unwrap(),
        0.1234,
        1e-9
    ));
    assert!(close(
        second["sway_angle_out"].as_f64().unwrap(),
        0.012,
        1e-9
    ));
    assert_eq!(second["daemon_heartbeat"], 4321);
    assert_eq!(session.counters().requests, 6);
    assert_eq!(session.counters().errors.total(), 0);

    // A value that does not fit u16 * 0.0001 is refused before anything is sent.
    let err = session
        .write_outputs(&PlcOutputs {
            frequency_hz: 7.0,
            ..outputs
        })
        .await
        .unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Encode);
    assert!(err.to_string().contains("frequency_hz"), "{err}");
    assert_eq!(session.counters().requests, 6);
    assert!(session.is_connected());
    peer.stop();
}

#[tokio::test]
#[cfg_attr(
    missing_pymodbus,
    ignore = "python3 with pymodbus is not installed (.ci/run installs it)"
)]
async fn modbus_exception_is_counted_and_keeps_the_connection() {
    if !crate::common::pymodbus_available() {
        return;
    }
    let port = free_port();
    let _peer = Peer::start(port);
    let mut map = retrofit_map();
    map.max_gap = 5; // now one read spans 305..=309, which the peer does not have
    let mut session = Session::new(settings(port), &map).unwrap();
    for _ in 0..3 {
        match session.read_inputs().await {
            Err(PlcError::Exception { code, .. }) => assert_eq!(code, 0x02),
            other => panic!("expected exception 02, got {other:?}"),
        }
    }
    let c = session.counters();
    assert_eq!(c.errors.exception, 3);
    assert_eq!(c.last_exception, Some(0x02));
    assert_eq!((c.connects, c.disconnects, c.reconnects), (1, 0, 0));
    assert!(session.is_connected());
}

#[tokio::test]
#[cfg_attr(
    missing_pymodbus,
    ignore = "python3 with pymodbus is not installed (.ci/run installs it)"
)]
async fn recovers_after_the_server_restarts_and_counts_one_reconnect() {
    if !crate::common::pymodbus_available() {
        return;
    }
    let port = free_port();
    let peer = Peer::start(port);
    let mut session = Session::new(settings(port), &retrofit_map()).unwrap();
    assert_eq!(
        session
            .read_inputs()
            .await
            .unwrap()
            .word(Signal::PlcHeartbeat),
        17
    );
    peer.stop();

    // The next request finds the connection dead: a transport error, connection dropped.
    let err = session.read_inputs().await.unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Transport, "{err}");
    assert!(!session.is_connected());
    // While the server is down: fail fast (backoff) or connection refused, never a hang.
    let down_until = Instant::now() + Duration::from_millis(400);
    let mut down_errors = 0;
    while Instant::now() < down_until {
        let t = Instant::now();
        let e = session.read_inputs().await.unwrap_err();
        assert!(
            matches!(e.kind(), ErrorKind::NotConnected | ErrorKind::Transport),
            "{e}"
        );
        assert!(t.elapsed() < Duration::from_millis(400));
        down_errors += 1;
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert!(down_errors > 3);
    assert!(session.counters().connect_failures >= 1);

    let peer = Peer::start(port);
    let deadline = Instant::now() + Duration::from_secs(10);
    let inputs = loop {
        match session.read_inputs().await {
            Ok(i) => break i,
            Err(e) => {
                assert!(Instant::now() < deadline, "did not recover: {e}");
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        }
    };
    assert_eq!(inputs.number(Signal::Mass), 40_750.0);
    let c = session.counters();
    assert_eq!(c.reconnects, 1, "{c:?}");
    assert_eq!((c.connects, c.disconnects), (2, 1), "{c:?}");
    // And it keeps working on the new connection.
    session
        .write_outputs(&PlcOutputs {
            daemon_heartbeat: 2,
            ..PlcOutputs::default()
        })
        .await
        .unwrap();
    assert_eq!(peer.next_line(Duration::from_secs(5))["fc"], 15);
    assert_eq!(session.counters().reconnects, 1);
}

/// A TCP server that accepts and reads but never answers.
fn mute_server() -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { break };
            std::thread::spawn(move || {
                let mut buf = [0u8; 512];
                while matches!(stream.read(&mut buf), Ok(n) if n > 0) {}
            });
        }
    });
    port
}

#[tokio::test]
async fn a_silent_server_times_out_and_the_session_reconnects() {
    let port = mute_server();
    let mut session = Session::new(
        SessionSettings {
            request_timeout: Duration::from_millis(50),
            backoff_min: Duration::from_millis(100),
            backoff_max: Duration::from_millis(100),
            ..settings(port)
        },
        &RegisterMap::default(),
    )
    .unwrap();
    let t = Instant::now();
    let err = session.read_inputs().await.unwrap_err();
    let took = t.elapsed();
    assert!(
        matches!(err, PlcError::Timeout { after, .. } if after == Duration::from_millis(50)),
        "{err}"
    );
    assert!(took >= Duration::from_millis(50), "{took:?}");
    assert!(!session.is_connected());
    let c = session.counters();
    assert_eq!((c.errors.timeout, c.disconnects, c.connects), (1, 1, 1));

    // Within the backoff: fail fast without touching the network.
    let e = session.read_inputs().await.unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotConnected);
    assert_eq!(session.counters().requests, 1);

    tokio::time::sleep(Duration::from_millis(120)).await;
    let e = session.read_inputs().await.unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Timeout);
    let c = session.counters();
    assert_eq!(
        (c.connects, c.reconnects, c.disconnects, c.errors.timeout),
        (2, 1, 2, 2)
    );
}

#[tokio::test]
async fn a_late_answer_is_dropped_by_transaction_id_and_the_connection_kept() {
    use Answer::*;
    // The first answer in time (it opens the connection, so no connect time sits inside the
    // cancel windows below), then one 80 ms late and one 400 ms late. Every window leaves at
    // least 100 ms to the server thread's wake-up on a loaded host: the order of events,
    // not the scheduler, decides what each call sees.
    let port = scripted_server(vec![Good, Late(80), Late(400), Good, Good]);
    let mut session = Session::new(
        SessionSettings {
            request_timeout: Duration::from_millis(1500),
            backoff_min: Duration::from_secs(10),
            backoff_max: Duration::from_secs(10),
            ..settings(port)
        },
        &RegisterMap::default(),
    )
    .unwrap();
    session.read_inputs().await.unwrap();
    // The caller gives up after 30 ms (the cycle's read budget): the request stays
    // pending on the connection (its answer comes 80 ms after it was sent).
    let cancelled = tokio::time::timeout(Duration::from_millis(30), session.read_inputs()).await;
    assert!(cancelled.is_err());
    assert!(session.is_connected());
    assert_eq!(session.counters().late_replies, 0);
    // The next call takes the late answer first (by its transaction id, about 50 ms in),
    // drops it, then sends its own request: 400 ms late, cancelled at 200 ms, the same
    // connection.
    let again = tokio::time::timeout(Duration::from_millis(200), session.read_inputs()).await;
    assert!(again.is_err());
    assert!(session.is_connected());
    assert_eq!(
        session.counters().late_replies,
        1,
        "{:?}",
        session.counters()
    );
    // Now the answers come in time: the pending late one is dropped and this call's own
    // answer is the one decoded (register n holds n).
    let inputs = session.read_inputs().await.unwrap();
    assert_eq!(inputs.word(Signal::PlcHeartbeat), 12);
    session.read_inputs().await.unwrap();
    let c = session.counters();
    assert_eq!(
        (c.connects, c.reconnects, c.disconnects, c.late_replies),
        (1, 0, 0, 2),
        "{c:?}"
    );
    assert_eq!(c.errors.total(), 0, "{c:?}");
}

#[tokio::test]
async fn a_cancelled_request_never_answered_times_out_on_its_own_deadline() {
    let port = mute_server();
    let mut session = Session::new(
        SessionSettings {
            request_timeout: Duration::from_millis(100),
            backoff_min: Duration::from_secs(10),
            backoff_max: Duration::from_secs(10),
            ..settings(port)
        },
        &RegisterMap::default(),
    )
    .unwrap();
    let t0 = Instant::now();
    let cancelled = tokio::time::timeout(Duration::from_millis(30), session.read_inputs()).await;
    assert!(cancelled.is_err());
    assert!(session.is_connected());
    // The next call waits for the pending answer until 100 ms after it was sent, then
    // drops the connection (a timeout) with the backoff: no new connection.
    let e = session.read_inputs().await.unwrap_err();
    let took = t0.elapsed();
    assert_eq!(e.kind(), ErrorKind::Timeout, "{e}");
    assert!(took >= Duration::from_millis(100), "{took:?}");
    assert!(took < Duration::from_millis(1000), "{took:?}");
    assert!(!session.is_connected());
    let e = session.read_inputs().await.unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotConnected, "{e}");
    let c = session.counters();
    assert_eq!(
        (c.connects, c.disconnects, c.late_replies),
        (1, 1, 0),
        "{c:?}"
    );
}

/// How the scripted server answers one request.
#[derive(Debug, Clone, Copy)]
enum Answer {
    /// The correct answer: register n holds n; a write is echoed.
    Good,
    Exception(u8),
    /// The correct answer with the next transaction id.
    OtherTransaction,
    /// The correct answer from unit 9.
    OtherUnit,
    /// A well-framed read answer with one register less than requested.
    OneRegisterShort,
    /// A write echo with one register less than was sent.
    EchoOneLess,
    /// The correct answer twice, in one send.
    Twice,
    /// The correct answer, this many milliseconds after the request came.
    Late(u64),
}

/// A TCP server answering the requests (of any connection, in order) as `script` says;
/// requests after the script get `Good`. Builds its frames by hand, independent of ours.
fn scripted_server(script: Vec<Answer>) -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let script = Arc::new(Mutex::new(VecDeque::from(script)));
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { break };
            let script = script.clone();
            std::thread::spawn(move || loop {
                let mut head = [0u8; 7];
                if stream.read_exact(&mut head).is_err() {
                    break;
                }
                let len = usize::from(u16::from_be_bytes([head[4], head[5]]));
                let mut pdu = vec![0u8; len - 1];
                if stream.read_exact(&mut pdu).is_err() {
                    break;
                }
                let answer = script.lock().unwrap().pop_front().unwrap_or(Answer::Good);
                let (fc, start, qty) = (
                    pdu[0],
                    u16::from_be_bytes([pdu[1], pdu[2]]),
                    u16::from_be_bytes([pdu[3], pdu[4]]),
                );
                let mut tid = u16::from_be_bytes([head[0], head[1]]);
                let mut unit = head[6];
                let body: Vec<u8> = match (answer, fc) {
                    (Answer::Exception(code), _) => vec![fc | 0x80, code],
                    (Answer::EchoOneLess, _) => {
                        let mut v = vec![fc];
                        v.extend(start.to_be_bytes());
                        v.extend((qty - 1).to_be_bytes());
                        v
                    }
                    (_, 0x03 | 0x04) => {
                        let n = if matches!(answer, Answer::OneRegisterShort) {
                            qty - 1
                        } else {
                            qty
                        };
                        let mut v = vec![fc, (n * 2) as u8];
                        v.extend((start..start + n).flat_map(u16::to_be_bytes));
                        v
                    }
                    _ => {
                        let mut v = vec![fc];
                        v.extend(start.to_be_bytes());
                        v.extend(qty.to_be_bytes());
                        v
                    }
                };
                match answer {
                    Answer::OtherTransaction => tid = tid.wrapping_add(1),
                    Answer::OtherUnit => unit = 9,
                    _ => {}
                }
                let mut frame = tid.to_be_bytes().to_vec();
                frame.extend([0, 0]);
                frame.extend(((body.len() + 1) as u16).to_be_bytes());
                frame.push(unit);
                frame.extend(body);
                if matches!(answer, Answer::Twice) {
                    frame.extend_from_within(..);
                }
                if let Answer::Late(ms) = answer {
                    std::thread::sleep(Duration::from_millis(ms));
                }
                if stream.write_all(&frame).is_err() {
                    break;
                }
            });
        }
    });
    port
}

/// The call's result, the call retried while the reconnect backoff runs.
macro_rules! retrying {
    ($call:expr) => {{
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            match $call.await {
                Err(PlcError::NotConnected { .. }) if Instant::now() < deadline => {
                    tokio::time::sleep(Duration::from_millis(5)).await
                }
                other => break other,
            }
        }
    }};
}

#[tokio::test]
async fn answers_that_do_not_fit_the_request_are_protocol_errors_and_drop_the_connection() {
    use Answer::*;
    let port = scripted_server(vec![
        Exception(0x04),  // read: exception, connection kept
        OtherTransaction, // read: protocol, dropped
        OneRegisterShort, // read (2nd connection): protocol, dropped
        Good,             // read (3rd): decoded
        EchoOneLess,      // write: protocol, dropped
        OtherUnit,        // read (4th): protocol, dropped
        Good,             // read (5th)
        Exception(0x02),  // write: exception, kept
        Good,             // read
        Good,             // write
        Twice,            // read: protocol, dropped
        Good,             // read (6th)
    ]);
    let mut session = Session::new(settings(port), &RegisterMap::default()).unwrap();
    let out = PlcOutputs::default();
    let protocol = |r: Result<(), PlcError>, what: &str| match r {
        Err(PlcError::Protocol { message, .. }) => {
            assert!(message.contains(what), "{message}");
        }
        other => panic!("expected a protocol error ({what}), got {other:?}"),
    };

    let e = retrying!(session.read_inputs()).unwrap_err();
    assert!(matches!(e, PlcError::Exception { code: 0x04, .. }), "{e}");
    assert!(session.is_connected());
    protocol(retrying!(session.read_inputs()).map(drop), "transaction id");
    assert!(!session.is_connected());
    protocol(retrying!(session.read_inputs()).map(drop), "byte count 42");
    let inputs = retrying!(session.read_inputs()).unwrap();
    // Register n holds n: the PLC heartbeat is register 12, the control word 13.
    assert_eq!(
        (
            inputs.word(Signal::PlcHeartbeat),
            inputs.control_word().bits()
        ),
        (12, 13)
    );
    protocol(
        retrying!(session.write_outputs(&out)),
        "write not acknowledged as sent",
    );
    protocol(retrying!(session.read_inputs()).map(drop), "unit id 9");
    retrying!(session.read_inputs()).unwrap();
    let e = retrying!(session.write_outputs(&out)).unwrap_err();
    assert!(matches!(e, PlcError::Exception { code: 0x02, .. }), "{e}");
    retrying!(session.read_inputs()).unwrap();
    retrying!(session.write_outputs(&out)).unwrap();
    protocol(
        retrying!(session.read_inputs()).map(drop),
        "106 bytes received for one request, its answer frame has 53",
    );
    retrying!(session.read_inputs()).unwrap();

    let c = session.counters();
    assert_eq!(
        (c.errors.protocol, c.errors.exception, c.errors.decode),
        (5, 2, 0),
        "{c:?}"
    );
    assert_eq!(
        (c.connects, c.disconnects, c.reconnects),
        (6, 5, 5),
        "{c:?}"
    );
    assert_eq!(c.last_exception, Some(0x02));
    assert!(session.is_connected());
}
