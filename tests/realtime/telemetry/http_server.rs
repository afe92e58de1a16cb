//! The telemetry HTTP server over real loopback TCP, and its `/metrics` output through the real
//! `promtool check metrics`.

use std::io::Write;
use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use antisway::control::io::Mode;
use antisway::plc::Signal;
use antisway::telemetry::{serve, CycleSample, Metrics, ModbusErrorKind, ModbusOp, Readiness};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

struct Reply {
    status: u16,
    headers: Vec<(String, String)>,
    body: String,
}

impl Reply {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

/// A minimal HTTP/1.1 GET with `Connection: close`; the body is read to EOF.
async fn get(addr: SocketAddr, path: &str) -> Reply {
    let mut s = TcpStream::connect(addr).await.unwrap();
    let req = format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    s.write_all(req.as_bytes()).await.unwrap();
    let mut raw = Vec::new();
    tokio::time::timeout(Duration::from_secs(5), s.read_to_end(&mut raw))
        .await
        .expect("HTTP reply timed out")
        .unwrap();
    let text = String::from_utf8(raw).unwrap();
    let (head, body) = text
        .split_once("\r\n\r\n")
        .expect("no header/body separator");
    let mut lines = head.split("\r\n");
    let status_line = lines.next().unwrap();
    let status = status_line.split(' ').nth(1).unwrap().parse().unwrap();
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_owned(), v.trim().to_owned()))
        .collect();
    let chunked = text[..head.len()]
        .to_ascii_lowercase()
        .contains("transfer-encoding: chunked");
    let body = if chunked {
        dechunk(body)
    } else {
        body.to_owned()
    };
    Reply {
        status,
        headers,
        body,
    }
}

fn dechunk(mut s: &str) -> String {
    let mut out = String::new();
    loop {
        let (size, rest) = s.split_once("\r\n").unwrap();
        let n = usize::from_str_radix(size.trim(), 16).unwrap();
        if n == 0 {
            return out;
        }
        out.push_str(&rest[..n]);
        s = &rest[n + 2..];
    }
}

