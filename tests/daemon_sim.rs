//! The daemon against `antisway sim` over real loopback Modbus TCP, time-scaled: the sim runs
//! at `--speed 5` and the daemon's controller at `cycle.time_scale = 5` (10 ms wall = 50 ms of
//! crane time per cycle).
//!
//! - The standard 40 m move (50 t, 25 m): residual sway (max |payload - trolley| from 5 s to
//!   30 s after the operator's motion ends) with the daemon ACTIVE is >= 80% below the same
//!   move in bypass.
//! - Mode changes through the PLC control word (the sim's panel register): SHADOW writes the
//!   operator demand and the PLC keeps driving from the operator; ACTIVE hands the drive to
//!   the daemon; OFF gives it back.
//! - The sim is killed and restarted: FAULT on /readyz and in metrics while it is gone, back
//!   to ACTIVE within 2 s of it returning; /metrics passes promtool.

mod common;

use std::time::{Duration, Instant};

use antisway::plc::StatusWord as W;

use antisway::sim::score::{compute, Sample, Score, ScoreSpec};
use common::{f32_at, free_port, metric, repo_path, wait_until, Daemon, Probe, Sim};

const SPEED: &str = "5";
const TRUTH: u16 = 300;

fn daemon_env() -> Vec<(&'static str, &'static str)> {
    vec![
        ("ANTISWAY__CYCLE__PERIOD_MS", "10"),
        ("ANTISWAY__CYCLE__TIME_SCALE", SPEED),
        // the sim's 10 ms crane-time scan is 2 ms wall: heartbeat bound stays generous
        ("ANTISWAY__CYCLE__HEARTBEAT_TIMEOUT_MS", "200"),
    ]
}

/// The standard move with a 10 s (crane) pause first so the daemon is connected and
/// ACTIVE before the trolley starts.
fn standard_move() -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo_path("config/scenarios/grid_50t_25m.toml"))
        .unwrap()
        .replace("wait = 1.0", "wait = 10.0");
    let p = std::env::temp_dir().join(format!(
        "antisway-standard-move-{}.toml",
        std::process::id()
    ));
    std::fs::write(&p, text).unwrap();
    p
}

