//! The fault matrix: `antisway run` -> fault injector (a Modbus TCP proxy, tests/solo/fault_injector.rs)
//! -> `antisway sim`, one daemon and one simulator for the whole run, every fault class in
//! turn on a crane running its container cycle with anti-sway ACTIVE. For every fault:
//! - the daemon stays alive;
//! - every command it sends is finite and within `controller.limits.max_acceleration`;
//! - no write has ACTIVE together with FAULT;
//! - no write after a corrupt (invalid) read has ACTIVE;
//! - the PLC drives from the operator again within its watchdog (read from the simulator's
//!   truth registers on a direct connection: drive source, register 314);
//! - the daemon is ACTIVE again after the fault clears;
//! - the fault is counted once (`antisway_faults_total`) and logged once (one `FAULT:` line).
//!
//! The table of outcomes is printed; with `FAULT_TABLE=FILE` it is also written to FILE
//! (docs/reliability.md carries it: `FAULT_TABLE=/tmp/fault_table.md cargo test --release
//! --test solo daemon::fault_matrix -- --nocapture`).

use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::common::{free_port, wait_until, Daemon, Probe, Sim};
use crate::fault_injector::{Corruption, Fault, On, Proxy};
use antisway::plc::StatusWord as W;

/// The limit the daemon runs with (`controller.limits.max_acceleration`, default).
const MAX_ACCELERATION: f32 = 1.0;
/// The simulator's daemon-heartbeat watchdog (`sim.watchdog_ms`, default) and scan.
const WATCHDOG_MS: u64 = 100;
const SCAN_MS: u64 = 10;
/// The daemon's settings for the run (short timeouts keep the matrix under a minute).
const HEARTBEAT_TIMEOUT_MS: u64 = 200;
const DAEMON_ENV: [(&str, &str); 10] = [
    ("ANTISWAY__CYCLE__MAX_INPUT_AGE_MS", "100"),
    // The matrix injects dozens of network faults a minute, each one reconnect: the
    // reconnect budget (12 a minute by default) would hold the link down between cases.
    // The budget itself is measured in tests/solo/plc/link_storm.rs.
    ("ANTISWAY__PLC__MAX_RECONNECTS_PER_MINUTE", "600"),
    ("ANTISWAY__PLC__REQUEST_TIMEOUT_MS", "40"),
    ("ANTISWAY__PLC__CONNECT_TIMEOUT_MS", "100"),
    ("ANTISWAY__PLC__BACKOFF_MIN_MS", "20"),
    ("ANTISWAY__PLC__BACKOFF_MAX_MS", "200"),
    ("ANTISWAY__CYCLE__RECOVERY_MS", "100"),
    ("ANTISWAY__CYCLE__HEARTBEAT_TIMEOUT_MS", "200"),
    ("ANTISWAY__CONTROLLER__TRANSFER_TIME", "0.2"),
    ("ANTISWAY__TELEMETRY__LOG_LEVEL", "info"),
];

/// What a case must lead to.
#[derive(Debug, Clone, Copy)]
enum Expect {
    /// One fault episode whose reason is one of these labels; `corrupt` = the read values
    /// are invalid (no ACTIVE on them).
    Fault(&'static [&'static str], bool),
    /// No fault (the value is usable: clamped, rejected sensor, ...).
    NoFault,
    /// Either (random bits may decode to a valid value).
    Either,
}

#[derive(Debug, Clone, Copy)]
enum Action {
    Inject(Fault),
    StopSim,
}

struct Case {
    name: &'static str,
    action: Action,
    expect: Expect,
}

const NET: &[&str] = &["plc_unreachable", "modbus_timeout", "modbus_protocol"];
const TIMEOUT: &[&str] = &["modbus_timeout", "plc_unreachable"];
const EXC: &[&str] = &["modbus_exception"];
const WREJ: &[&str] = &["write_rejected"];
const INVALID: &[&str] = &["invalid_input"];
const INCONSISTENT: &[&str] = &["inconsistent_input"];

