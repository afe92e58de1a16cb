//! The daemon against `antisway sim` over real loopback Modbus TCP, time-scaled: the sim runs
//! at `--speed 5` and the daemon's controller at `cycle.time_scale = 5` (4 ms wall = 20 ms of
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

use antisway::sim::metrics::{compute, Metrics, MetricsSpec, Sample};
use common::{f32_at, free_port, repo_path, Daemon, Probe, Sim};

const SPEED: &str = "5";
const TRUTH: u16 = 300;

fn daemon_env() -> Vec<(&'static str, &'static str)> {
    vec![
        ("ANTISWAY__CYCLE__PERIOD_MS", "4"),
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
fn record(sim: &Sim, until: f64) -> (Vec<Sample>, Vec<bool>) {
    let mut p = Probe::connect(sim.addr).expect("probe connect");
    let (mut out, mut daemon_drives) = (Vec::new(), Vec::new());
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
            if s.t >= until {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(3));
    }
    (out, daemon_drives)
}

/// The metrics (antisway::sim::metrics, as `antisway simulate` computes them):
/// residual = max |payload - trolley| from 5 s to 30 s after the trolley stops.
fn metrics(samples: &[Sample]) -> Metrics {
    compute(
        samples,
        &MetricsSpec {
            move_start: 10.0,
            gust_end: None,
            stop_speed: 0.05,
            settle_band: 0.05,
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
    // the SSC run stops the trolley later than the bare move (about 46 s after the start)
    let until = 10.0 + 50.0 + 31.0;
    let h = std::thread::spawn(move || record(&bypass, until));
    let (ctl, drives) = record(&controlled, until);
    let (byp, _) = h.join().unwrap();
    let (b, c) = (metrics(&byp), metrics(&ctl));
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
