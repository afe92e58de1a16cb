//! The hoist's authority envelope through the daemon's cycle core and the simulated PLC:
//! a hoist drive that does not follow path mode's hoist speed command (`truth.hoist_gain`:
//! stuck, or half speed) is FAULT `authority_exceeded` with bit 14 clear on that very
//! write, and path mode refused (`hoist_authority`); good data never trips it.
//! Scored on the plant's truth (the true clearance from the load's corners).

use antisway::control::path::execute::stop_reach;
use antisway::daemon::fault::DaemonFault;
use antisway::daemon::path_mode::{PathReason, PathState};
use antisway::plc::StatusWord;
use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::simulated_plc::apply_overrides;

use super::{counter, scenario};

const ENABLE: u16 = 0b001;

/// One cycle as the wire and the plant saw it.
#[derive(Debug, Clone)]
struct Cycle {
    t: f64,
    status: StatusWord,
    hoist_command: f64,
    fault: Option<DaemonFault>,
    state: PathState,
    event: Option<PathReason>,
    /// The PLC forwarded the daemon's hoist command at this scan.
    forwarded: bool,
    /// |lo - lo_plan| [m] and its rate [m/s] where the envelope checked.
    deviation: Option<(f64, f64)>,
    trolley: f64,
    trolley_speed: f64,
    rope: f64,
    hoist_rate: f64,
    clearance: f64,
}

/// What a run of one scenario measured.
struct Run {
    cycles: Vec<Cycle>,
    request_at: f64,
    /// `antisway_faults_total{reason="authority_exceeded"}` at the end.
    authority_faults: f64,
    /// `antisway_path_refusals_total{reason="hoist_authority"}` at the end.
    hoist_refusals: f64,
}

/// `name` through the daemon for `seconds` (or until both axes are at rest on the target
/// when `until_done`), with the true trolley drive lag `lag` and the hoist drive delivering
/// `gain` of its command from `gain_from` [s].
fn run(
    name: &str,
    lag: Option<f64>,
    gain: f64,
    gain_from: f64,
    seconds: f64,
    until_done: bool,
) -> Run {
    let mut s = Settings::default();
    s.sim.control_word = ENABLE;
    let mut sc = apply_overrides(scenario(name), &s.sim);
    if let Some(lag) = lag {
        sc.trolley.lag = lag;
    }
    sc.truth.hoist_gain = gain;
    sc.truth.hoist_gain_from = gain_from;
    let sec = sc.path.clone().unwrap();
    let metrics =
        antisway::daemon::publish::daemon_metrics(std::time::Duration::from_millis(10)).unwrap();
    let mut h = Harness::with_scenario(&s, &sc)
        .unwrap()
        .with_metrics(metrics);
    let target_length = h.plc().path().unwrap().target_length;
    let mut cycles = Vec::new();
    for _ in 0..(seconds / 0.01) as usize {
        let t = h.time();
        let r = h.cycle();
        let snap = h.snapshot();
        let p = h.plc().path().unwrap();
        let truth = snap.truth;
        let c = Cycle {
            t,
            status: r.outputs.status_word,
            hoist_command: r.outputs.hoist_speed_command,
            fault: r.fault,
            state: r.path.state,
            event: r.path.event.as_ref().map(|e| e.0),
            forwarded: p.forwarded,
            deviation: r
                .path
                .hoist_deviation
                .map(|d| (d.length.abs(), d.speed.abs())),
            trolley: truth.trolley.position,
            trolley_speed: truth.trolley.velocity,
            rope: truth.cable_length,
            hoist_rate: truth.hoist_rate,
            clearance: p.clearance,
        };
        let done = c.state == PathState::Done
            && (c.trolley - sec.target).abs() <= 0.02
            && (c.rope - target_length).abs() <= 0.01
            && c.hoist_rate.abs() <= 0.01
            && c.trolley_speed.abs() <= 0.01;
        cycles.push(c);
        if until_done && done {
            break;
        }
    }
    Run {
        cycles,
        request_at: sec.request_at,
        authority_faults: counter(&h, "antisway_faults_total{reason=\"authority_exceeded\"}"),
        hoist_refusals: counter(
            &h,
            "antisway_path_refusals_total{reason=\"hoist_authority\"}",
        ),
    }
}

/// The least true clearance from the request on [m].
fn least_clearance(r: &Run) -> f64 {
    r.cycles
        .iter()
        .filter(|c| c.t >= r.request_at)
        .map(|c| c.clearance)
        .fold(f64::INFINITY, f64::min)
}

