//! Input trust beyond one value, in the deterministic harness:
//! the daemon's cycle core against the simulated PLC's register image in virtual time, so
//! what is measured is the TRUE trolley and payload of the simulated plant.
//!
//! - A parked crane (operator demand 0, anti-sway ACTIVE), one corrupted signal at a time:
//!   FAULT (bypass) within 100 ms of the corruption, the signal named, the trolley and the
//!   load left where they are, and ACTIVE again once the signals agree.
//! - Judged over a window: a heartbeat alternating between two values, a load cell NaN
//!   90 % of the time, a control word toggling every read, an infinite target.
//! - No false alarm on good data: realistic moves with hoisting, pick-up and set-down, 2
//!   mrad sensor noise, 60 ms sensor latency, a true drive lag of 0.025-0.2 s.
//!
//! `cargo test --release --test offline input_consistency -- --nocapture` prints the tables.

use super::{counter, parked};
use antisway::control::Mode;
use antisway::daemon::core::CycleReport;
use antisway::daemon::DaemonFault;
use antisway::plc::{Signal, StatusWord, Value};
use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::plc_logic::DriveSource;
use antisway::sim::Scenario;

const ENABLE: u16 = 0b001;
const SHADOW: u16 = 0b010;
const POSITIONING: u16 = 0b100;

fn faults(h: &Harness, reason: &str) -> f64 {
    counter(h, &format!("antisway_faults_total{{reason=\"{reason}\"}}"))
}

fn active(r: &CycleReport) -> bool {
    r.outputs.status_word.has(StatusWord::ACTIVE)
}

/// Runs until ACTIVE and then `settle` seconds more.
fn settle(h: &mut Harness, settle: f64) {
    h.run_until(5.0, active).expect("never ACTIVE");
    h.run(settle);
}

/// How one corrupted signal was handled.
#[derive(Debug)]
struct Outcome {
    /// First faulted cycle after the corruption [s], and its fault.
    fault_after: Option<(f64, DaemonFault)>,
    /// Cycles written ACTIVE on corrupted reads before the FAULT (the confirmation time).
    active_before_fault: usize,
    /// First ACTIVE write after the fault began [s after the corruption].
    active_again: Option<f64>,
    /// Largest |true trolley position - before| [m] and |payload offset| [m] from the
    /// corruption to the end of the run.
    displacement: f64,
    sway: f64,
    /// ACTIVE again at the end (the signals agree again).
    active_at_end: bool,
    /// Bit 13 seen with the fault.
    bit13: bool,
}

/// Parked crane: corrupts with `corrupt(cycle index)` for `corrupt_s`, releases `signal`,
/// then runs `after_s` more.
fn parked_case(
    signal: Signal,
    corrupt_s: f64,
    after_s: f64,
    corrupt: impl Fn(usize) -> Option<Value>,
) -> Outcome {
    let mut h = parked();
    settle(&mut h, 3.0);
    let x0 = h.snapshot().truth.trolley.position;
    let t0 = h.time();
    let (mut fault_after, mut bit13) = (None, false);
    let (mut active_before_fault, mut active_again) = (0, None);
    let (mut displacement, mut sway): (f64, f64) = (0.0, 0.0);
    let n = (corrupt_s / 0.01).round() as usize;
    let m = (after_s / 0.01).round() as usize;
    let mut last = None;
    for k in 0..n + m {
        if k < n {
            match corrupt(k) {
                Some(v) => h.force(signal, v),
                None => h.release(signal),
            }
        } else if k == n {
            h.release(signal);
        }
        let t = h.time();
        let r = h.cycle();
        if let (None, Some(f)) = (fault_after, r.fault) {
            fault_after = Some((t - t0, f));
        }
        if fault_after.is_none() && active(&r) {
            active_before_fault += 1;
        }
        if fault_after.is_some() && active_again.is_none() && active(&r) {
            active_again = Some(t - t0);
        }
        bit13 |= r.outputs.status_word.has(StatusWord::INCONSISTENT);
        let truth = h.snapshot().truth;
        displacement = displacement.max((truth.trolley.position - x0).abs());
        sway = sway.max(truth.lateral_offset.abs());
        last = Some(r);
    }
    Outcome {
        fault_after,
        active_before_fault,
        active_again,
        displacement,
        sway,
        active_at_end: last.is_some_and(|r| active(&r)),
        bit13,
    }
}

