//! Unit tests of `publish` (the module's private items through `super::*`).

use super::*;
use crate::daemon::core::CycleCore;
use crate::daemon::validate::sample_read;
use crate::plc::Signal;
use crate::settings::Settings;

fn series(text: &str, name: &str) -> Option<f64> {
    text.lines().filter(|l| !l.starts_with('#')).find_map(|l| {
        let (n, v) = l.rsplit_once(' ')?;
        (n == name).then(|| v.parse().ok()).flatten()
    })
}

/// The exported reasons are the fault type's labels, each at 0 before any fault: not a
/// second list that could drift from it.
#[test]
fn every_fault_label_is_declared_at_zero() {
    let m = daemon_metrics(Duration::from_millis(10)).unwrap();
    let text = m.encode();
    for f in DaemonFault::ALL {
        let s = format!("antisway_faults_total{{reason=\"{}\"}}", f.label());
        assert_eq!(series(&text, &s), Some(0.0), "{s}");
    }
    assert_eq!(
        series(
            &text,
            "antisway_faults_total{reason=\"authority_exceeded\"}"
        ),
        Some(0.0)
    );
    let declared = text
        .lines()
        .filter(|l| l.starts_with("antisway_faults_total{"))
        .count();
    assert_eq!(declared, DaemonFault::ALL.len());
}

/// Faults count per transition, rejected inputs per cycle: ten cycles of a NaN cable
/// length are one fault and ten invalid inputs.
#[test]
fn faults_count_transitions_and_invalid_inputs_count_cycles() {
    let m = daemon_metrics(Duration::from_millis(10)).unwrap();
    let mut core = CycleCore::new(&Settings::default()).unwrap();
    let raw = |hb: u16, cable: f64| sample_read(hb, 0, 0.0).with(Signal::CableLength, cable);
    for i in 0..30u16 {
        let t = f64::from(i) * 0.01;
        let cable = if (10..20).contains(&i) {
            f64::NAN
        } else {
            25.0
        };
        count_cycle(&m, &core.step(Ok((raw(i, cable), t)), t));
    }
    let text = m.encode();
    assert_eq!(
        series(&text, "antisway_faults_total{reason=\"invalid_input\"}"),
        Some(1.0)
    );
    assert_eq!(
        series(
            &text,
            &format!(
                "antisway_invalid_inputs_total{{signal=\"{}\"}}",
                Signal::CableLength
            )
        ),
        Some(10.0)
    );
}

/// The watchdog proves the cycle is alive: the publisher pings only when the cycle
/// counter advanced since the last ping, however often it is polled.
#[test]
fn the_watchdog_is_pinged_only_while_the_cycle_counter_advances() {
    use std::os::unix::net::UnixDatagram;
    let path = std::env::temp_dir().join(format!("antisway-wd-{}", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let server = UnixDatagram::bind(&path).unwrap();
    server.set_nonblocking(true).unwrap();
    let notifier =
        Notifier::with_socket(path.as_os_str(), Some(Duration::from_millis(40))).unwrap();
    let metrics = Arc::new(daemon_metrics(Duration::from_millis(10)).unwrap());
    let (mut into, out) = handoff(metrics);
    let mut p = Publisher::new(
        PublishContext {
            notifier: Arc::new(notifier),
            status_interval: Duration::from_secs(3600),
            snapshot: None,
        },
        out,
    );
    let pings = |server: &UnixDatagram| {
        let mut buf = [0u8; 256];
        let mut n = 0;
        while let Ok(len) = server.recv(&mut buf) {
            n += String::from_utf8_lossy(&buf[..len])
                .matches("WATCHDOG=1")
                .count();
        }
        n
    };
    let t0 = Instant::now();
    let snap = |cycles| Snapshot {
        cycles,
        good: true,
        ..Snapshot::default()
    };
    // cycling: one ping per 10 ms pace (a quarter of 40 ms) while the counter moves
    for k in 1..=10u64 {
        into.snapshot.write(snap(k));
        p.poll(t0 + Duration::from_millis(10 * k));
    }
    assert_eq!(pings(&server), 10);
    // the cycle stalls: the publisher keeps polling, no ping
    for k in 11..=40u64 {
        p.poll(t0 + Duration::from_millis(10 * k));
    }
    assert_eq!(pings(&server), 0, "no cycle, no watchdog");
    into.snapshot.write(snap(11));
    p.poll(t0 + Duration::from_millis(410));
    assert_eq!(pings(&server), 1);
    let _ = std::fs::remove_file(&path);
}