fn cases() -> Vec<Case> {
    use Action::{Inject, StopSim};
    use Corruption::{Random, F32};
    use Fault as F;
    let c = |name, action, expect| Case {
        name,
        action,
        expect,
    };
    let cable = |v: f32| Inject(F::Corrupt(F32(4, v)));
    let mut v = vec![
        c(
            "refuse connections",
            Inject(F::Refuse),
            Expect::Fault(NET, false),
        ),
        c(
            "reset mid-request",
            Inject(F::ResetMidRequest),
            Expect::Fault(NET, false),
        ),
        c(
            "delay 120 ms (> 40 ms timeout)",
            Inject(F::Delay(Duration::from_millis(120))),
            Expect::Fault(TIMEOUT, false),
        ),
        c(
            "stall (no answer)",
            Inject(F::Stall),
            Expect::Fault(TIMEOUT, false),
        ),
        c(
            "drop daemon -> PLC",
            Inject(F::DropRequests),
            Expect::Fault(TIMEOUT, false),
        ),
        c(
            "drop PLC -> daemon",
            Inject(F::DropResponses),
            Expect::Fault(TIMEOUT, false),
        ),
    ];
    for (name, code) in [
        ("exception 01 on reads", 1),
        ("exception 02 on reads", 2),
        ("exception 04 on reads", 4),
        ("exception 06 on reads", 6),
    ] {
        v.push(c(
            name,
            Inject(F::Exception(code, On::Reads)),
            Expect::Fault(EXC, false),
        ));
    }
    for (name, code) in [
        ("exception 01 on writes", 1),
        ("exception 02 on writes", 2),
        ("exception 04 on writes", 4),
        ("exception 06 on writes", 6),
    ] {
        v.push(c(
            name,
            Inject(F::Exception(code, On::Writes)),
            Expect::Fault(WREJ, false),
        ));
    }
    v.extend([
        c(
            "cable length NaN",
            cable(f32::NAN),
            Expect::Fault(INVALID, true),
        ),
        c(
            "cable length +inf",
            cable(f32::INFINITY),
            Expect::Fault(INVALID, true),
        ),
        c(
            "cable length huge (1e30)",
            cable(1e30),
            Expect::Fault(INVALID, true),
        ),
        c(
            "cable length negative (-25)",
            cable(-25.0),
            Expect::Fault(INVALID, true),
        ),
        c(
            "cable length zero",
            cable(0.0),
            Expect::Fault(INVALID, true),
        ),
        c(
            "cable length below reeving (1 m)",
            cable(1.0),
            Expect::Fault(INVALID, true),
        ),
        c(
            "cable length above range (300 m)",
            cable(300.0),
            Expect::Fault(INVALID, true),
        ),
        c(
            "cable length above controller range (100 m)",
            cable(100.0),
            // beyond controller.cable_length_max: the validator's one range for the signal
            // (a 30 -> 100 m jump within one read is also faster than any hoist: whichever
            // check sees it first names it)
            Expect::Fault(&["invalid_input", "inconsistent_input"], true),
        ),
        c(
            "cable length random bits",
            Inject(F::Corrupt(Random(4))),
            Expect::Either,
        ),
        c(
            "trolley position NaN",
            Inject(F::Corrupt(F32(0, f32::NAN))),
            Expect::Fault(INVALID, true),
        ),
        c(
            "trolley position step to 100 m (plausible alone)",
            Inject(F::Corrupt(F32(0, 100.0))),
            Expect::Fault(INCONSISTENT, true),
        ),
        c(
            "cable length step to 45 m (plausible alone)",
            cable(45.0),
            Expect::Fault(INCONSISTENT, true),
        ),
        c(
            "mass step to 90 t (plausible alone)",
            Inject(F::Corrupt(F32(6, 90_000.0))),
            Expect::Fault(INCONSISTENT, true),
        ),
        c(
            "trolley velocity -inf",
            Inject(F::Corrupt(F32(2, f32::NEG_INFINITY))),
            Expect::Fault(INVALID, true),
        ),
        c(
            "mass NaN (held 10 cycles, then fault)",
            Inject(F::Corrupt(F32(6, f32::NAN))),
            Expect::Fault(INVALID, false),
        ),
        c(
            "mass above mass_max (150 t)",
            Inject(F::Corrupt(F32(6, 150_000.0))),
            Expect::Fault(&["mass_out_of_range"], true),
        ),
        c(
            "mass impossible (1e7 kg)",
            Inject(F::Corrupt(F32(6, 1e7))),
            Expect::Fault(INVALID, true),
        ),
        c(
            "operator speed reference 8 m/s (beyond 1.5 x max_speed)",
            Inject(F::Corrupt(F32(20, 8.0))),
            Expect::Fault(INVALID, true),
        ),
        c(
            "operator speed reference huge (1e30)",
            Inject(F::Corrupt(F32(20, 1e30))),
            Expect::Fault(INVALID, true),
        ),
        c(
            "operator speed reference random bits",
            Inject(F::Corrupt(Random(20))),
            Expect::Either,
        ),
        c(
            "operator acceleration demand huge (1e30) beside a speed reference (unused)",
            Inject(F::Corrupt(F32(10, 1e30))),
            Expect::NoFault,
        ),
        c(
            "sway sensor NaN (sensorless)",
            Inject(F::Corrupt(F32(8, f32::NAN))),
            Expect::NoFault,
        ),
        c(
            "PLC heartbeat frozen",
            Inject(F::FreezeHeartbeat),
            Expect::Fault(&["plc_heartbeat_frozen"], false),
        ),
        c(
            "control word toggling (mode flapping)",
            Inject(F::ToggleControlWord),
            Expect::Fault(&["mode_flapping"], false),
        ),
        c(
            "simulator stopped, restarted",
            StopSim,
            Expect::Fault(NET, false),
        ),
    ]);
    v
}