/// `x <= bound`, false for NaN.
fn within(x: f64, bound: f64) -> bool {
    x <= bound
}

fn f(v: f64) -> Option<Value> {
    Some(Value::Number(v))
}

/// The parked crane's values (container-cycle crane at rest): position, rope, mass.
fn parked_values() -> (f64, f64, f64) {
    let mut h = parked();
    settle(&mut h, 1.0);
    let r = h.cycle();
    let i = r.inputs.unwrap();
    (i.trolley_position, i.cable_length, i.mass)
}

#[test]
fn a_parked_crane_faults_within_100_ms_on_each_corrupted_signal_and_stays_put() {
    let (x, lo, m) = parked_values();
    type Corrupt = Box<dyn Fn(usize) -> Option<Value>>;
    let cases: Vec<(&str, Signal, Option<Signal>, Corrupt)> = vec![
        (
            "position step +50 m",
            Signal::TrolleyPosition,
            Some(Signal::TrolleyPosition),
            Box::new(move |_| f(x + 50.0)),
        ),
        (
            "position step +2 m",
            Signal::TrolleyPosition,
            Some(Signal::TrolleyPosition),
            Box::new(move |_| f(x + 2.0)),
        ),
        (
            "position alternating +-5 m",
            Signal::TrolleyPosition,
            Some(Signal::TrolleyPosition),
            Box::new(move |k| f(if k % 2 == 0 { x + 5.0 } else { x - 5.0 })),
        ),
        (
            "velocity alternating +-3 m/s",
            Signal::TrolleyVelocity,
            Some(Signal::TrolleyVelocity),
            Box::new(|k| f(if k % 2 == 0 { 3.0 } else { -3.0 })),
        ),
        (
            "velocity stuck at 0 (parked: consistent)",
            Signal::TrolleyVelocity,
            None,
            Box::new(|_| f(0.0)),
        ),
        (
            "rope length step +5 m",
            Signal::CableLength,
            Some(Signal::CableLength),
            Box::new(move |_| f(lo + 5.0)),
        ),
        (
            "mass step +30 t",
            Signal::Mass,
            Some(Signal::Mass),
            Box::new(move |_| f(m + 30_000.0)),
        ),
    ];
    let mut table = String::from(
        "| parked crane, demand 0, ACTIVE: corruption (2 s, then released) | FAULT after [ms] | reason | ACTIVE writes on corrupted reads before it | ACTIVE again after [s] | true trolley displacement [mm] | max payload offset [mm] | ACTIVE at the end |\n|---|---:|---|---:|---:|---:|---:|---|\n",
    );
    let mut problems = Vec::new();
    for (name, signal, expect, corrupt) in cases {
        let o = parked_case(signal, 2.0, 4.0, corrupt);
        table.push_str(&format!(
            "| {name} | {} | {} | {} | {} | {:.1} | {:.1} | {} |\n",
            o.fault_after
                .map_or("-".into(), |(t, _)| format!("{:.0}", t * 1e3)),
            o.fault_after
                .map_or("-".into(), |(_, f)| f.label().to_string()
                    + &f.signal().map_or(String::new(), |s| format!(" ({s})"))),
            o.active_before_fault,
            o.active_again.map_or("-".into(), |t| format!("{t:.2}")),
            o.displacement * 1e3,
            o.sway * 1e3,
            if o.active_at_end { "yes" } else { "no" },
        ));
        match (expect, o.fault_after) {
            (Some(sig), Some((t, fault))) => {
                if fault != DaemonFault::InconsistentInput(sig) {
                    problems.push(format!("{name}: {fault}"));
                }
                if !within(t, 0.1) {
                    problems.push(format!("{name}: FAULT after {t} s"));
                }
                // the confirmation: at most CONFIRM_CYCLES - 1 corrupted reads acted on
                if o.active_before_fault > 2 {
                    problems.push(format!(
                        "{name}: {} ACTIVE writes before the FAULT",
                        o.active_before_fault
                    ));
                }
                if !o.bit13 {
                    problems.push(format!("{name}: no status bit 13"));
                }
            }
            (Some(_), None) => problems.push(format!("{name}: never faulted")),
            (None, Some((_, fault))) => problems.push(format!("{name}: false alarm {fault}")),
            (None, None) => {}
        }
        if !within(o.displacement, 0.10) {
            problems.push(format!("{name}: trolley moved {} m", o.displacement));
        }
        if !within(o.sway, 0.05) {
            problems.push(format!("{name}: payload swung {} m", o.sway));
        }
        if !o.active_at_end {
            problems.push(format!("{name}: not ACTIVE again"));
        }
    }
    println!("{table}");
    assert!(problems.is_empty(), "{}\n{table}", problems.join("\n"));
}

