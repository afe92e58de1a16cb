//! The productive anti-sway matrix of the two-degree-of-freedom design (docs/control.md, docs/tuning.md), run on the
//! `default` variant (exactly `ControllerSettings::default()`, the daemon's controller)
//! through the library, on the nonlinear plant of the shipped scenario files.
//!
//! The tender goal, for every case with the sway sensor:
//! - residual sway (max |x - u| from 5 s to 30 s after the trolley stops) <= 50 mm, and
//! - transfer (start of the move to the stop) <= the operator's own move time (the rigid-body
//!   minimum) + 0.5 T, T the sway period at the stop (`Score::transfer_bound`).
//!
//! Sensorless, the residual bound is 100 mm (the same transfer bound). On top, for every
//! case: a joystick move ends within 50 mm of where the operator's own motion ends; a target
//! move ends within 20 mm of the target and never runs more than 50 mm past it in the
//! direction of travel (a trolley that overshoots and comes back still swung the load into
//! the next lane).
//!
//! Each test prints its whole table on stderr (`cargo test --test offline productive_matrix -- --nocapture`)
//! and fails listing every case that misses a bound, so one run shows all the numbers.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use antisway::sim::closed_loop::Run;
use antisway::sim::variant::{run_variant, Variant};
use antisway::sim::{Scenario, ScenarioOverrides, TravelMode};

/// Residual band of the goal with a sway sensor [m].
const BAND: f64 = 0.05;
/// Residual band without a sway sensor [m].
const BAND_SENSORLESS: f64 = 0.10;
/// Joystick: largest |end position - operator's own end position| [m].
const JOYSTICK_END: f64 = 0.05;
/// Target mode: largest |end position - target| [m].
const TARGET_END: f64 = 0.02;
/// Target mode: largest run past the target in the direction of travel [m].
const TARGET_OVERSHOOT: f64 = 0.05;
/// Load-cell gain errors of the matrix [%].
const LOAD_CELL: [f64; 3] = [0.0, 20.0, -20.0];

fn scenario_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios")
}

fn load(name: &str) -> Scenario {
    Scenario::from_file(&scenario_dir().join(format!("{name}.toml"))).unwrap()
}

fn grid() -> Vec<String> {
    let mut v = Vec::new();
    for m in [20, 50, 80] {
        for l in [15, 25, 35] {
            v.push(format!("grid_{m}t_{l}m"));
        }
    }
    v
}

/// Every file x load-cell error x mode x sensor/sensorless, named by its overrides.
fn cases(files: &[String]) -> Vec<Scenario> {
    let mut out = Vec::new();
    for f in files {
        let base = load(f);
        for lc in LOAD_CELL {
            for mode in [TravelMode::Joystick, TravelMode::Target] {
                for sensorless in [false, true] {
                    let o = ScenarioOverrides {
                        load_cell_error_percent: Some(lc),
                        mode: Some(mode),
                        sensorless,
                        ..ScenarioOverrides::default()
                    };
                    out.push(o.apply(&base).unwrap());
                }
            }
        }
    }
    out
}

/// `x <= bound`, false for NaN: a metric that is not a number misses every bound.
fn within(x: f64, bound: f64) -> bool {
    x <= bound
}

/// One case's numbers and the bounds it missed.
struct Outcome {
    name: String,
    residual: f64,
    transfer: f64,
    bound: f64,
    /// Joystick: end - operator's own end; target: end - target [m].
    end_error: f64,
    /// Target mode only [m].
    overshoot: Option<f64>,
    failed: Vec<String>,
}

fn judge(s: &Scenario, r: &Run) -> Outcome {
    let m = &r.score;
    let mut failed = Vec::new();
    if !m.window_complete {
        failed.push("residual window cut by the run end".to_string());
    }
    if !m.moved {
        failed.push("the trolley never moved".to_string());
    }
    let band = if s.sensor.present {
        BAND
    } else {
        BAND_SENSORLESS
    };
    // `!within(x, bound)` throughout: a NaN metric fails.
    if !within(m.residual_sway, band) {
        failed.push(format!(
            "residual {:.0} > {:.0} mm",
            m.residual_sway * 1e3,
            band * 1e3
        ));
    }
    let bound = m.transfer_bound();
    if !within(m.transfer_time, bound) {
        failed.push(format!("transfer {:.2} > {bound:.2} s", m.transfer_time));
    }
    let (end_error, overshoot) = if s.operator.positioning {
        match r.target {
            Some(t) => {
                if !within(t.end_error.abs(), TARGET_END) {
                    failed.push(format!("{:.0} mm from the target", t.end_error * 1e3));
                }
                if !within(t.overshoot, TARGET_OVERSHOOT) {
                    failed.push(format!("overshoot {:.0} mm", t.overshoot * 1e3));
                }
                (t.end_error, Some(t.overshoot))
            }
            None => {
                failed.push("no target recorded".to_string());
                (f64::NAN, None)
            }
        }
    } else {
        if !within(m.final_position_error.abs(), JOYSTICK_END) {
            failed.push(format!(
                "ends {:.0} mm from the operator's end",
                m.final_position_error * 1e3
            ));
        }
        (m.final_position_error, None)
    };
    Outcome {
        name: s.name.clone(),
        residual: m.residual_sway,
        transfer: m.transfer_time,
        bound,
        end_error,
        overshoot,
        failed,
    }
}