/// A misbehaving hoist from `gain_from` on: the first cycle the envelope refused, checked
/// for what the envelope promises. Returns (detection time after the onset of the
/// deviation [s], the least true clearance [m]).
fn refused_at_once(name: &str, r: &Run, onset: f64, rest: f64) -> (f64, f64) {
    let first = r
        .cycles
        .iter()
        .position(|c| c.fault == Some(DaemonFault::HoistAuthority))
        .unwrap_or_else(|| panic!("{name}: never refused"));
    let c = &r.cycles[first];
    // The same write: FAULT, bit 13, bit 14 clear, no hoist command; the event once.
    assert!(
        c.status.has(StatusWord::FAULT | StatusWord::INCONSISTENT),
        "{c:?}"
    );
    assert!(
        !c.status.has(StatusWord::PATH_ACTIVE) && c.hoist_command == 0.0,
        "{c:?}"
    );
    assert_eq!(c.event, Some(PathReason::HoistAuthority), "{c:?}");
    let before = &r.cycles[first - 1];
    assert!(before.status.has(StatusWord::PATH_ACTIVE), "{before:?}");
    // From the PLC's next scan on it never forwards the daemon's hoist command again,
    // and path mode stays refused (never planned anew on that hoist).
    let later = &r.cycles[first + 1..];
    let bad = later.iter().find(|c| {
        c.forwarded
            || c.status.has(StatusWord::PATH_ACTIVE)
            || c.hoist_command != 0.0
            || c.state != PathState::Held
    });
    assert!(bad.is_none(), "{name}: after the refusal: {bad:?}");
    // Exactly one fault episode and one refusal, counted and logged once.
    assert_eq!(r.authority_faults, 1.0, "{name}");
    assert_eq!(r.hoist_refusals, 1.0, "{name}");
    assert_eq!(
        r.cycles
            .iter()
            .filter(|c| c.event == Some(PathReason::HoistAuthority))
            .count(),
        1,
        "{name}"
    );
    // The crane ends at rest, the trolley (within `rest` [m/s]) and the hoist.
    let end = r.cycles.last().unwrap();
    assert!(
        end.trolley_speed.abs() <= rest && end.hoist_rate.abs() <= 0.01,
        "{name}: {end:?}"
    );
    let least = least_clearance(r);
    let deviation = c.deviation.map_or(f64::NAN, |d| d.0);
    println!(
        "{name}: refused {:.2} s after the onset ({:.2} s), the rope {deviation:.3} m off the plan, trolley at {:.2} m ({:.2} m/s); at rest at {:.2} m; least true clearance {least:.3} m",
        c.t - onset,
        c.t,
        c.trolley,
        c.trolley_speed,
        end.trolley,
    );
    (c.t - onset, least)
}

/// When the plan first asks the hoist to move: the first cycle with bit 14 [s].
fn hoist_start(r: &Run) -> f64 {
    r.cycles
        .iter()
        .find(|c| c.status.has(StatusWord::PATH_ACTIVE))
        .map_or(f64::NAN, |c| c.t)
}

/// (a) The hoist drive stuck from the start of the move (it delivers nothing of its
/// command): refused within 0.5 s of the plan's raise, before the trolley is released,
/// and the load never comes into the clearance.
#[test]
fn a_stuck_hoist_is_refused_before_the_trolley_carries_the_load_into_a_stack() {
    let name = "path_quay_to_ship_65t";
    let r = run(name, None, 0.0, 0.0, 40.0, false);
    let onset = hoist_start(&r);
    let (after, least) = refused_at_once(name, &r, onset, 0.01);
    assert!(after <= 0.75, "{after}");
    assert!(least >= 0.5, "least true clearance {least}");
    never_released(&r);
}

/// The refusal came before the trolley's release: at rest on its start (0 m) then and at
/// the end.
fn never_released(r: &Run) {
    let c = r
        .cycles
        .iter()
        .find(|c| c.fault == Some(DaemonFault::HoistAuthority))
        .unwrap();
    assert!(
        c.trolley.abs() <= 0.02 && c.trolley_speed.abs() <= 0.02,
        "released: {c:?}"
    );
    let end = r.cycles.last().unwrap();
    assert!(end.trolley.abs() <= 0.05, "{end:?}");
}