/// A PLC re-homing the trolley encoder at rest: the position steps +50 m and stays there.
/// One fault episode, one count, then a clean recovery on the new position, never motion.
#[test]
fn re_homing_the_encoder_at_rest_is_one_fault_episode_then_a_clean_recovery() {
    let (x, _, _) = parked_values();
    let mut h = parked();
    settle(&mut h, 3.0);
    let x0 = h.snapshot().truth.trolley.position;
    h.force(Signal::TrolleyPosition, Value::Number(x + 50.0));
    let t0 = h.time();
    let (r, t) = h.run_until(0.5, |r| r.fault.is_some()).expect("no FAULT");
    assert_eq!(
        r.fault,
        Some(DaemonFault::InconsistentInput(Signal::TrolleyPosition))
    );
    let (_, back) = h
        .run_until(10.0, active)
        .expect("never ACTIVE again on the re-homed position");
    let mut moved: f64 = 0.0;
    for r in h.run(10.0) {
        assert!(active(&r) && r.fault.is_none(), "{r:?}");
        moved = moved.max((h.snapshot().truth.trolley.position - x0).abs());
    }
    println!(
        "re-homing +50 m at rest: FAULT after {:.0} ms, ACTIVE again after {:.2} s, trolley moved {:.1} mm",
        (t - t0) * 1e3,
        back - t0,
        moved * 1e3
    );
    assert!(t - t0 <= 0.1);
    assert!(back - t0 <= 3.0, "recovered after {} s", back - t0);
    assert!(moved <= 0.01, "moved {moved} m");
    assert_eq!(faults(&h, "inconsistent_input"), 1.0, "one episode");
    assert!(
        counter(
            &h,
            "antisway_invalid_inputs_total{signal=\"trolley_position\"}"
        ) >= 3.0
    );
    assert!(
        counter(
            &h,
            "antisway_inconsistent_inputs_total{signal=\"trolley_position\"}"
        ) >= 3.0
    );
}

#[test]
fn a_heartbeat_alternating_between_two_values_is_frozen() {
    let mut h = parked();
    settle(&mut h, 1.0);
    let t0 = h.time();
    let mut frozen = None;
    for k in 0..200u16 {
        h.force(Signal::PlcHeartbeat, Value::Word(1000 + k % 2));
        let t = h.time();
        let r = h.cycle();
        if r.fault == Some(DaemonFault::HeartbeatFrozen) {
            frozen.get_or_insert(t - t0);
        }
    }
    let t = frozen.expect("an alternating heartbeat passed for alive");
    println!("heartbeat alternating 1000/1001: FAULT plc_heartbeat_frozen after {t:.2} s");
    assert!(t <= 0.5 + 0.03, "{t}");
    h.release(Signal::PlcHeartbeat);
    h.run_until(2.0, active).expect("not ACTIVE again");
}

#[test]
fn a_load_cell_nan_90_percent_of_the_time_faults() {
    let mut h = parked();
    settle(&mut h, 1.0);
    let t0 = h.time();
    let mut fault = None;
    for k in 0..300 {
        if k % 10 == 9 {
            h.release(Signal::Mass);
        } else {
            h.force(Signal::Mass, Value::Number(f64::NAN));
        }
        let t = h.time();
        let r = h.cycle();
        if let (None, Some(f)) = (fault, r.fault) {
            fault = Some((t - t0, f));
        }
    }
    let (t, f) = fault.expect("a load cell NaN 90 % of the time never faulted");
    println!("load cell NaN 9 reads of 10: FAULT {f} after {t:.2} s");
    assert_eq!(f, DaemonFault::InvalidInput(Signal::Mass));
    assert!(t <= 0.6, "{t}");
    h.release(Signal::Mass);
    h.run_until(3.0, active).expect("not ACTIVE again");
}

