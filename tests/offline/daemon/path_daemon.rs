//! Path mode through the daemon's cycle core and the PLC contract: the simulated PLC
//! serves the ship profile block and requests the move (control word bit 3 with registers
//! 14 and 16), the daemon plans off its cycle (the harness delivers the plan 0.2 s later),
//! writes the hoist speed command with status bit 14, and the PLC forwards it to the hoist.
//! Scored on the plant's truth: the true clearance from the load's corners, the landing.

use antisway::control::path::execute::stop_reach;
use antisway::daemon::path_mode::{PathReason, PathState};
use antisway::plc::{Signal, StatusWord, Value};
use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::sim_registers::faults;
use antisway::sim::simulated_plc::apply_overrides;

use super::scenario;

const ENABLE: u16 = 0b001;

/// What one daemon path move measured.
#[derive(Debug)]
struct DaemonPath {
    cycle_time: f64,
    least_clearance: f64,
    residual: f64,
    end_error: f64,
    landing_speed: f64,
    active_cycles: usize,
    /// Bit 14 written without ACTIVE, or a hoist command written without bit 14.
    contract_breaches: usize,
    largest_command: f64,
    plans: usize,
}

fn run(name: &str) -> DaemonPath {
    let mut s = Settings::default();
    s.sim.control_word = ENABLE;
    let sc = apply_overrides(scenario(name), &s.sim);
    let sec = sc.path.clone().unwrap();
    let mut h = Harness::with_scenario(&s, &sc).unwrap();
    let target_length = h.plc().path().unwrap().target_length;
    let landing_height = s.path.landing_height;
    let mut out = DaemonPath {
        cycle_time: f64::NAN,
        least_clearance: f64::INFINITY,
        residual: 0.0,
        end_error: f64::NAN,
        landing_speed: 0.0,
        active_cycles: 0,
        contract_breaches: 0,
        largest_command: 0.0,
        plans: 0,
    };
    let mut lowering_seen = false;
    for _ in 0..(120.0 / 0.01) as usize {
        let r = h.cycle();
        if std::env::var("PATH_TRACE").is_ok() && (h.time() * 100.0).round() as u64 % 50 == 0 {
            let truth = h.snapshot().truth;
            println!(
                "t {:.2} x {:.3} sway {:.3} rope {:.2} status {:#06x} path {:?} {:?} hoist {:.3} mode {:?} fault {:?}",
                h.time(),
                truth.trolley.position,
                truth.lateral_offset,
                truth.cable_length,
                r.outputs.status_word.bits(),
                r.path.state,
                r.path.reason,
                r.outputs.hoist_speed_command,
                r.mode,
                r.fault
            );
            if h.time() < 1.1 {
                println!("{:?}", h.snapshot().measurements);
            }
        }
        let w = r.outputs.status_word;
        let v = r.outputs.hoist_speed_command;
        if w.has(StatusWord::PATH_ACTIVE) {
            out.active_cycles += 1;
            if !w.forwardable() {
                out.contract_breaches += 1;
            }
        } else if v != 0.0 {
            out.contract_breaches += 1;
        }
        out.largest_command = out.largest_command.max(v.abs());
        let snap = h.snapshot();
        let truth = snap.truth;
        let p = h.plc().path().unwrap();
        if snap.time >= sec.request_at {
            out.least_clearance = out.least_clearance.min(p.clearance);
        }
        lowering_seen |= truth.hoist_rate > 0.05;
        let landing = lowering_seen && truth.cable_length >= target_length - landing_height;
        if landing && out.cycle_time.is_nan() {
            out.residual = out.residual.max(truth.lateral_offset.abs());
            out.landing_speed = out.landing_speed.max(truth.hoist_rate);
        }
        if out.cycle_time.is_nan()
            && lowering_seen
            && (truth.trolley.position - sec.target).abs() <= 0.02
            && truth.trolley.velocity.abs() <= 0.01
            && (truth.cable_length - target_length).abs() <= 0.01
            && truth.hoist_rate.abs() <= 0.01
        {
            out.cycle_time = snap.time - sec.request_at;
            out.end_error = (truth.payload.x - sec.target).abs();
            break;
        }
    }
    out.plans = h.path_plans().len();
    out
}

