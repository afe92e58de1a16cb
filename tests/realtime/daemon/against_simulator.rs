//! The daemon against `antisway sim` over real loopback Modbus TCP, both processes in real
//! time: the network paths of the contract.
//!
//! - Mode changes through the PLC control word (the sim's panel register): SHADOW writes the
//!   operator demand and the PLC keeps driving from the operator; ACTIVE hands the drive to
//!   the daemon; OFF gives it back.
//! - The sim is killed and restarted: FAULT on /readyz and in metrics while it is gone, back
//!   to ACTIVE within 2 s of it returning; /metrics passes promtool.
//!
//! (The standard move's residual sway, daemon ACTIVE vs bypass, is measured in virtual time
//! by `tests/offline/daemon/contract_cycles.rs`, and end to end over loopback by `tests/solo/daemon/demo_command.rs`.)

use std::time::Duration;

use antisway::plc::StatusWord as W;

use crate::common::{f32_at, free_port, metric, wait_until, Daemon, Probe, Sim};

const PANEL: u16 = 200;
const TRUTH: u16 = 300;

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
    let log = d.log_text_with("mode active -> off", Duration::from_secs(2));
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
    crate::common::promtool_check(&m);
}

/// The field report's runaway, reproduced as reported: `antisway sim` with the standard
/// move's scenario plus `antisway run`, over loopback Modbus TCP in real time (the sim at
/// 4x), the sim's panel fault bit (cable length NaN, holding 201 bit 3) for 0.2 s of crane
/// time 7.5 s into the move. Before, the daemon drove the trolley on at -0.823 m/s after
/// the operator's move (-57 m at 79 s). Now the trolley is at rest where the operator's own
/// motion ends.
#[test]
fn a_fault_mid_move_over_modbus_leaves_the_trolley_at_rest_where_the_operator_stopped() {
    let scenario = crate::common::repo_path("config/scenarios/grid_50t_25m.toml");
    let sim = Sim::start(
        free_port(),
        &[
            "--speed",
            "4",
            "--scenario",
            &scenario.display().to_string(),
        ],
        &[],
    );
    // The daemon on the sim's crane clock (as `antisway demo --speed 4` runs it).
    let d = Daemon::start(sim.addr, &[("ANTISWAY__CYCLE__TIME_SCALE", "4")]);
    let mut p = Probe::connect(sim.addr).unwrap();
    let crane_time = |p: &mut Probe| p.input(TRUTH, 19).map(|t| f32_at(&t, 0));
    // The move starts at 1 s; the fault 7.5 s into it, for 0.2 s of crane time.
    let (fault_at, fault_end) = (8.5, 8.7);
    let mut injected = (false, false);
    let mut saw_fault = false;
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    loop {
        assert!(std::time::Instant::now() < deadline, "{}", d.log_text());
        let Some(t) = crane_time(&mut p) else {
            continue;
        };
        if !injected.0 && t >= fault_at {
            p.write(PANEL + 1, &[1 << 3]).unwrap();
            injected.0 = true;
        }
        if injected.0 && !injected.1 && t >= fault_end {
            p.write(PANEL + 1, &[0]).unwrap();
            injected.1 = true;
        }
        if injected.0 && !injected.1 {
            saw_fault |= p.holding(107, 1).is_some_and(|w| w[0] & W::FAULT != 0);
        }
        // Release 13.33 s into the move, the ramp 6 s, one period 9.9 s, and a margin.
        if t >= 1.0 + 13.33 + 6.0 + 9.9 + 5.0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let pos = p.holding(0, 4).unwrap();
    let (x, v) = (f32_at(&pos, 0), f32_at(&pos, 2));
    let truth = p.input(TRUTH, 19).unwrap();
    let operator_end = f32_at(&truth, 12);
    eprintln!(
        "fault 7.5 s into the move over Modbus: trolley at {x:.3} m moving {v:+.4} m/s, the operator's own motion ends at {operator_end:.3} m"
    );
    assert!(saw_fault, "the fault never showed: {}", d.log_text());
    assert!(v.abs() <= 0.02, "still moving at {v} m/s: {}", d.log_text());
    assert!(
        (x - operator_end).abs() <= 0.3,
        "{x} m vs the operator's {operator_end} m: {}",
        d.log_text()
    );
    let ready = d.readyz();
    assert_eq!(ready.0, 200, "{ready:?}");
}