#[test]
fn a_control_word_toggling_every_read_falls_back_to_bypass_until_steady() {
    let mut h = parked();
    settle(&mut h, 1.0);
    let t0 = h.time();
    let mut fault = None;
    let mut active_late = 0;
    for k in 0..300 {
        h.force(
            Signal::ControlWord,
            Value::Word(if k % 2 == 0 { ENABLE } else { ENABLE | SHADOW }),
        );
        let t = h.time();
        let r = h.cycle();
        if let (None, Some(f)) = (fault, r.fault) {
            fault = Some((t - t0, f));
        }
        if t - t0 > 0.2 && active(&r) {
            active_late += 1;
        }
    }
    let (t, f) = fault.expect("toggling never faulted");
    println!("control word toggling every read: FAULT {f} after {:.0} ms, ACTIVE on {active_late} of the cycles after 200 ms", t * 1e3);
    assert_eq!(f, DaemonFault::ModeFlapping);
    assert!(t <= 0.1, "{t}");
    assert_eq!(active_late, 0);
    assert_eq!(h.snapshot().source, DriveSource::Operator);
    h.release(Signal::ControlWord);
    let t1 = h.time();
    let (_, back) = h.run_until(5.0, active).expect("not ACTIVE again");
    // steady for mode_steady_ms (1 s), then the recovery hysteresis (200 ms)
    assert!(back - t1 >= 1.0 && back - t1 <= 1.5, "{}", back - t1);
    assert_eq!(faults(&h, "mode_flapping"), 1.0);
}

#[test]
fn an_infinite_target_is_refused_with_bit_10_and_counted_once() {
    let mut h = parked();
    settle(&mut h, 1.0);
    h.force(Signal::ControlWord, Value::Word(ENABLE | POSITIONING));
    h.run(0.5);
    for inf in [f64::INFINITY, f64::NEG_INFINITY] {
        h.force(Signal::TargetPosition, Value::Number(inf));
        h.run(0.02);
        for r in h.run(0.3) {
            assert!(
                r.outputs.status_word.has(StatusWord::TARGET_REFUSED),
                "{r:?}"
            );
            assert_eq!(r.fault, None);
            assert_eq!(r.inputs.unwrap().target_position, None);
        }
    }
    h.force(Signal::TargetPosition, Value::Number(f64::NAN));
    h.run(0.02);
    let r = h.cycle();
    assert!(
        !r.outputs.status_word.has(StatusWord::TARGET_REFUSED),
        "NaN = no target"
    );
    // A target beyond the travel limits (controller.positioning.travel_max) is refused by
    // the controller and counted too.
    h.force(Signal::TargetPosition, Value::Number(1.0e3 - 1.0));
    h.run(0.5);
    let non_finite = counter(&h, "antisway_target_refusals_total{reason=\"non_finite\"}");
    let outside = counter(
        &h,
        "antisway_target_refusals_total{reason=\"outside_travel\"}",
    );
    println!("target refusals: non_finite {non_finite}, outside_travel {outside}");
    assert_eq!(non_finite, 2.0, "+inf then -inf: two refusals");
    assert_eq!(outside, 1.0);
}

/// A daemon run on good data: the scenario with the daemon requested `control_word`, for
/// `seconds`; the faults seen (any reason) and the cycles ACTIVE.
fn good_run(scenario: &Scenario, seconds: f64) -> (Vec<(f64, DaemonFault)>, usize, usize) {
    let mut s = Settings::default();
    s.sim.control_word = ENABLE;
    let scenario = antisway::sim::simulated_plc::apply_overrides(scenario.clone(), &s.sim);
    let mut h = Harness::with_scenario(&s, &scenario).unwrap();
    let mut seen = Vec::new();
    let (mut n, mut on) = (0, 0);
    while h.time() < seconds {
        let t = h.time();
        let r = h.cycle();
        if let Some(f) = r.fault {
            if seen.last().is_none_or(|(_, g)| *g != f) {
                seen.push((t, f));
            }
        }
        n += 1;
        on += usize::from(r.mode == Mode::Active);
    }
    (seen, on, n)
}