/// The six profile scenarios through the daemon: every move clear by the clearance on the
/// plant's truth, landed within 50 mm of sway and 20 mm of the target, at the landing
/// speed, with bit 14 and the hoist command only on forwardable writes, no slower than the
/// offline run of the same plan by more than the plan's latency and a few scans, and
/// within 0.8 of the sequential move (a), run offline in the same test. (The 20 t
/// ship-to-quay move took 0.817 of (a) while the landing was released on the load's
/// offset at its start alone; with the second hold just above the touchdown, 0.68,
/// docs/path.md "The landing".)
#[test]
fn the_daemon_runs_path_moves_through_the_plc_contract() {
    // (scenario, the offline run's cycle time [s], docs/path.md "Measured")
    let names = [
        ("path_quay_to_ship_65t", 34.39),
        ("path_ship_to_quay_20t", 28.39),
        ("path_hatch_cover_20t_sensorless", 30.64),
        ("path_short_over_stack_65t", 23.33),
        ("path_long_ship_to_quay_65t_sensorless", 34.48),
        ("path_short_20t_sensorless", 23.01),
    ];
    let only = std::env::var("PATH_ONLY").ok();
    let mut failures = Vec::new();
    for (name, offline) in names {
        if only.as_deref().is_some_and(|o| !name.contains(o)) {
            continue;
        }
        let r = run(name);
        let sequential = sequential_time(name);
        let ratio = r.cycle_time / sequential;
        println!("{name}: {ratio:.3} of (a) ({sequential:.2} s): {r:?}");
        let checks = [
            ("one plan", r.plans == 1),
            ("bit 14 seen", r.active_cycles > 100),
            ("no contract breach", r.contract_breaches == 0),
            ("hoist command within 3 m/s", r.largest_command <= 3.0),
            ("true clearance >= 0.5 m", r.least_clearance >= 0.5),
            ("residual <= 50 mm", r.residual <= 0.050),
            ("end error <= 20 mm", r.end_error <= 0.020),
            ("landing <= 0.3 m/s (+1 mm/s)", r.landing_speed <= 0.301),
            (
                "cycle time within 1 s of the offline run",
                r.cycle_time <= offline + 1.0,
            ),
            ("cycle time <= 0.8 of (a)", ratio <= 0.8),
        ];
        for (what, ok) in checks {
            if !ok {
                failures.push(format!("{name}: {what}: {r:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The sequential move (a) of `name`, offline: raise, travel, lower, each with today's
/// positioning anti-sway (docs/path.md, "Baselines") [s].
fn sequential_time(name: &str) -> f64 {
    use antisway::control::path::{PathSettings, Schedule};
    use antisway::control::ControllerSettings;
    use antisway::sim::offline::path_run;
    let run = path_run::run(
        &scenario(name),
        &ControllerSettings::default(),
        &PathSettings::default(),
        Schedule::Sequential,
    )
    .unwrap();
    run.score.cycle_time
}

/// One cycle of a path move through the daemon, as the plant and the wire saw it.
#[derive(Debug, Clone)]
struct Cycle {
    t: f64,
    status: StatusWord,
    hoist_command: f64,
    state: PathState,
    reason: Option<PathReason>,
    event: Option<PathReason>,
    /// The PLC forwarded the hoist command this scan.
    forwarded: bool,
    trolley: f64,
    trolley_speed: f64,
    hoist_rate: f64,
    clearance: f64,
    offset: f64,
    rope: f64,
}

/// `path_quay_to_ship_65t` through the daemon; `act(h, t)` runs before every cycle.
fn trace(seconds: f64, mut act: impl FnMut(&mut Harness, f64)) -> (Vec<Cycle>, Harness) {
    let mut s = Settings::default();
    s.sim.control_word = ENABLE;
    let sc = apply_overrides(scenario("path_quay_to_ship_65t"), &s.sim);
    let mut h = Harness::with_scenario(&s, &sc).unwrap();
    let mut out = Vec::new();
    for _ in 0..(seconds / 0.01) as usize {
        let t = h.time();
        act(&mut h, t);
        let r = h.cycle();
        let snap = h.snapshot();
        let p = h.plc().path().unwrap();
        out.push(Cycle {
            t,
            status: r.outputs.status_word,
            hoist_command: r.outputs.hoist_speed_command,
            state: r.path.state,
            reason: r.path.reason,
            event: r.path.event.as_ref().map(|e| e.0),
            forwarded: p.forwarded,
            trolley: snap.truth.trolley.position,
            trolley_speed: snap.truth.trolley.velocity,
            hoist_rate: snap.truth.hoist_rate,
            clearance: p.clearance,
            offset: snap.truth.lateral_offset,
            rope: snap.truth.cable_length,
        });
    }
    (out, h)
}

/// The first cycle with both axes at rest, half a second or more after a stop at `t`.
fn first_rest(cycles: &[Cycle], t: f64) -> &Cycle {
    cycles
        .iter()
        .find(|c| c.t > t + 0.5 && c.trolley_speed.abs() <= 0.02 && c.hoist_rate.abs() <= 0.02)
        .expect("never at rest")
}

/// Every cycle: bit 14 and a non-zero hoist command only on a forwardable write.
fn contract_kept(cycles: &[Cycle]) -> bool {
    cycles.iter().all(|c| {
        let active = c.status.has(StatusWord::PATH_ACTIVE);
        (!active || c.status.forwardable()) && (active || c.hoist_command == 0.0)
    })
}

/// The PLC's profile stops answering 11.85 s into the move (the trolley at full speed over the
/// deck): after `path.profile_ttl_ms` the move stops, both axes, and stays refused.
#[test]
fn a_profile_that_goes_stale_mid_move_stops_both_axes() {
    const CUT: f64 = 11.85;
    let (cycles, _) = trace(40.0, |h, t| {
        if (t - CUT).abs() < 0.005 {
            h.set_profile_served(false);
        }
    });
    if std::env::var("PATH_TRACE").is_ok() {
        for c in cycles
            .iter()
            .filter(|c| c.t >= CUT && ((c.t * 100.0).round() as u64) % 100 == 0)
        {
            println!(
                "{:.2} {:?} {:?} x {:.2} v {:.2} hoist {:.2} status {:#06x} sway {:.3}",
                c.t,
                c.state,
                c.reason,
                c.trolley,
                c.trolley_speed,
                c.hoist_rate,
                c.status.bits(),
                c.offset
            );
        }
    }
    assert!(contract_kept(&cycles));
    let at_cut = cycles.iter().find(|c| c.t >= CUT).unwrap();
    assert!(
        at_cut.status.has(StatusWord::PATH_ACTIVE) && at_cut.trolley_speed.abs() >= 1.0,
        "the move was running at the cut: {at_cut:?}"
    );
    let stop = cycles
        .iter()
        .find(|c| c.t > CUT && c.reason == Some(PathReason::ProfileStale))
        .expect("no profile_stale");
    let after = stop.t - CUT;
    println!("stale after {after:.2} s, at {:.2} m", stop.trolley);
    // One TTL (1 s) plus one read period (0.2 s) and a cycle.
    assert!(after <= 1.0 + 0.2 + 0.02, "{after}");
    assert_eq!(
        cycles
            .iter()
            .filter(|c| c.event == Some(PathReason::ProfileStale))
            .count(),
        1,
        "logged and counted once"
    );
    // From the stop on: refused, never a lowering; bit 14 only while a raise under way
    // goes on to the clear length (and the PLC forwards nothing else, from the scan after).
    let later: Vec<&Cycle> = cycles.iter().filter(|c| c.t >= stop.t).collect();
    let bad = later.iter().find(|c| {
        !(c.status.has(StatusWord::PATH_REFUSED)
            && c.hoist_command <= 0.0
            && (c.status.has(StatusWord::PATH_ACTIVE) == (c.hoist_command < 0.0)))
    });
    assert!(bad.is_none(), "after the stop: {bad:?}");
    // The PLC forwards the hoist only after a write with bit 14 (it scans the last write).
    assert!(cycles
        .windows(2)
        .all(|w| !w[1].forwarded || w[0].status.has(StatusWord::PATH_ACTIVE)));
    // The stop: both axes at rest within a shaped stop's reach of where it began.
    let rest = first_rest(&cycles, stop.t);
    let reach = stop_reach(stop.trolley_speed, 25.0, 0.45, 9.81);
    let end = cycles.last().unwrap();
    let drift = cycles
        .iter()
        .filter(|c| c.t >= rest.t)
        .map(|c| (c.trolley - rest.trolley).abs())
        .fold(0.0, f64::max);
    let least = cycles
        .iter()
        .map(|c| c.clearance)
        .fold(f64::INFINITY, f64::min);
    println!(
        "stop at {:.2} m, {:.2} m/s; at rest at {:.2} s, {:.2} m ({:.2} m on, reach {reach:.2} m); then the swing left ({:.2} m at rest) moved it up to {drift:.2} m; end {:.2} m, {:.3} m/s, sway {:.3} m; least clearance {least:.3} m",
        stop.trolley, stop.trolley_speed, rest.t, rest.trolley, rest.trolley - stop.trolley,
        rest.offset, end.trolley, end.trolley_speed, end.offset
    );
    assert!(rest.trolley - stop.trolley <= reach, "{rest:?}");
    assert!(
        end.trolley < 40.5 - 1.0,
        "it went on to the target: {end:?}"
    );
    assert!(least >= 0.5);
    assert!(end.offset.abs() <= 0.05, "{end:?}");
    // The stop began in the move's own swing (1.7 m at 13-27 m of rope while raising): no
    // two stop pulses cancel it, and the ZV stop left 1.55 m at rest, which the feedback
    // damped by moving the trolley 3.3 m, then crept back at 0.1 m/s. The stop is now a
    // move that cancels the swing, never further along than the ZV stop's end: at rest
    // with the load still, and it stays there.
    let furthest = later
        .iter()
        .map(|c| c.trolley)
        .fold(f64::NEG_INFINITY, f64::max);
    println!(
        "furthest {furthest:.2} m; at rest {:.2} s after the stop",
        rest.t - stop.t
    );
    assert!(furthest - stop.trolley <= reach, "furthest {furthest}");
    assert!(rest.offset.abs() <= 0.05, "{rest:?}");
    assert!(drift <= 0.1, "drift {drift}");
    assert!(end.trolley_speed.abs() <= 0.01, "{end:?}");
}

/// The operator pushes the joystick 11.85 s into the move: the path is dropped in that same
/// cycle, the hoist goes back to the PLC, and the trolley follows the joystick.
#[test]
fn the_joystick_takes_a_path_move_over_at_once() {
    const PUSH: f64 = 11.85;
    let (cycles, _) = trace(40.0, |h, t| {
        if (t - PUSH).abs() < 0.005 {
            h.force(Signal::OperatorSpeedReference, Value::Number(0.5));
        }
        if (t - (PUSH + 10.0)).abs() < 0.005 {
            h.force(Signal::OperatorSpeedReference, Value::Number(0.0));
        }
    });
    assert!(contract_kept(&cycles));
    let first = cycles.iter().find(|c| c.t >= PUSH).unwrap();
    assert_eq!(first.event, Some(PathReason::OperatorOverride), "{first:?}");
    assert!(!first.status.has(StatusWord::PATH_ACTIVE) && first.hoist_command == 0.0);
    assert!(
        first.status.has(StatusWord::ACTIVE),
        "the daemon still drives the trolley"
    );
    let before = cycles.iter().rev().find(|c| c.t < PUSH).unwrap();
    assert!(before.status.has(StatusWord::PATH_ACTIVE), "{before:?}");
    // The joystick's 0.5 m/s, 8 s after the push (the PLC ramp takes 2.5 s from 3 m/s...).
    let held = cycles.iter().find(|c| c.t >= PUSH + 9.0).unwrap();
    println!("8 s after the push: {:.3} m/s", held.trolley_speed);
    assert!((held.trolley_speed - 0.5).abs() <= 0.05, "{held:?}");
    let end = cycles.last().unwrap();
    assert!(
        end.trolley_speed.abs() <= 0.02,
        "released: at rest, {end:?}"
    );
    // The PLC stops forwarding the hoist from its next scan.
    let bad = cycles
        .iter()
        .filter(|c| c.t >= PUSH + 0.015)
        .find(|c| c.forwarded || c.reason != Some(PathReason::OperatorOverride));
    assert!(bad.is_none(), "after the push: {bad:?}");
}

/// A cable-length fault 11.85 s into the move: the PLC has both axes at once (ACTIVE clear,
/// the hoist on its own control). Once the daemon is trusted again and the crane at rest,
/// the move is planned anew from where it is, and lands.
#[test]
fn a_fault_mid_move_hands_over_and_the_move_is_planned_again_from_rest() {
    const FAULT: f64 = 11.85;
    let (cycles, h) = trace(90.0, |h, t| {
        if (t - FAULT).abs() < 0.005 {
            h.set_faults(faults::CABLE_NAN);
        }
        if (t - (FAULT + 0.5)).abs() < 0.005 {
            h.set_faults(0);
        }
    });
    assert!(contract_kept(&cycles));
    let during: Vec<&Cycle> = cycles
        .iter()
        .filter(|c| c.t > FAULT + 0.03 && c.t < FAULT + 0.5)
        .collect();
    assert!(during
        .iter()
        .all(|c| !c.status.has(StatusWord::ACTIVE) && !c.forwarded && c.hoist_command == 0.0));
    let plans = h.path_plans().to_vec();
    println!("plans at {plans:?}");
    assert_eq!(plans.len(), 2, "{plans:?}");
    let end = cycles.last().unwrap();
    let least = cycles
        .iter()
        .map(|c| c.clearance)
        .fold(f64::INFINITY, f64::min);
    println!(
        "end at {:.3} m, sway {:.3} m, least clearance {least:.3} m, state {:?}",
        end.trolley, end.offset, end.state
    );
    assert_eq!(end.state, PathState::Done, "{end:?}");
    assert!((end.trolley - 40.5).abs() <= 0.02 && end.offset.abs() <= 0.05);
    // The replanned move keeps the clearance (the PLC's own stop is the PLC's).
    let second = cycles.iter().filter(|c| c.t >= plans[1]);
    assert!(second.clone().all(|c| c.clearance >= 0.5), "{least}");
}

/// The ship-profile system sees something new in the load's way (a bin 2 m higher than it
/// was, or than the load, whichever is higher), 3 m or 15 m ahead of the trolley: the rest of the plan is checked
/// against the new profile at once, both axes stop in a controlled stop at that read (not
/// 0.5 s before the load reaches it, as the cycle's monitor alone would), and the move is
/// planned again from rest on the new profile: it ends on the target, with the load kept
/// 0.5 m above the raised bin where the bin is beyond the stop's reach.
#[test]
fn an_obstacle_that_appears_ahead_stops_the_move_and_it_is_planned_again() {
    for ahead in [3.0, 15.0] {
        let mut raised_at = None;
        let (cycles, h) = trace(80.0, |h, t| {
            if raised_at.is_none() && t >= 14.85 {
                let x = h.snapshot().truth.trolley.position;
                let rope = h.snapshot().truth.cable_length;
                let s = Settings::default();
                let mut bins = h.plc().path().unwrap().bins().to_vec();
                // The bin ahead 2 m higher than it was, or than the load now (the raise to
                // the clear length is still under way), whichever is higher.
                let i = ((x + ahead - s.path.profile_start) / s.path.bin_width) as usize;
                bins[i] = bins[i].min(rope) - 2.0;
                h.publish_profile(&bins);
                raised_at = Some((t, x, i, bins[i]));
            }
        });
        let plans = h.path_plans().len();
        assert!(contract_kept(&cycles));
        let (t0, x0, bin, deepest) = raised_at.unwrap();
        let stop = cycles
            .iter()
            .find(|c| c.t > t0 && c.event == Some(PathReason::MonitorStop))
            .expect("no stop");
        let s = Settings::default();
        let bin_from = s.path.profile_start + bin as f64 * s.path.bin_width;
        let bin_to = bin_from + s.path.bin_width;
        let rest = first_rest(&cycles, stop.t);
        let reach = stop_reach(stop.trolley_speed, 25.0, 0.45, 9.81);
        // The load over the raised bin (its corners, the width and the swing): how far its
        // rope stays above the bin's deepest allowed.
        let half = 0.5 * s.path.load_width;
        let over = cycles.iter().filter(|c| {
            let load = c.trolley + c.offset;
            c.t >= t0 && load + half > bin_from && load - half < bin_to
        });
        let least = over.map(|c| deepest - c.rope).fold(f64::INFINITY, f64::min);
        let end = cycles.last().unwrap();
        println!(
            "{ahead} m ahead: raised bin {bin} ({bin_from:.2} m) at {t0:.2} s with the trolley at {x0:.2} m; stop at {:.2} s, {:.2} m ({:.2} m/s); at rest {:.2} m on (reach {reach:.2} m); {plans} plans; over the bin the rope {least:.2} m above its deepest allowed; end at {:.3} m, sway {:.3} m, state {:?}",
            stop.t,
            stop.trolley,
            stop.trolley_speed,
            rest.trolley - stop.trolley,
            end.trolley,
            end.offset,
            end.state
        );
        assert!(stop.t - t0 <= 0.5, "{ahead}: {}", stop.t - t0);
        assert!(rest.trolley - stop.trolley <= reach, "{ahead}");
        assert!(
            cycles
                .iter()
                .filter(|c| c.t >= stop.t)
                .all(|c| c.hoist_command <= 0.0 || c.t >= rest.t),
            "{ahead}: a lowering in the stop"
        );
        assert_eq!(plans, 2, "{ahead}: planned again from rest");
        assert_eq!(end.state, PathState::Done, "{ahead}: {end:?}");
        assert!(
            (end.trolley - 40.5).abs() <= 0.02 && end.offset.abs() <= 0.05,
            "{ahead}: {end:?}"
        );
        // 3 m ahead is inside the stop's reach (9.4 m at 1.9 m/s): no stop keeps the load
        // off a thing shown there at its height (docs/path.md, "Known gaps"). 15 m ahead
        // the stop ends short of it and the new plan passes over it.
        if ahead > reach {
            assert!(least >= 0.5, "{ahead}: {least}");
        }
    }
}

/// No profile at all (the PLC does not answer the block): path mode is refused after one
/// TTL, nothing moves, and the status says why.
#[test]
fn without_a_profile_path_mode_is_refused_and_nothing_moves() {
    let (cycles, h) = trace(8.0, |h, t| {
        if t < 0.005 {
            h.set_profile_served(false);
        }
    });
    assert!(h.path_plans().is_empty());
    assert!(cycles
        .iter()
        .all(|c| !c.status.has(StatusWord::PATH_ACTIVE) && c.hoist_command == 0.0));
    let refused = cycles
        .iter()
        .find(|c| c.reason == Some(PathReason::ProfileMissing))
        .expect("never refused");
    println!("refused at {:.2} s", refused.t);
    // Requested at 1 s; one TTL later.
    assert!(refused.t <= 1.0 + 1.0 + 0.05, "{}", refused.t);
    let end = cycles.last().unwrap();
    assert!(end.status.has(StatusWord::PATH_REFUSED));
    assert!(cycles
        .iter()
        .all(|c| c.trolley.abs() <= 0.01 && c.hoist_rate.abs() <= 0.01));
}