/// Samples the sim (PLC registers + truth block) until crane time `until`.
fn record(sim: &Sim, until: f64) -> (Vec<Sample>, Vec<bool>, u16) {
    let mut p = Probe::connect(sim.addr).expect("probe connect");
    let (mut out, mut daemon_drives, mut slipped) = (Vec::new(), Vec::new(), 0);
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(90) {
        if let (Some(plc), Some(w)) = (p.holding(0, 12), p.input(TRUTH, 19)) {
            let s = Sample {
                t: f32_at(&w, 0),
                trolley_position: f32_at(&plc, 0),
                trolley_velocity: f32_at(&plc, 2),
                command: f32_at(&w, 8),
                operator_acceleration: f32_at(&plc, 10),
                lateral_offset: f32_at(&w, 4),
                sway_angle: f32_at(&w, 2),
                sway_angle_used: f64::NAN,
                frequency_hz: f64::NAN,
                cable_length: f32_at(&plc, 4),
                mass: f32_at(&w, 10),
                operator_position: f32_at(&w, 12),
            };
            out.push(s);
            daemon_drives.push(w[14] == 1);
            slipped = w[18];
            if s.t >= until {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(3));
    }
    (out, daemon_drives, slipped)
}

/// The figures (antisway::sim::score, as `antisway simulate` computes them):
/// residual = max |payload - trolley| from 5 s to 30 s after the trolley stops.
fn score(samples: &[Sample]) -> Score {
    compute(
        samples,
        &ScoreSpec {
            move_start: 10.0,
            gust_end: None,
            stop_speed: 0.05,
            settle_band: 0.05,
            // 40 m at up to 3 m/s and 0.5 m/s^2: 40/3 + 3/0.5
            operator_move_time: 19.33,
        },
    )
}

#[test]
fn residual_sway_after_the_standard_move_is_80_percent_below_bypass() {
    let scenario = standard_move();
    let sc = scenario.to_str().unwrap();
    // both runs at once: the bypass crane (control word 0, no daemon needed: the PLC drives
    // from the operator) and the controlled crane with the daemon
    let bypass = Sim::start(
        free_port(),
        &["--speed", SPEED, "--scenario", sc, "--control-word", "0"],
        &[],
    );
    let controlled = Sim::start(
        free_port(),
        &["--speed", SPEED, "--scenario", sc, "--control-word", "1"],
        &[],
    );
    let d = Daemon::start(controlled.addr, &daemon_env());
    // the SSC run stops the trolley later than the bare move (45..55 s after the start)
    let until = 10.0 + 60.0 + 35.0;
    let h = std::thread::spawn(move || record(&bypass, until));
    let (ctl, drives, slipped) = record(&controlled, until);
    let (byp, _, _) = h.join().unwrap();
    let m = d.metrics();
    eprintln!(
        "sim slipped {slipped} physics steps; daemon skipped {:?} ticks, {:?} overruns",
        metric(&m, "antisway_skipped_ticks_total"),
        metric(&m, "antisway_cycle_overruns_total")
    );
    let (b, c) = (score(&byp), score(&ctl));
    let during = ctl
        .iter()
        .zip(&drives)
        .filter(|(s, _)| s.t > 10.0 && s.t < c.stop_time);
    let (n, by_daemon) = during.fold((0, 0), |(n, k), (_, d)| (n + 1, k + usize::from(*d)));
    eprintln!(
        "standard move 50 t / 25 m (speed {SPEED}x): bypass peak {:.0} mm residual {:.0} mm \
         (stop {:.2} s); daemon ACTIVE peak {:.0} mm residual {:.0} mm (stop {:.2} s, settle {:?} s, \
         final error {:.3} m): {:.1}% lower; daemon drove {by_daemon}/{n} samples",
        b.peak_sway * 1e3,
        b.residual_sway * 1e3,
        b.stop_time,
        c.peak_sway * 1e3,
        c.residual_sway * 1e3,
        c.stop_time,
        c.settle_time,
        c.final_position_error,
        100.0 * (1.0 - c.residual_sway / b.residual_sway)
    );
    assert!(b.window_complete && c.window_complete, "runs too short");
    assert!(
        b.residual_sway > 1.0,
        "bypass residual {} m: the move must leave real sway",
        b.residual_sway
    );
    assert!(
        by_daemon as f64 > 0.95 * n as f64,
        "daemon drove only {by_daemon}/{n}\n{}",
        d.log_text()
    );
    assert!(
        c.residual_sway <= 0.2 * b.residual_sway,
        "residual {} m vs bypass {} m",
        c.residual_sway,
        b.residual_sway
    );
}

const PANEL: u16 = 200;

/// Reads the PLC's demand (10), the daemon's command (100) and status (107), and the drive
/// source from the truth block: (demand, command, status, daemon drives). (The sim answers
/// undefined registers with exception 02, so the blocks are read one by one.)
fn plc_view(p: &mut Probe) -> Option<(f64, f64, u16, bool)> {
    let demand = p.holding(10, 2)?;
    let out = p.holding(100, 8)?;
    let t = p.input(TRUTH, 19)?;
    Some((f32_at(&demand, 0), f32_at(&out, 0), out[7], t[14] == 1))
}

#[test]
fn modes_change_through_the_plc_control_word() {
    let sim = Sim::start(
        free_port(),
        &["--control-word", "0", "--demand", "0.2"],
        &[],
    );
    let mut d = Daemon::start(sim.addr, &[]);
    let mut p = Probe::connect(sim.addr).unwrap();
    let ok = wait_until(
        Duration::from_secs(5),
        || matches!(plc_view(&mut p), Some((dm, c, s, false)) if s & (W::ACTIVE | W::SHADOW | W::FAULT) == 0 && c == dm && (dm - 0.2).abs() < 1e-6),
    );
    assert!(
        ok.is_some(),
        "not OFF with command = demand: {:?}\n{}",
        plc_view(&mut p),
        d.log_text()
    );

    // SHADOW through the control word: command = operator demand, the PLC keeps driving
    p.write(PANEL, &[0b10]).unwrap();
    assert!(wait_until(Duration::from_secs(2), || plc_view(&mut p)
        .is_some_and(|v| v.2 & W::SHADOW != 0))
    .is_some());
    for _ in 0..50 {
        let (demand, command, status, daemon_drives) = plc_view(&mut p).unwrap();
        assert_eq!(status & W::ACTIVE, 0);
        assert_eq!(command, demand, "SHADOW writes the operator demand");
        assert!(!daemon_drives, "SHADOW must not take the drive");
        std::thread::sleep(Duration::from_millis(10));
    }
    // ACTIVE: the PLC hands the drive to the daemon
    p.write(PANEL, &[0b01]).unwrap();
    let took = wait_until(Duration::from_secs(2), || {
        plc_view(&mut p).is_some_and(|v| v.2 & W::ACTIVE != 0 && v.3)
    });
    assert!(
        took.is_some(),
        "never ACTIVE/daemon-driven: {:?}",
        plc_view(&mut p)
    );
    // OFF again: the drive goes back to the operator
    p.write(PANEL, &[0]).unwrap();
    assert!(wait_until(Duration::from_secs(3), || {
        plc_view(&mut p).is_some_and(|v| v.2 & (W::ACTIVE | W::SHADOW) == 0 && !v.3)
    })
    .is_some());
    let log = d.log_text();
    for t in [
        "mode off -> shadow",
        "mode shadow -> active",
        "mode active -> off",
    ] {
        assert_eq!(log.matches(t).count(), 1, "expected one `{t}` in\n{log}");
    }
    assert_eq!(d.terminate(), Some(0));
}

#[test]
fn sim_killed_and_restarted_daemon_faults_then_reconnects_within_2_s() {
    let mut sim = Sim::start(free_port(), &[], &[]);
    let mut d = Daemon::start(sim.addr, &[]);
    let mut p = Probe::connect(sim.addr).unwrap();
    assert!(wait_until(Duration::from_secs(5), || plc_view(&mut p)
        .is_some_and(|v| v.2 & W::ACTIVE != 0))
    .is_some());
    assert_eq!(d.readyz().0, 200, "{}", d.readyz().1);
    drop(p);

    sim.kill();
    let t = wait_until(Duration::from_secs(2), || d.readyz().0 == 503);
    assert!(t.is_some(), "/readyz still ready after the PLC vanished");
    std::thread::sleep(Duration::from_secs(3)); // the backoff reaches its 1 s cap
    let m = d.metrics();
    assert_eq!(
        metric(&m, "antisway_mode{mode=\"fault\"}"),
        Some(1.0),
        "{m}"
    );
    assert_eq!(metric(&m, "antisway_plc_connected"), Some(0.0));
    assert!(
        metric(&m, "antisway_faults_total{reason=\"plc_unreachable\"}").unwrap_or(0.0) >= 1.0,
        "{m}"
    );
    assert!(
        d.child_alive(),
        "the daemon must keep running without its PLC"
    );

    sim.restart();
    let mut p = Probe::connect(sim.addr).unwrap();
    let took = wait_until(Duration::from_secs(5), || {
        plc_view(&mut p).is_some_and(|v| v.2 & W::ACTIVE != 0)
    })
    .expect("never ACTIVE again");
    eprintln!("ACTIVE again {took:?} after antisway sim came back");
    assert!(took < Duration::from_secs(2), "took {took:?}");
    assert!(wait_until(Duration::from_secs(1), || d.readyz().0 == 200).is_some());
    let m = d.metrics();
    assert!(
        metric(&m, "antisway_plc_reconnects_total").unwrap_or(0.0) >= 1.0,
        "{m}"
    );
    common::promtool_check(&m);
}
