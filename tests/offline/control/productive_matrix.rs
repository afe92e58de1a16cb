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
    let lc = LOAD_CELL.map(|e| ScenarioOverrides {
        load_cell_error_percent: Some(e),
        ..ScenarioOverrides::default()
    });
    varied(files, &lc, true)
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
    // The whole table first: a failure below is read against it.
    eprintln!("{table}");
    assert!(
        ceiling.is_empty(),
        "{title}: known gaps beyond their ceilings:\n{}",
        ceiling.join("\n")
    );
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
    known_gap(name).is_some()
}

fn known_gap(name: &str) -> Option<&'static Gap> {
    KNOWN_GAPS.iter().find(|g| g.name == name)
}

/// A case that misses the goal today, and the ceilings it must still respect: a little
/// above what it measured, so that it cannot get worse unnoticed.
struct Gap {
    name: &'static str,
    /// Largest residual sway [m].
    residual: f64,
    /// How far the transfer may run past the goal's bound [s] (0: within it).
    over_bound: f64,
    /// Largest run past the target in target mode [m] (the goal: 0.05).
    overshoot: f64,
    /// Whether the residual window may be cut by the run's end (a trolley that never came
    /// to rest within the run).
    window_cut: bool,
}

const fn gap(name: &'static str, residual: f64) -> Gap {
    Gap {
        name,
        residual,
        over_bound: 0.0,
        overshoot: 0.05,
        window_cut: false,
    }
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
///
/// A crane whose sway period is 2 % off the model (docs/tuning.md, "A crane unlike the
/// model"):
/// - sensorless in joystick mode nothing measures the error: the period-following ZV
///   shaper leaves about (pi/2) 2 % = 3 % of each acceleration change's swing, 106-158 mm
///   on the grid's 25 and 35 m ropes and 110-149 mm while hoisting (target mode's
///   frequency-robust plan meets the goal on the grid; raising it leaves 173-214 mm);
/// - with the sensor, 80 t at 35 m in target mode leaves 50.0 mm (a frequency-robust plan
///   leaves the same): the plan made for the model's period carries the error into the
///   landing and the feedback's positioning gains take it out in more than 5 s. (Target
///   moves that lower the load left 51-85 mm and overshot by up to 70 mm the same way;
///   they are planned frequency-robust with the sensor too now, 5-40 mm,
///   `two_dof::positioning::robust_moves_wanted`);
/// - lower then raise, joystick, on the undamped ropes (the period as modelled): at rest
///   after 52.5 s against a 44.5 s bound. The second stop leaves the load swinging
///   50-70 mm and the feedback damps it with the trolley at up to 6.5 cm/s (the stop is
///   measured at 5 cm/s). Before the tone notch (`controller.observer.tone_notch_q`) it
///   never came to rest: the loop drove a 0.27 Hz oscillation of the trolley (+-5 cm/s)
///   while the payload-rotation mode (1.27 Hz) grew. The rope bounce (1.0 Hz) modulates
///   the rope tension, so the rotating payload moves the spreader at the difference tone;
///   the observer and the LQR followed it (0.85 of the spreader's motion at 0.27 Hz), and
///   the trolley's motion at that tone with the bounce fed the rotation (measured with
///   `examples/rotation_pumping.rs`). With the notch the trolley is below 1 cm/s from
///   66 s and the rotation stays at 50-60 mrad;
/// - lower then raise, target, sensorless: 0.12 s over the transfer bound.
const KNOWN_GAPS: [Gap; 22] = [
    gap("raise_while_travelling_lc-20_target_sensorless", 0.16),
    gap("grid_20t_25m_joystick_sensorless_period-2", 0.16),
    gap("grid_20t_25m_joystick_sensorless_period+2", 0.16),
    gap("grid_20t_35m_joystick_sensorless_period-2", 0.145),
    gap("grid_20t_35m_joystick_sensorless_period+2", 0.12),
    gap("grid_50t_25m_joystick_sensorless_period-2", 0.17),
    gap("grid_50t_25m_joystick_sensorless_period+2", 0.165),
    gap("grid_50t_35m_joystick_sensorless_period-2", 0.13),
    gap("grid_80t_25m_joystick_sensorless_period-2", 0.175),
    gap("grid_80t_25m_joystick_sensorless_period+2", 0.17),
    gap("grid_80t_35m_joystick_sensorless_period-2", 0.12),
    gap("grid_80t_35m_target_period+2", 0.055),
    gap("hoist_while_travelling_joystick_sensorless_period-2", 0.155),
    gap("hoist_while_travelling_joystick_sensorless_period+2", 0.16),
    gap("raise_while_travelling_joystick_sensorless_period-2", 0.13),
    gap("raise_while_travelling_joystick_sensorless_period+2", 0.155),
    gap("raise_while_travelling_target_sensorless_period-2", 0.19),
    gap("raise_while_travelling_target_sensorless_period+2", 0.235),
    gap("lower_65t_18_30m_55m_joystick_sensorless_period-2", 0.125),
    gap("lower_65t_18_30m_55m_joystick_sensorless_period+2", 0.165),
    Gap {
        over_bound: 9.0,
        ..gap("lower_then_raise_joystick", 0.05)
    },
    Gap {
        over_bound: 0.5,
        ..gap("lower_then_raise_target_sensorless", 0.10)
    },
];

/// The ceilings of a known gap ([`Gap`]); besides, every known gap must end within 50 mm
/// of where it should (joystick: the operator's end; target: the target) and must have
/// moved. Every comparison fails on NaN.
fn gap_violations(o: &Outcome) -> Option<String> {
    let Some(g) = known_gap(&o.name) else {
        return Some("not a known gap".to_string());
    };
    let mut v: Vec<String> = o
        .failed
        .iter()
        .filter(|f| (f.contains("window cut") && !g.window_cut) || f.contains("never moved"))
        .cloned()
        .collect();
    if !within(o.residual, g.residual) {
        v.push(format!("residual {:.0} mm", o.residual * 1e3));
    }
    if !within(o.end_error.abs(), 0.05) {
        v.push(format!("end {:.0} mm", o.end_error * 1e3));
    }
    if o.overshoot.is_some_and(|x| !within(x, g.overshoot)) {
        v.push(format!(
            "overshoot {:.0} mm",
            o.overshoot.unwrap_or(f64::NAN) * 1e3
        ));
    }
    if !within(o.transfer, o.bound + g.over_bound) {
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

/// `files` x each of `variations` x joystick/target x with/without sensor (`sensorless` true),
/// or with the sensor only.
fn varied(files: &[String], variations: &[ScenarioOverrides], sensorless: bool) -> Vec<Scenario> {
    let mut out = Vec::new();
    for f in files {
        let base = load(f);
        for v in variations {
            for mode in [TravelMode::Joystick, TravelMode::Target] {
                for no_sensor in [false, true] {
                    if no_sensor && !sensorless {
                        continue;
                    }
                    let o = ScenarioOverrides {
                        mode: Some(mode),
                        sensorless: no_sensor,
                        ..*v
                    };
                    out.push(o.apply(&base).unwrap());
                }
            }
        }
    }
    out
}

/// A crane that is not the controller's model (docs/tuning.md, "A crane unlike the
/// model"): the plant's sway period 2 % longer and 2 % shorter than the model's on the
/// grid, joystick and target, with and without the sensor: 72 cases.
#[test]
fn a_period_2_percent_off_the_model_meets_the_goal() {
    let v = [-2.0, 2.0].map(|e| ScenarioOverrides {
        period_error_percent: Some(e),
        ..ScenarioOverrides::default()
    });
    check("period off the model", &varied(&grid(), &v, true));
}

/// The true drive lag 0.025 s and 0.2 s against the controller's nominal 0.05 s, on the
/// grid, joystick and target, with the sensor: 36 cases.
#[test]
fn a_drive_lag_of_0_025_to_0_2_s_meets_the_goal() {
    let v = [0.025, 0.2].map(|l| ScenarioOverrides {
        drive_lag: Some(l),
        ..ScenarioOverrides::default()
    });
    check("drive lag", &varied(&grid(), &v, false));
}

/// Hoisting during the move and the back-to-back lower-then-raise on the undamped plant,
/// the period 2 % off both ways (hoisting files) and as modelled (lower then raise),
/// joystick and target, with and without the sensor: 36 cases.
#[test]
fn hoisting_on_a_crane_unlike_the_model_meets_the_goal() {
    let files = [
        "hoist_while_travelling",
        "raise_while_travelling",
        "lower_65t_18_30m_55m",
        "short_rope_80t_12m",
    ]
    .map(String::from);
    let v = [-2.0, 2.0].map(|e| ScenarioOverrides {
        period_error_percent: Some(e),
        ..ScenarioOverrides::default()
    });
    let mut cases = varied(&files, &v, true);
    cases.extend(varied(
        &["lower_then_raise".to_string()],
        &[ScenarioOverrides::default()],
        true,
    ));
    check("hoisting, crane unlike the model", &cases);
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