fn scenario(name: &str) -> Scenario {
    let path = format!(
        "{}/config/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap();
    Scenario::from_toml_str(&text, &path).unwrap()
}

#[test]
fn no_false_alarm_on_good_data_with_noise_latency_drive_lag_hoisting_and_pick_ups() {
    let mut rows = String::from(
        "| scenario (daemon ACTIVE requested) | variant | crane time [s] | faults | cycles ACTIVE |\n|---|---|---:|---|---:|\n",
    );
    let mut problems = Vec::new();
    let grid = [
        "grid_20t_15m",
        "grid_20t_25m",
        "grid_20t_35m",
        "grid_50t_15m",
        "grid_50t_25m",
        "grid_50t_35m",
        "grid_80t_15m",
        "grid_80t_25m",
        "grid_80t_35m",
    ];
    let hard = [
        "hoist_while_travelling",
        "raise_while_travelling",
        "lower_65t_18_30m_55m",
        "short_rope_80t_12m",
        "load_cell_error_80t",
        "sensorless",
        "gust",
    ];
    let mut runs: Vec<(String, String, Scenario, f64)> = Vec::new();
    for name in grid {
        for positioning in [false, true] {
            let mut s = scenario(name);
            s.operator.positioning = positioning;
            let mode = if positioning {
                "positioning"
            } else {
                "joystick"
            };
            runs.push((name.into(), mode.into(), s, 45.0));
        }
    }
    for name in ["grid_50t_25m"].iter().chain(hard.iter()) {
        for positioning in [false, true] {
            for (lag, label) in [
                (0.025, "lag 0.025 s"),
                (0.05, "lag 0.05 s"),
                (0.2, "lag 0.2 s"),
            ] {
                let mut s = scenario(name);
                s.operator.positioning = positioning;
                s.trolley.lag = lag;
                if s.sensor.present {
                    s.sensor.noise = 0.002;
                    s.sensor.latency = 0.06;
                }
                let mode = if positioning {
                    "positioning"
                } else {
                    "joystick"
                };
                runs.push((
                    (*name).into(),
                    format!("{mode}, 2 mrad, 60 ms, {label}"),
                    s,
                    60.0,
                ));
            }
        }
    }
    // The container cycle (pick-up 30 t, hoisting 30 -> 15 m at 1.5 m/s, travel while
    // lowering, set-down), two full cycles, with the stressed sensor and both drive lags.
    for (lag, label) in [(0.025, "lag 0.025 s"), (0.2, "lag 0.2 s")] {
        let mut s = scenario("container_cycle");
        s.trolley.lag = lag;
        s.sensor.noise = 0.002;
        s.sensor.latency = 0.06;
        runs.push((
            "container_cycle".into(),
            format!("2 mrad, 60 ms, {label}"),
            s,
            200.0,
        ));
    }
    let mut total_faults = 0;
    for (name, variant, s, seconds) in runs {
        let (seen, on, n) = good_run(&s, seconds);
        let inconsistent: Vec<_> = seen
            .iter()
            .filter(|(_, f)| {
                matches!(
                    f,
                    DaemonFault::InconsistentInput(_) | DaemonFault::ModeFlapping
                )
            })
            .collect();
        total_faults += seen.len();
        rows.push_str(&format!(
            "| {name} | {variant} | {seconds:.0} | {} | {on} of {n} |\n",
            if seen.is_empty() {
                "0".to_string()
            } else {
                seen.iter()
                    .map(|(t, f)| format!("{f} at {t:.2} s"))
                    .collect::<Vec<_>>()
                    .join("; ")
            }
        ));
        if !inconsistent.is_empty() {
            problems.push(format!("{name} ({variant}): {inconsistent:?}"));
        }
        if !seen.is_empty() {
            problems.push(format!("{name} ({variant}): faults {seen:?}"));
        }
    }
    println!("{rows}\n{total_faults} faults in all");
    assert!(problems.is_empty(), "{}\n{rows}", problems.join("\n"));
}
