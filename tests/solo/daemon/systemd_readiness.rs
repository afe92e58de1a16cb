//! `antisway run` under a (fake) systemd: NOTIFY_SOCKET is a datagram socket this test
//! listens on. READY=1 comes only after the first good PLC cycle, WATCHDOG=1 keeps coming
//! from the control loop while it cycles, STATUS= carries the mode and the sway frequency,
//! and SIGTERM gives STOPPING=1 and exit 0.

use std::os::unix::net::UnixDatagram;
use std::time::{Duration, Instant};

use crate::common::{antisway, free_port, TestPlc};

fn messages(sock: &UnixDatagram, for_: Duration) -> Vec<(Duration, String)> {
    let t0 = Instant::now();
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    while t0.elapsed() < for_ {
        if let Ok(n) = sock.recv(&mut buf) {
            out.push((
                t0.elapsed(),
                String::from_utf8_lossy(&buf[..n]).into_owned(),
            ));
        }
    }
    out
}

#[test]
fn ready_after_the_first_good_cycle_watchdog_from_the_loop_and_stopping() {
    // Needs the machine to itself: alone in this binary (main.rs).
    let _alone = crate::alone();
    let path = std::env::temp_dir().join(format!("antisway-notify-{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let sock = UnixDatagram::bind(&path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();

    // No PLC yet: the daemon must not claim READY.
    let port = free_port();
    let mut child = antisway()
        .arg("run")
        .env("NOTIFY_SOCKET", &path)
        .env("WATCHDOG_USEC", "400000")
        .env("ANTISWAY__PLC__ADDRESS", format!("127.0.0.1:{port}"))
        .env(
            "ANTISWAY__TELEMETRY__BIND",
            format!("127.0.0.1:{}", free_port()),
        )
        .env("ANTISWAY__TELEMETRY__STATUS_INTERVAL_MS", "200")
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let before = messages(&sock, Duration::from_millis(800));
    assert!(
        !before.iter().any(|(_, m)| m.contains("READY=1")),
        "READY before any PLC cycle: {before:?}"
    );
    // The loop runs (in FAULT) and keeps the watchdog fed.
    assert!(
        before
            .iter()
            .filter(|(_, m)| m.contains("WATCHDOG=1"))
            .count()
            >= 3,
        "{before:?}"
    );

    let plc = TestPlc::start(port);
    plc.image.set_u16(13, 1);
    let after = messages(&sock, Duration::from_millis(2500));
    let ready = after
        .iter()
        .find(|(_, m)| m.contains("READY=1"))
        .unwrap_or_else(|| panic!("no READY=1: {after:?}"));
    assert!(ready.1.contains("STATUS=mode"), "{ready:?}");
    let pings: Vec<Duration> = after
        .iter()
        .filter(|(_, m)| m.contains("WATCHDOG=1"))
        .map(|(t, _)| *t)
        .collect();
    // paced to a quarter of 400 ms: about 25 in 2.5 s, never a gap near the 400 ms limit
    assert!(pings.len() >= 15, "{} pings", pings.len());
    let gap = pings.windows(2).map(|w| w[1] - w[0]).max().unwrap();
    assert!(
        gap < Duration::from_millis(300),
        "largest watchdog gap {gap:?}"
    );
    let active = after
        .iter()
        .rev()
        .find(|(_, m)| m.contains("STATUS=") && !m.contains("READY"))
        .map(|(_, m)| m.clone())
        .unwrap_or_default();
    assert!(
        active.contains("mode active") && active.contains("Hz"),
        "{active}"
    );

    let pid = child.id().to_string();
    std::process::Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap();
    let tail = messages(&sock, Duration::from_millis(500));
    assert!(
        tail.iter().any(|(_, m)| m.contains("STOPPING=1")),
        "{tail:?}"
    );
    assert_eq!(child.wait().unwrap().code(), Some(0));
    assert_eq!(plc.image.u16(107), 0, "bypass status written at stop");
    let _ = std::fs::remove_file(&path);
}