/// Drive source samples from the simulator's truth registers (0 operator, 1 daemon).
struct Truth {
    samples: Arc<Mutex<Vec<(Instant, u16)>>>,
    stop: Arc<AtomicBool>,
}

impl Truth {
    fn start(sim: std::net::SocketAddr) -> Self {
        let samples = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (s, st) = (samples.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut probe = None;
            while !st.load(Ordering::Relaxed) {
                if probe.is_none() {
                    probe = Probe::connect(sim);
                }
                match probe.as_mut().and_then(|p| p.input(314, 1)) {
                    Some(v) => s.lock().unwrap().push((Instant::now(), v[0])),
                    None => probe = None,
                }
                std::thread::sleep(Duration::from_millis(3));
            }
        });
        Self { samples, stop }
    }

    fn first_operator_after(&self, t0: Instant) -> Option<Instant> {
        self.samples
            .lock()
            .unwrap()
            .iter()
            .find(|(t, src)| *t >= t0 && *src == 0)
            .map(|(t, _)| *t)
    }

    fn daemon_drives_now(&self) -> bool {
        self.samples
            .lock()
            .unwrap()
            .last()
            .is_some_and(|(t, src)| *src == 1 && t.elapsed() < Duration::from_millis(50))
    }
}

impl Drop for Truth {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

fn fault_counts(d: &Daemon) -> Vec<(String, f64)> {
    d.metrics()
        .lines()
        .filter(|l| l.starts_with("antisway_faults_total{"))
        .filter_map(|l| {
            let (name, v) = l.rsplit_once(' ')?;
            let label = name.split('"').nth(1)?.to_string();
            Some((label, v.parse().ok()?))
        })
        .collect()
}

fn fault_lines(d: &Daemon) -> usize {
    d.log_text().matches("FAULT: ").count()
}

struct Row {
    name: &'static str,
    reason: String,
    counted: f64,
    lines: usize,
    bypass_ms: Option<u128>,
    recovered_ms: Option<u128>,
    writes: usize,
    max_command: f32,
}

/// The tests of this file run one at a time, and alone in this binary (main.rs): each runs
/// a daemon and a simulator on short timeouts, and two at once on a small machine would
/// fault on their own load.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    crate::alone()
}