/// Run `promtool check metrics` on `text`: Ok(()) or the problems promtool printed.
/// None when promtool is not installed (which fails the test in CI, see
/// [`crate::common::tool_available`]).
fn promtool_check(text: &str) -> Option<Result<(), String>> {
    if !crate::common::tool_available("promtool") {
        return None;
    }
    let mut child = Command::new("promtool")
        .args(["check", "metrics"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run promtool: {e}"));
    child
        .stdin
        .take()
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let report = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    if out.status.success() && report.trim().is_empty() {
        Some(Ok(()))
    } else {
        Some(Err(format!("promtool exit {}: {report}", out.status)))
    }
}

fn busy_metrics() -> Metrics {
    let m = Metrics::new(Duration::from_millis(10)).unwrap();
    m.set_plc_connected(true);
    for i in 0..100u64 {
        m.modbus_request(ModbusOp::Read);
        m.modbus_request(ModbusOp::Write);
        m.observe_cycle(&CycleSample {
            duration: Duration::from_micros(300 + 10 * i),
            trolley_position: 10.0 + 0.01 * i as f64,
            trolley_velocity: 1.2,
            hoist_length: 25.0,
            mass: 30_000.0,
            operator_demand: 0.5,
            command: 0.42,
            sway_angle: 0.012,
            frequency_hz: 0.0991,
            rigid_frequency_hz: 0.0997,
            mode: Mode::Active,
        });
    }
    m.modbus_error(ModbusErrorKind::Timeout);
    m.plc_reconnected();
    m.invalid_input(Signal::CableLength);
    m.fault("plc_unreachable");
    m.cycle_overrun();
    m.ticks_skipped(2);
    m
}

#[tokio::test]
async fn endpoints_over_real_http() {
    let metrics = Arc::new(busy_metrics());
    let health = Arc::new(Readiness::new(Duration::from_millis(200)));
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let server = serve(
        "127.0.0.1:0".parse().unwrap(),
        metrics.clone(),
        health.clone(),
        async {
            let _ = stop_rx.await;
        },
    )
    .await
    .unwrap();
    let addr = server.local_addr();
    assert!(addr.ip().is_loopback() && addr.port() != 0);

    let r = get(addr, "/metrics").await;
    assert_eq!(r.status, 200);
    assert_eq!(r.header("content-type"), Some("text/plain; version=0.0.4"));
    assert!(r.body.contains("antisway_cycles_total 100\n"), "{}", r.body);
    assert!(r.body.contains("antisway_mode{mode=\"active\"} 1\n"));
    assert!(r
        .body
        .contains("antisway_modbus_errors_total{kind=\"timeout\"} 1\n"));
    assert!(r.body.contains("antisway_sway_frequency_hertz 0.0991\n"));

    let r = get(addr, "/healthz").await;
    assert_eq!((r.status, r.body.as_str()), (200, "ok\n"));

    // Fresh state: PLC not connected -> 503 with the reason.
    let r = get(addr, "/readyz").await;
    assert_eq!(r.status, 503);
    assert!(r.body.contains("PLC not connected"), "{}", r.body);

    health.set_plc_connected(true);
    let r = get(addr, "/readyz").await;
    assert_eq!(r.status, 503);
    assert!(r.body.contains("no control cycle"), "{}", r.body);

    health.set_mode(Mode::Active);
    health.cycle_completed();
    let r = get(addr, "/readyz").await;
    assert_eq!((r.status, r.body.as_str()), (200, "ready: mode active\n"));

    health.set_mode(Mode::Fault);
    health.cycle_completed();
    let r = get(addr, "/readyz").await;
    assert_eq!(r.status, 503);
    assert!(r.body.contains("mode fault"), "{}", r.body);

    // The loop stops cycling: stale after 200 ms.
    health.set_mode(Mode::Active);
    health.cycle_completed();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let r = get(addr, "/readyz").await;
    assert_eq!(r.status, 503);
    assert!(r.body.contains("stalled"), "{}", r.body);

    // Metrics move between scrapes (shared registry, not a snapshot).
    metrics.modbus_error(ModbusErrorKind::Timeout);
    let r = get(addr, "/metrics").await;
    assert!(r
        .body
        .contains("antisway_modbus_errors_total{kind=\"timeout\"} 2\n"));

    assert_eq!(get(addr, "/nope").await.status, 404);

    // Graceful shutdown: the task ends and the port stops accepting.
    stop_tx.send(()).unwrap();
    tokio::time::timeout(Duration::from_secs(5), server.wait())
        .await
        .expect("server did not stop")
        .unwrap();
    assert!(TcpStream::connect(addr).await.is_err());
}

#[tokio::test]
async fn bind_conflict_is_a_clear_error() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap();
    let err = serve(
        addr,
        Arc::new(Metrics::new(Duration::from_millis(10)).unwrap()),
        Arc::new(Readiness::new(Duration::from_secs(1))),
        std::future::pending(),
    )
    .await
    .unwrap_err()
    .to_string();
    assert!(
        err.contains(&addr.to_string()) && err.contains("bind address"),
        "{err}"
    );
}

/// The scraped `/metrics` text passes `promtool check metrics` (format + lint), both fresh
/// (NaN gauges, zero counters) and after activity.
#[tokio::test]
async fn scraped_metrics_pass_promtool() {
    for (label, m) in [
        ("fresh", Metrics::new(Duration::from_millis(1)).unwrap()),
        ("busy", busy_metrics()),
    ] {
        let server = serve(
            "127.0.0.1:0".parse().unwrap(),
            Arc::new(m),
            Arc::new(Readiness::new(Duration::from_secs(1))),
            std::future::pending(),
        )
        .await
        .unwrap();
        let body = get(server.local_addr(), "/metrics").await.body;
        match promtool_check(&body) {
            None => return,
            Some(Ok(())) => {}
            Some(Err(report)) => panic!("{label} /metrics failed promtool:\n{report}\n---\n{body}"),
        }
    }
}

/// The checker itself catches what it should (so the test above can fail): a counter without
/// `_total` and a non-base unit.
#[test]
fn promtool_rejects_bad_exposition() {
    let bad = "# HELP antisway_requests Requests.\n# TYPE antisway_requests counter\nantisway_requests 1\n\
               # HELP antisway_latency_milliseconds Latency.\n# TYPE antisway_latency_milliseconds gauge\nantisway_latency_milliseconds 3\n";
    match promtool_check(bad) {
        None => {}
        Some(Ok(())) => panic!("promtool accepted a counter without _total"),
        Some(Err(report)) => {
            assert!(report.contains("_total"), "{report}");
            assert!(report.contains("milliseconds"), "{report}");
        }
    }
}