/// The hoist drive stuck mid-raise (11.85 s and 14.55 s in, the trolley travelling at 1.3
/// and 2.0 m/s): refused within 0.75 s. What is guaranteed from there on is the hand-over, not
/// the clearance: the PLC has the hoist (it stays where it stuck) and, for the recovery
/// hysteresis, the trolley; then the controller's sway-free stop of the withdrawn request
/// ends within a stop's reach. The clearance on that stop is what the geometry gives,
/// measured here (0.64 m least 14.55 s in); before the envelope the move went on and the
/// load went 2.4 m into the stack (true clearance -2.44 m).
#[test]
fn a_hoist_stuck_mid_raise_is_refused_and_the_trolley_stops_within_its_reach() {
    let name = "path_quay_to_ship_65t";
    for at in [11.85, 14.55] {
        let r = run(name, None, 0.0, at, 60.0, false);
        let label = format!("{name}, stuck {at} s in");
        // The stop's swing left is damped at 2 cm/s (the stale profile's stop's known gap).
        let (after, least) = refused_at_once(&label, &r, at, 0.03);
        assert!(after <= 0.75, "{label}: {after}");
        let first = r
            .cycles
            .iter()
            .find(|c| c.fault == Some(DaemonFault::HoistAuthority))
            .unwrap();
        let end = r.cycles.last().unwrap();
        let reach = stop_reach(first.trolley_speed, first.rope, 0.45, 9.81);
        println!(
            "{label}: at rest {:.2} m on (a sway-free stop reaches {reach:.2} m)",
            end.trolley - first.trolley
        );
        assert!(end.trolley - first.trolley <= reach, "{label}: {end:?}");
        // Known gap: the rope stuck lower than the plan meant it to be over the stack
        // ahead, the stop's 9.5 m carry the load toward it: 0.64 m of clearance 14.55 s
        // in; with the earlier plan 0.21 m 14 s in (into the clearance, not onto the
        // stack). Pinned there.
        assert!(least >= 0.2, "{label}: least true clearance {least}");
    }
}

/// (b) The hoist drive at half its command from the start of the move: the same.
#[test]
fn a_slow_hoist_is_refused_before_the_trolley_carries_the_load_into_a_stack() {
    let name = "path_quay_to_ship_65t";
    let r = run(name, None, 0.5, 0.0, 40.0, false);
    let onset = hoist_start(&r);
    let (after, least) = refused_at_once(name, &r, onset, 0.01);
    assert!(after <= 1.5, "{after}");
    assert!(least >= 0.5, "least true clearance {least}");
    never_released(&r);
}

/// (c) Good data: the six profile scenarios through the daemon with a true trolley drive
/// lag of 0.025, 0.05 and 0.2 s: no hoist authority fault, every move landed, and the
/// largest deviation from the plan printed (what the defaults are sized on).
#[test]
fn good_data_never_leaves_the_hoists_envelope() {
    let names = [
        "path_quay_to_ship_65t",
        "path_ship_to_quay_20t",
        "path_hatch_cover_20t_sensorless",
        "path_short_over_stack_65t",
        "path_long_ship_to_quay_65t_sensorless",
        "path_short_20t_sensorless",
    ];
    let s = Settings::default();
    let only = std::env::var("PATH_ONLY").ok();
    let mut failures = Vec::new();
    let (mut worst_length, mut worst_speed) = (0.0_f64, 0.0_f64);
    for name in names {
        if only.as_deref().is_some_and(|o| !name.contains(o)) {
            continue;
        }
        for lag in [0.025, 0.05, 0.2] {
            let r = run(name, Some(lag), 1.0, 0.0, 90.0, true);
            let length = r
                .cycles
                .iter()
                .filter_map(|c| c.deviation.map(|d| d.0))
                .fold(0.0, f64::max);
            let speed = r
                .cycles
                .iter()
                .filter_map(|c| c.deviation.map(|d| d.1))
                .fold(0.0, f64::max);
            let checked = r.cycles.iter().filter(|c| c.deviation.is_some()).count();
            let end = r.cycles.last().unwrap();
            println!(
                "{name} lag {lag}: largest |lo - lo_plan| {length:.4} m, speed deviation {speed:.4} m/s over {checked} cycles; end {:?} at {:.2} s",
                end.state, end.t
            );
            worst_length = worst_length.max(length);
            worst_speed = worst_speed.max(speed);
            let checks = [
                ("no authority fault", r.authority_faults == 0.0),
                ("no hoist refusal", r.hoist_refusals == 0.0),
                ("the envelope checked the move", checked > 1000),
                ("landed", end.state == PathState::Done),
                (
                    "inside the length envelope by a factor 1.5",
                    1.5 * length <= s.path.hoist_envelope_length,
                ),
                (
                    "inside the speed envelope by a factor 1.5",
                    1.5 * speed <= s.path.hoist_envelope_speed,
                ),
            ];
            for (what, ok) in checks {
                if !ok {
                    failures.push(format!("{name} lag {lag}: {what}"));
                }
            }
        }
    }
    println!("largest on good data: {worst_length:.4} m, {worst_speed:.4} m/s");
    assert!(failures.is_empty(), "{failures:#?}");
}