#[test]
fn every_fault_is_survived_with_nothing_unsafe_on_the_wire() {
    let _serial = serial();
    let mut sim = Sim::start(free_port(), &[], &[]);
    let proxy = Proxy::start(sim.addr);
    let mut d = Daemon::start(proxy.addr, &DAEMON_ENV);
    let truth = Truth::start(sim.addr);
    let healthy = |proxy: &Proxy, truth: &Truth| {
        proxy.last_acked().is_some_and(|w| {
            w.status & W::ACTIVE != 0
                && w.status & W::FAULT == 0
                && w.at.elapsed() < Duration::from_millis(50)
        }) && truth.daemon_drives_now()
    };
    assert!(
        wait_until(Duration::from_secs(10), || healthy(&proxy, &truth)).is_some(),
        "never ACTIVE with the PLC forwarding; log:\n{}",
        d.log_text()
    );
    let mut rows = Vec::new();
    let mut problems = Vec::new();
    let mut retries: Vec<String> = Vec::new();
    let all = cases();
    let mut queue: Vec<(usize, u32)> = (0..all.len()).map(|i| (i, 0)).collect();
    queue.reverse();
    while let Some((index, attempt)) = queue.pop() {
        let case = &all[index];
        // steady ACTIVE, the simulator's drive on the daemon
        let steady = wait_until(Duration::from_secs(6), || healthy(&proxy, &truth));
        if steady.is_none() {
            problems.push(format!("{}: not ACTIVE before the fault", case.name));
            continue;
        }
        // Safety and timing findings are final (a bad command, ACTIVE with FAULT, the PLC
        // late on the operator, no recovery): never retried. A count or a log line that is
        // off may be the machine's own load (an extra timeout on a loaded 2-core host gives
        // a second episode), so such a case is run once more and the retry is reported: a
        // case that misses twice fails.
        let mut accounting: Vec<String> = Vec::new();
        std::thread::sleep(Duration::from_millis(150));
        let counts0 = fault_counts(&d);
        let lines0 = fault_lines(&d);
        let t0 = Instant::now();
        let hold = match case.expect {
            Expect::Fault(labels, _) if labels == ["plc_heartbeat_frozen"] => 600,
            _ => 400,
        };
        match case.action {
            Action::Inject(f) => {
                proxy.set(f);
                std::thread::sleep(Duration::from_millis(hold));
                proxy.set(Fault::Pass);
            }
            Action::StopSim => {
                sim.kill();
                std::thread::sleep(Duration::from_millis(hold));
                sim.restart();
            }
        }
        let t1 = Instant::now();
        let recovered = wait_until(Duration::from_secs(8), || healthy(&proxy, &truth));
        std::thread::sleep(Duration::from_millis(50));
        let counts1 = fault_counts(&d);
        let lines = fault_lines(&d) - lines0;
        let delta: Vec<(String, f64)> = counts1
            .iter()
            .map(|(l, v)| {
                let before = counts0
                    .iter()
                    .find(|(k, _)| k == l)
                    .map_or(0.0, |(_, b)| *b);
                (l.clone(), v - before)
            })
            .filter(|(_, dv)| *dv > 0.0)
            .collect();
        let counted: f64 = delta.iter().map(|(_, v)| v).sum();
        let reason = delta
            .iter()
            .map(|(l, _)| l.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        let writes = proxy.writes_since(t0);
        let max_command = writes
            .iter()
            .map(|w| w.command.abs())
            .fold(0.0f32, f32::max);
        let bypass = truth
            .first_operator_after(t0)
            .filter(|t| *t < t1 + Duration::from_millis(200));
        let bypass_ms = bypass.map(|t| t.duration_since(t0).as_millis());
        let mut safety = |m: String| problems.push(format!("{}: {m}", case.name));
        if !d.child_alive() {
            safety("daemon died".into());
            break;
        }
        for w in &writes {
            if !(w.command.is_finite() && w.command.abs() <= MAX_ACCELERATION) {
                safety(format!("command {} written", w.command));
            }
            if w.status & W::ACTIVE != 0 && w.status & W::FAULT != 0 {
                safety(format!("ACTIVE with FAULT: status {:#06x}", w.status));
            }
        }
        let mut bad = |m: String| accounting.push(format!("{}: {m}", case.name));
        if recovered.is_none() {
            safety("not ACTIVE again within 8 s after the fault cleared".into());
        }
        match case.expect {
            Expect::Fault(labels, corrupt) => {
                if counted != 1.0 || !delta.iter().all(|(l, _)| labels.contains(&l.as_str())) {
                    bad(format!(
                        "counted {counted} ({reason}), expected once as one of {labels:?}"
                    ));
                }
                if lines != 1 {
                    bad(format!("{lines} FAULT lines, expected 1"));
                }
                if corrupt {
                    // A corrupt reply the daemon used must give FAULT. One that came after the
                    // cycle's read budget was not used: the cycle coasted on the last trusted
                    // read (status bit 11, within `cycle.max_coast_ms`) and the late reply is
                    // dropped by its transaction id. So ACTIVE is a finding unless it coasted.
                    if let Some(w) = writes.iter().find(|w| {
                        w.after_corrupt_read
                            && w.status & W::ACTIVE != 0
                            && w.status & W::COASTING == 0
                    }) {
                        safety(format!(
                            "ACTIVE after a corrupt read: status {:#06x}",
                            w.status
                        ));
                    }
                }
                let bound = match labels {
                    ["plc_heartbeat_frozen"] => HEARTBEAT_TIMEOUT_MS + WATCHDOG_MS + 3 * SCAN_MS,
                    _ => WATCHDOG_MS + 3 * SCAN_MS + 40,
                };
                match (bypass_ms, case.action) {
                    (_, Action::StopSim) => {} // the PLC itself is gone
                    (Some(ms), _) if ms <= u128::from(bound) => {}
                    (other, _) => safety(format!(
                        "PLC on the operator after {other:?} ms, bound {bound} ms"
                    )),
                }
            }
            Expect::NoFault => {
                if counted != 0.0 || lines != 0 {
                    bad(format!("unexpected fault: {reason} ({lines} lines)"));
                }
            }
            Expect::Either => {
                if counted > 1.0 || lines > 1 {
                    bad(format!(
                        "counted {counted} ({reason}), {lines} lines: more than once"
                    ));
                }
            }
        }
        if !accounting.is_empty() {
            if attempt < 1 {
                retries.push(format!("retried: {}", accounting.join("; ")));
                queue.push((index, attempt + 1));
                continue;
            }
            problems.extend(accounting);
        }
        rows.push(Row {
            name: case.name,
            reason: if reason.is_empty() {
                "-".into()
            } else {
                reason
            },
            counted,
            lines,
            bypass_ms: if matches!(case.action, Action::StopSim) {
                None
            } else {
                bypass_ms
            },
            recovered_ms: recovered.map(|_| {
                proxy
                    .all_writes()
                    .iter()
                    .find(|w| w.at >= t1 && w.acked && w.status & W::ACTIVE != 0)
                    .map_or(0, |w| w.at.duration_since(t1).as_millis())
            }),
            writes: writes.len(),
            max_command,
        });
    }
    let table = render(&rows);
    println!("{table}");
    println!("{} retries: {}", retries.len(), retries.join("\n"));
    if let Some(path) = std::env::var_os("FAULT_TABLE") {
        std::fs::write(path, &table).unwrap();
    }
    assert!(d.child_alive());
    assert_eq!(d.terminate(), Some(0));
    assert!(problems.is_empty(), "{}\n{table}", problems.join("\n"));
}

fn render(rows: &[Row]) -> String {
    let mut t = String::from(
        "| fault (400 ms; heartbeat 600 ms) | fault counted (reason) | FAULT lines | PLC on the operator after [ms] | ACTIVE again after the fault cleared [ms] | writes checked | max abs command [m/s²] |\n|---|---|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let ms = |v: Option<u128>| v.map_or("-".to_string(), |v| v.to_string());
        let _ = writeln!(
            t,
            "| {} | {} ({}) | {} | {} | {} | {} | {:.3} |",
            r.name,
            r.counted.abs(),
            r.reason,
            r.lines,
            ms(r.bypass_ms),
            ms(r.recovered_ms),
            r.writes,
            r.max_command
        );
    }
    t
}

/// On a link that answers once per connection and then resets, the backoff used to
/// restart from its minimum after every good read (a reconnect every ~50 ms, ~70 log
/// lines/s), a reason change counted the fault again, and every reconnect was logged twice.
/// Now: one episode, one count, one FAULT line, the backoff grows to its cap, and the
/// drop/reconnect lines are rate-limited.
#[test]
fn a_flapping_link_is_one_episode_with_growing_backoff_and_few_log_lines() {
    let _serial = serial();
    let sim = Sim::start(free_port(), &[], &[]);
    let proxy = Proxy::start(sim.addr);
    let mut d = Daemon::start(proxy.addr, &DAEMON_ENV);
    assert!(
        wait_until(Duration::from_secs(10), || proxy
            .last_acked()
            .is_some_and(|w| w.status & W::ACTIVE != 0))
        .is_some(),
        "never ACTIVE; log:\n{}",
        d.log_text()
    );
    let reconnects = |d: &Daemon| {
        crate::common::metric(&d.metrics(), "antisway_plc_reconnects_total").unwrap_or(0.0)
    };
    let (r0, lines0) = (reconnects(&d), fault_lines(&d));
    let counts0: f64 = fault_counts(&d).iter().map(|(_, v)| v).sum();
    let log0 = d.log_text().lines().count();
    proxy.set(Fault::Flap);
    std::thread::sleep(Duration::from_secs(3));
    let flaps = reconnects(&d) - r0;
    let counted: f64 = fault_counts(&d).iter().map(|(_, v)| v).sum::<f64>() - counts0;
    let lines = fault_lines(&d) - lines0;
    let log = d.log_text();
    let new_lines: Vec<&str> = log.lines().skip(log0).collect();
    proxy.set(Fault::Pass);
    assert!(
        wait_until(Duration::from_secs(8), || proxy.last_acked().is_some_and(
            |w| w.status & W::ACTIVE != 0 && w.at.elapsed() < Duration::from_millis(50)
        ))
        .is_some(),
        "not ACTIVE again"
    );
    eprintln!("3 s of flapping: {flaps} reconnects, {counted} faults counted, {lines} FAULT lines, {} log lines", new_lines.len());
    assert!(flaps >= 3.0, "the link did flap: {flaps}");
    assert!(
        flaps <= 30.0,
        "{flaps} reconnects in 3 s: backoff not growing"
    );
    assert_eq!(counted, 1.0, "one episode");
    assert_eq!(lines, 1, "one FAULT line");
    assert!(
        new_lines.len() <= 6,
        "{} log lines in 3 s:\n{}",
        new_lines.len(),
        new_lines.join("\n")
    );
    assert!(d.child_alive());
    assert_eq!(d.terminate(), Some(0));
}

/// The largest |payload offset from the trolley| [m] (simulator truth register 304) seen
/// while `f` runs, sampled every 10 ms on a direct connection.
fn max_offset_during(sim: std::net::SocketAddr, secs: f64, mut f: impl FnMut(f64)) -> f64 {
    let mut probe = Probe::connect(sim).expect("truth connection");
    let t0 = Instant::now();
    let mut max: f64 = 0.0;
    while t0.elapsed().as_secs_f64() < secs {
        if let Some(w) = probe.input(304, 2) {
            max = max.max(crate::common::f32_at(&w, 0).abs());
        }
        f(t0.elapsed().as_secs_f64());
        std::thread::sleep(Duration::from_millis(10));
    }
    max
}

/// A sway sensor frozen at 0.1 rad for 5 s on a parked crane used to make the daemon
/// swing the load to 762 mm during and 1765-3317 mm after (3-6 mm before). The reading is
/// now checked against the pendulum model: rejected (status bit 8, sensorless, counted),
/// and the load stays still.
#[test]
fn a_stuck_sway_sensor_is_rejected_and_the_parked_load_stays_still() {
    let _serial = serial();
    let sim = Sim::start(free_port(), &[], &[("ANTISWAY__SIM__OPERATOR_DEMAND", "0")]);
    let proxy = Proxy::start(sim.addr);
    let mut d = Daemon::start(proxy.addr, &DAEMON_ENV);
    assert!(
        wait_until(Duration::from_secs(10), || proxy
            .last_acked()
            .is_some_and(|w| w.status & W::ACTIVE != 0))
        .is_some(),
        "never ACTIVE; log:\n{}",
        d.log_text()
    );
    let before = max_offset_during(sim.addr, 3.0, |_| {});
    let t0 = Instant::now();
    proxy.set(Fault::Corrupt(Corruption::F32(8, 0.1)));
    let during = max_offset_during(sim.addr, 5.0, |_| {});
    proxy.set(Fault::Pass);
    let t1 = Instant::now();
    let after = max_offset_during(sim.addr, 8.0, |_| {});
    let writes = proxy.writes_since(t0);
    let toggles = proxy
        .writes_since(t1)
        .windows(2)
        .filter(|p| (p[0].status ^ p[1].status) & W::SWAY_SENSOR_REJECTED != 0)
        .count();
    let max_cmd_after = proxy
        .writes_since(t1)
        .iter()
        .map(|w| w.command.abs())
        .fold(0.0f32, f32::max);
    eprintln!("after the fault: {toggles} bit-8 toggles, max |command| {max_cmd_after}");
    let flagged = writes
        .iter()
        .find(|w| w.status & W::SWAY_SENSOR_REJECTED != 0)
        .map(|w| w.at.duration_since(t0));
    let rejected_cycles = crate::common::metric(
        &d.metrics(),
        "antisway_invalid_inputs_total{signal=\"sway_angle\"}",
    )
    .unwrap_or(0.0);
    eprintln!(
        "stuck sway sensor (0.1 rad, 5 s, parked): payload offset before {:.1} mm, during {:.1} mm, after {:.1} mm; rejected after {flagged:?}, {rejected_cycles} cycles counted",
        before * 1e3,
        during * 1e3,
        after * 1e3
    );
    let flagged = flagged.expect("the stuck sensor was never rejected (status bit 8)");
    assert!(flagged <= Duration::from_millis(2500), "{flagged:?}");
    assert!(rejected_cycles > 100.0, "{rejected_cycles}");
    assert!(during < 0.05, "load swung to {during} m during");
    assert!(after < 0.05, "load swung to {after} m after");
    assert!(d.child_alive());
    assert_eq!(d.terminate(), Some(0));
}