/// Runs `default` on every case (in parallel), prints the table, fails on any miss.
fn check(title: &str, cases: &[Scenario]) {
    let started = Instant::now();
    let outcomes: Vec<Outcome> = cases
        .par_iter()
        .map(|s| judge(s, &run_variant(s, Variant::Default).unwrap()))
        .collect();
    let mut table = format!(
        "{title}: {} cases, default variant\n{:<44} {:>9} {:>9} {:>9} {:>8} {:>9} {:>10}  verdict\n",
        outcomes.len(),
        "case",
        "resid[mm]",
        "trans[s]",
        "bound[s]",
        "marg[s]",
        "end[mm]",
        "oversh[mm]"
    );
    for o in &outcomes {
        table += &format!(
            "{:<44} {:>9.1} {:>9.2} {:>9.2} {:>+8.2} {:>+9.1} {:>10}  {}\n",
            o.name,
            o.residual * 1e3,
            o.transfer,
            o.bound,
            o.bound - o.transfer,
            o.end_error * 1e3,
            o.overshoot
                .map_or_else(|| "-".to_string(), |v| format!("{:.1}", v * 1e3)),
            if o.failed.is_empty() {
                "ok".to_string()
            } else {
                format!("FAIL: {}", o.failed.join("; "))
            }
        );
    }
    // Cases that miss the goal today (docs/tuning.md lists them with the numbers): they
    // are held to the safety ceilings of `gap_violations` instead, so that they cannot
    // get worse unnoticed.
    let gaps: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| !o.failed.is_empty() && is_known_gap(&o.name))
        .collect();
    for o in &gaps {
        table += &format!("known gap: {}: {}\n", o.name, o.failed.join("; "));
    }
    let mut ceiling: Vec<String> = gaps
        .iter()
        .filter_map(|o| gap_violations(o).map(|v| format!("  {}: {v}", o.name)))
        .collect();
    // A known gap that meets every bound now is closed: it must leave the list.
    ceiling.extend(
        outcomes
            .iter()
            .filter(|o| o.failed.is_empty() && is_known_gap(&o.name))
            .map(|o| {
                format!(
                    "  {}: meets every bound now: take it off KNOWN_GAPS",
                    o.name
                )
            }),
    );
    assert!(
        ceiling.is_empty(),
        "{title}: known gaps beyond their ceilings:\n{}",
        ceiling.join("\n")
    );
    let failures: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| !o.failed.is_empty() && !is_known_gap(&o.name))
        .collect();
    let met = outcomes.iter().filter(|o| o.failed.is_empty()).count();
    table += &format!(
        "{title}: {met} of {} cases meet every bound, {} known gaps ({:.1} s)\n",
        outcomes.len(),
        gaps.len(),
        started.elapsed().as_secs_f64()
    );
    eprintln!("{table}");
    assert!(
        failures.is_empty(),
        "{title}: {} of {} cases miss a bound:\n{}",
        failures.len(),
        outcomes.len(),
        failures
            .iter()
            .map(|o| format!("  {}: {}", o.name, o.failed.join("; ")))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

/// The cases the shipped default does not bring within the goal yet (measured, see
/// docs/tuning.md): the cases of [`KNOWN_GAPS`]. (Target mode sensorless with the load cell
/// 20 % off met the goal nowhere before the planner's frequency-robust move: 100-169 mm; it
/// now does on the grid, the short rope and the 65 t lowering.)
fn is_known_gap(name: &str) -> bool {
    KNOWN_GAPS.contains(&name)
}

/// In target mode, sensorless, with the load cell 20 % light, raising 35 -> 15 m leaves
/// 147 mm: the hoist starts 2 s after the PLC announces it, and the replan made then has
/// no frequency-robust stop within its price at 15 m (the robust stop it finds ends 2.8 s
/// after the plain one, the goal allows 1.6 s more), so the plain one carries the 1 %
/// frequency error. (Lowering, the robust three-pulse stop is worth its time at 35 m:
/// 137 -> 46 mm. The four joystick hoisting cases with the load cell 20 % light met the
/// goal nowhere before the excitation-weighted shaper impulses and the predicted-residual
/// feedback: raising stopped at 31.5 s against 23.1 s, lowering left 52 mm, sensorless
/// 115-121 mm; now 26-33 mm, sensorless 87-90 mm, within the bound.)
const KNOWN_GAPS: [&str; 1] = ["raise_while_travelling_lc-20_target_sensorless"];

/// The ceilings a known gap must still respect, a little above the worst measured (see
/// docs/tuning.md): no known gap may leave more than 60 mm of sway (sensor) or 160 mm
/// (sensorless; measured 147 mm), end more than 50 mm from where it should (the goal: every
/// known gap meets it), overshoot the target by more than 50 mm (the goal; 4 mm), run over
/// the transfer bound (the remaining gap is 1.6 s within it), cut its residual window short
/// or never move. Every comparison fails on NaN.
fn gap_violations(o: &Outcome) -> Option<String> {
    let limit = if o.name.contains("sensorless") {
        0.16
    } else {
        0.06
    };
    let mut v: Vec<String> = o
        .failed
        .iter()
        .filter(|f| f.contains("window cut") || f.contains("never moved"))
        .cloned()
        .collect();
    if !within(o.residual, limit) {
        v.push(format!("residual {:.0} mm", o.residual * 1e3));
    }
    if !within(o.end_error.abs(), 0.05) {
        v.push(format!("end {:.0} mm", o.end_error * 1e3));
    }
    if o.overshoot.is_some_and(|x| !within(x, 0.05)) {
        v.push(format!(
            "overshoot {:.0} mm",
            o.overshoot.unwrap_or(f64::NAN) * 1e3
        ));
    }
    if !within(o.transfer, o.bound) {
        v.push(format!(
            "transfer {:.2} s over the bound",
            o.transfer - o.bound
        ));
    }
    (!v.is_empty()).then(|| v.join(", "))
}

/// The 9 grid points (20/50/80 t x 15/25/35 m, 40 m at 3 m/s and 0.5 m/s^2) x load cell
/// 0/+20/-20 % x joystick/target x sensor/sensorless: 108 cases.
#[test]
fn grid_matrix_meets_the_goal() {
    check("grid", &cases(&grid()));
}

/// Hoisting during the move (lowering 15 -> 35 m, raising 35 -> 15 m, 65 t lowered
/// 18 -> 30 m over 55 m) and the short heavy pendulum (80 t at 12 m over 30 m), each x load
/// cell 0/+20/-20 % x joystick/target x sensor/sensorless: 48 cases.
#[test]
fn hoisting_and_short_rope_meet_the_goal() {
    let files = [
        "hoist_while_travelling",
        "raise_while_travelling",
        "lower_65t_18_30m_55m",
        "short_rope_80t_12m",
    ]
    .map(String::from);
    check("hoist/short rope", &cases(&files));
}

/// A gust with the trolley at rest (50 t, 25 m, 8 kN half-sine for 3 s): nothing for a
/// feedforward to shape, so this is the feedback's own work.
///
/// Measured as the residual of the score: with no trolley move the reference time is the
/// end of the gust for every variant, so the residual is max |x - u| from 5 s to 30 s
/// after the gust ends, the same window for `default` and `none`. The cut is
/// 1 - residual(default) / residual(none) and must be at least 80 %.
#[test]
fn gust_at_rest_is_cut_by_80_percent() {
    let s = load("gust");
    let runs: Vec<Run> = [Variant::None, Variant::Default]
        .par_iter()
        .map(|&v| run_variant(&s, v).unwrap())
        .collect();
    let (none, default) = (&runs[0].score, &runs[1].score);
    assert!(none.window_complete && default.window_complete);
    let cut = 1.0 - default.residual_sway / none.residual_sway;
    eprintln!(
        "gust at rest: residual (5..30 s after the gust) none {:.0} mm, default {:.0} mm, cut {:.0} %; default ends {:+.1} mm from where it started",
        none.residual_sway * 1e3,
        default.residual_sway * 1e3,
        cut * 100.0,
        default.final_position_error * 1e3
    );
    assert!(none.residual_sway > 0.2, "{}", none.residual_sway);
    assert!(
        cut >= 0.8,
        "default cuts the gust's residual sway by {:.0} % ({:.0} mm vs {:.0} mm), want >= 80 %",
        cut * 100.0,
        default.residual_sway * 1e3,
        none.residual_sway * 1e3
    );
}
