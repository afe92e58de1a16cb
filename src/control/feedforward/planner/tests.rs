//! The planner against its own models (replayed finely, as the controller's reference will
//! run them) and against the nonlinear two-cable model.

use super::*;
use crate::control::feedforward::drive_model::LaggedTrolley;
use crate::control::frequency::sway_mode;
use crate::control::modal::Oscillator;
use crate::control::settings::EffectiveLength;
use crate::model::{CraneParams, FrequencyModel};

/// The paper crane's sway mode at mass `m` [kg] (Eq. 47: frequency, coupling, modal mass).
fn crane_mode(m: f64) -> impl Fn(f64) -> ModeParams {
    let p = CraneParams::default();
    move |lo: f64| sway_mode(&p, FrequencyModel::Elastic, EffectiveLength::Modal, lo, m).params()
}

fn planner() -> Planner {
    Planner::new(PlannerSettings::default(), PlanLimits::default()).unwrap()
}

fn hoisting(from: f64, to: f64, speed: f64) -> PlanStart {
    PlanStart {
        hoist: Some(HoistForecast { target: to, speed }),
        ..PlanStart::at_rest(0.0, from)
    }
}

/// The forecast rope length `t` after `start`.
fn length_at(start: &PlanStart, t: f64) -> f64 {
    match start.hoist {
        Some(h) if h.speed > 0.0 => {
            let dist = h.target - start.rope_length;
            start.rope_length + dist.signum() * h.speed * t.min(dist.abs() / h.speed)
        }
        _ => start.rope_length,
    }
}

/// What a replay of a plan through the models saw.
struct Replay {
    trolley: LaggedTrolley,
    osc: Oscillator,
    mode: ModeParams,
    max_speed: f64,
    max_u: f64,
    max_jerk: f64,
    /// Last time the trolley moved faster than 1 mm/s [s].
    stop_time: f64,
}

impl Replay {
    fn sway(&self) -> f64 {
        self.osc.amplitude(self.mode.omega)
    }
}

/// Replays `plan` from `start` through the models the way the controller's reference runs
/// them: every `dt` the command's mean over the cycle, held, through [`LaggedTrolley`] and
/// the [`Oscillator`] with the mode at the forecast length of that cycle, remode at every
/// change. Until `t_end`.
fn replay_at(
    plan: &Plan,
    start: &PlanStart,
    mode: &dyn Fn(f64) -> ModeParams,
    dt: f64,
    t_end: f64,
) -> Replay {
    let mut tr = start.trolley;
    let mut osc = start.sway;
    let mut m = mode(length_at(start, 0.0));
    let n = (t_end / dt).ceil() as usize;
    let (mut max_speed, mut max_u, mut max_jerk): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut prev_u = plan.command(0.0);
    let mut stop_time = 0.0;
    // The jerk is checked on the exact command at 1 ms whatever the cycle.
    for k in 0..(t_end / 1e-3).ceil() as usize {
        let t = (k + 1) as f64 * 1e-3;
        let uc = plan.command(t);
        max_u = max_u.max(uc.abs());
        max_jerk = max_jerk.max((uc - prev_u).abs() / 1e-3);
        prev_u = uc;
    }
    for k in 0..n {
        let t = k as f64 * dt;
        let next = mode(length_at(start, t + 0.5 * dt));
        osc.remode(&m, &next);
        m = next;
        let a = tr.step(plan.command_mean(t, dt), 0.1, dt);
        osc.step(&m, a, dt);
        max_speed = max_speed.max(tr.v.abs());
        if tr.v.abs() > 1e-3 {
            stop_time = t + dt;
        }
    }
    Replay {
        trolley: tr,
        osc,
        mode: m,
        max_speed,
        max_u,
        max_jerk,
        stop_time,
    }
}

fn replay(plan: &Plan, start: &PlanStart, mode: &dyn Fn(f64) -> ModeParams, t_end: f64) -> Replay {
    replay_at(plan, start, mode, 1e-3, t_end)
}

/// The state `t` into `plan` (replayed at 1 ms), as a new start.
fn state_at(plan: &Plan, start: &PlanStart, mode: &dyn Fn(f64) -> ModeParams, t: f64) -> PlanStart {
    let r = replay(plan, start, mode, t);
    PlanStart {
        trolley: r.trolley,
        command: plan.command(t),
        sway: r.osc,
        rope_length: length_at(start, t),
        hoist: start.hoist,
    }
}

/// Checks a plan through the fine replay: at rest on `target` with no sway, within the
/// limits. Returns the replay.
fn check(plan: &Plan, start: &PlanStart, mode: &dyn Fn(f64) -> ModeParams, target: f64) -> Replay {
    let r = replay(plan, start, mode, plan.duration() + 3.0);
    let l = PlanLimits::default();
    // The brief's bound is 1e-4 rad-equivalent; measured at most 1.1e-5 (a hoisting
    // replan: the plan's mode changes every 0.1 s, the replay's every 1 ms).
    assert!(r.sway() < 3e-5, "end sway {:e} rad", r.sway());
    assert!(
        (r.trolley.x - target).abs() < 1e-3,
        "end at {} for {target}",
        r.trolley.x
    );
    assert!(r.trolley.v.abs() < 1e-6, "still moving at {}", r.trolley.v);
    assert!(r.max_u <= l.max_acceleration + 1e-12, "|u| {}", r.max_u);
    assert!(
        r.max_jerk <= l.max_jerk * (1.0 + 1e-9),
        "jerk {}",
        r.max_jerk
    );
    assert!(r.max_speed <= l.max_speed + 1e-9, "speed {}", r.max_speed);
    r
}

#[test]
fn from_rest_40m_at_3ms_within_the_transfer_time_goal() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = PlanStart::at_rest(0.0, 25.0);
    let plan = pl.plan(&start, 40.0, &mode).unwrap();
    assert_eq!(plan.kind(), PlanKind::Target);
    assert_eq!(plan.pulses().len(), 4);
    assert!((plan.cruise_speed() - 3.0).abs() < 1e-12);
    let r = check(&plan, &start, &mode, 40.0);
    // Measured: 1.1e-7 rad at 1 ms, 1.2e-7 at the 10 ms controller cycle.
    assert!(r.sway() < 1e-6, "{:e}", r.sway());
    let cycle = replay_at(&plan, &start, &mode, 0.01, plan.duration() + 3.0);
    assert!(cycle.sway() < 1e-6, "{:e}", cycle.sway());
    // Rigid-body minimum 40/3 + 3/0.5 = 19.33 s; the goal allows half a period more.
    let goal = 40.0 / 3.0 + 3.0 / 0.5 + 0.5 * mode(25.0).period();
    assert!(
        r.stop_time <= goal,
        "stopped at {} s, goal {goal} s",
        r.stop_time
    );
    assert!(r.stop_time < 22.1, "{}", r.stop_time);
    assert!((plan.end_position() - 40.0).abs() < 1e-3);
    // From rest without sway the symmetric start values are the solution.
    assert!(plan.iterations() <= 1, "{}", plan.iterations());
    // The same backwards.
    let back = pl.plan(&start, -40.0, &mode).unwrap();
    check(&back, &start, &mode, -40.0);
}

#[test]
fn short_moves_lower_the_cruise_speed() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = PlanStart::at_rest(5.0, 25.0);
    let mut last = 0.0;
    for d in [0.01, 0.1, 0.5, 2.0, 5.0, 10.0, 20.0] {
        let plan = pl.plan(&start, 5.0 + d, &mode).unwrap();
        check(&plan, &start, &mode, 5.0 + d);
        assert!(
            plan.cruise_speed() > last && plan.cruise_speed() < 3.0,
            "{d}"
        );
        last = plan.cruise_speed();
    }
}

#[test]
fn short_ropes_lower_the_cruise_speed_so_two_pulses_fit() {
    // At 8 m the period is 5.5 s: two pulses of P/2 = V / (2 a_ff) fit in T/2 only below
    // a_ff (T - 2 a_ff / j - 0.1 s) = 2.34 m/s.
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = PlanStart::at_rest(0.0, 8.0);
    let plan = pl.plan(&start, 60.0, &mode).unwrap();
    let t = mode(8.0).period();
    let fit = 0.45 * (t - 2.0 * 0.45 / 4.0 - 0.1);
    assert!(
        (plan.cruise_speed() - fit).abs() < 1e-9,
        "{} vs {fit}",
        plan.cruise_speed()
    );
    check(&plan, &start, &mode, 60.0);
}

#[test]
fn hoisting_during_the_move() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    for (from, to) in [(15.0, 35.0), (35.0, 15.0)] {
        let start = hoisting(from, to, 1.0);
        let plan = pl.plan(&start, 40.0, &mode).unwrap();
        let r = check(&plan, &start, &mode, 40.0);
        // Measured: 2.0e-6 (lowering) and 2.9e-6 rad (raising) against the 1 ms replay,
        // which re-evaluates the mode every ms (the plan every 0.1 s).
        assert!(r.sway() < 1e-5, "{from} -> {to}: {:e}", r.sway());
        assert!(plan.iterations() <= 12, "{}", plan.iterations());
    }
}

#[test]
fn from_an_initial_sway() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    for sway in [
        Oscillator {
            phi: 0.02,
            rate: 0.0,
        },
        Oscillator {
            phi: -0.01,
            rate: 0.015,
        },
    ] {
        let start = PlanStart {
            sway,
            ..PlanStart::at_rest(0.0, 25.0)
        };
        let plan = pl.plan(&start, 40.0, &mode).unwrap();
        check(&plan, &start, &mode, 40.0);
        // The speed change's pulses are no longer equal: they cancel the start sway too.
        let p = plan.pulses();
        assert!((p[0].flat - p[1].flat).abs() > 0.01, "{p:?}");
    }
}

#[test]
fn with_the_drive_accelerating_and_a_command_to_release() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = PlanStart {
        trolley: LaggedTrolley {
            x: 2.0,
            v: 0.8,
            a: 0.3,
        },
        command: 0.4,
        ..PlanStart::at_rest(0.0, 25.0)
    };
    let plan = pl.plan(&start, 30.0, &mode).unwrap();
    let (u0, t_r) = plan.release();
    assert_eq!(u0, 0.4);
    assert!((t_r - 0.1).abs() < 1e-12);
    assert_eq!(plan.command(0.0), 0.4);
    check(&plan, &start, &mode, 30.0);
}

#[test]
fn replans_from_a_moving_trolley() {
    // Every 0.5 s of a 40 m move, to targets ahead, at, behind and behind the start.
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = PlanStart::at_rest(0.0, 25.0);
    let base = pl.plan(&start, 40.0, &mode).unwrap();
    let mut t = 0.5;
    let mut iterations = vec![];
    while t < base.duration() {
        let now = state_at(&base, &start, &mode, t);
        for target in [-10.0, 0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0] {
            let plan = pl
                .replan(&base, t, &now, target, &mode)
                .unwrap_or_else(|e| panic!("t {t} -> {target}: {e}"));
            check(&plan, &now, &mode, target);
            iterations.push(plan.iterations());
        }
        t += 0.5;
    }
    iterations.sort_unstable();
    let n = iterations.len();
    assert!(
        iterations[n / 2] <= 2,
        "median iterations {}",
        iterations[n / 2]
    );
    // plan() alone from a cruising trolley: target behind it.
    let cruising = state_at(&base, &start, &mode, 10.0);
    let plan = pl.plan(&cruising, 5.0, &mode).unwrap();
    assert!(plan.cruise_speed() < 0.0);
    check(&plan, &cruising, &mode, 5.0);
}

#[test]
fn replans_while_hoisting_mostly_succeed() {
    // Measured (`print_replan_stats`, 8 targets every 0.5 s): 2 and 11 of 344 replans fail
    // (lowering / raising; targets the trolley must turn back for while the sway of the
    // first speed change is large); the caller then stops with `shaped_stop`.
    let mut pl = planner();
    let mode = crane_mode(50e3);
    for (from, to) in [(15.0, 35.0), (35.0, 15.0)] {
        let start = hoisting(from, to, 1.0);
        let base = pl.plan(&start, 40.0, &mode).unwrap();
        let (mut ok, mut n) = (0, 0);
        let mut t = 0.5;
        while t < base.duration() {
            let now = state_at(&base, &start, &mode, t);
            for target in [-10.0, 10.0, 20.0, 40.0, 60.0] {
                n += 1;
                if let Ok(plan) = pl.replan(&base, t, &now, target, &mode) {
                    check(&plan, &now, &mode, target);
                    ok += 1;
                }
            }
            t += 0.5;
        }
        assert!(ok * 100 >= 90 * n, "{from} -> {to}: {ok} of {n}");
    }
}

#[test]
fn replan_with_the_same_target_continues_the_speed_change() {
    // Between the two acceleration pulses the first pulse's sway is exactly what the
    // second cancels: a fresh pair has no margin to; the continued plan keeps it.
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = hoisting(35.0, 15.0, 1.0);
    let base = pl.plan(&start, 40.0, &mode).unwrap();
    let now = state_at(&base, &start, &mode, 5.0);
    let plan = pl.replan(&base, 5.0, &now, 40.0, &mode).unwrap();
    check(&plan, &now, &mode, 40.0);
    // The second acceleration pulse is the previous plan's, 5 s later.
    let before = base.pulses()[1];
    let after = plan.pulses()[0];
    assert!(
        (after.start - (before.start - 5.0)).abs() < 1e-12,
        "{after:?} {before:?}"
    );
    assert_eq!(after.flat, before.flat);
}

#[test]
fn too_fast_for_the_rope_slows_down_first() {
    // 3 m/s on a 4 m rope: two stop pulses of 3.3 s do not fit in half a period (2.0 s):
    // the plan brakes to a speed that does, cruises, then stops.
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let fast = PlanStart {
        trolley: LaggedTrolley {
            x: 0.0,
            v: 3.0,
            a: 0.0,
        },
        ..PlanStart::at_rest(0.0, 4.0)
    };
    let plan = pl.plan(&fast, 100.0, &mode).unwrap();
    assert!(plan.cruise_speed() < 2.0, "{}", plan.cruise_speed());
    check(&plan, &fast, &mode, 100.0);
}

#[test]
fn too_fast_for_a_very_short_rope_stops_then_moves() {
    // 3 m/s on a 3 m rope (T 3.5 s): two pulses fit below 0.45 (3.5 - 0.325) = 1.4 m/s and
    // the speed change from 3 m/s down to that does not fit either: the plan is a solved
    // shaped stop (unequal pulses) and a move from rest.
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let fast = PlanStart {
        trolley: LaggedTrolley {
            x: 0.0,
            v: 3.0,
            a: 0.0,
        },
        ..PlanStart::at_rest(0.0, 3.0)
    };
    let plan = pl.plan(&fast, 100.0, &mode).unwrap();
    assert_eq!(plan.pulses().len(), 6);
    check(&plan, &fast, &mode, 100.0);
}

#[test]
fn infeasible_is_an_error_and_the_shaped_stop_brings_the_trolley_to_rest() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let cruising = PlanStart {
        trolley: LaggedTrolley {
            x: 0.0,
            v: 3.0,
            a: 0.0,
        },
        sway: Oscillator {
            phi: 0.01,
            rate: 0.0,
        },
        ..PlanStart::at_rest(0.0, 25.0)
    };
    // 20 km at 3 m/s: longer than the planner's hour.
    let err = pl.plan(&cruising, 20_000.0, &mode).unwrap_err();
    assert!(matches!(err, PlanError::Infeasible { .. }), "{err}");
    let stop = pl.shaped_stop(&cruising, &mode);
    assert_eq!(stop.kind(), PlanKind::ShapedStop);
    let r = replay(&stop, &cruising, &mode, stop.duration() + 3.0);
    assert!(
        r.trolley.v.abs() < 1e-6 && r.sway() < 1e-5,
        "{} {:e}",
        r.trolley.v,
        r.sway()
    );
    assert!(r.max_u <= 0.5 && r.max_jerk <= 4.0 * (1.0 + 1e-9));
    // Too much sway for two stop pulses to cancel: the ZV stop still stops the trolley.
    let swaying = PlanStart {
        trolley: LaggedTrolley {
            x: 0.0,
            v: 1.0,
            a: 0.0,
        },
        sway: Oscillator {
            phi: 0.2,
            rate: 0.0,
        },
        ..PlanStart::at_rest(0.0, 25.0)
    };
    let stop = pl.shaped_stop(&swaying, &mode);
    assert_eq!(stop.kind(), PlanKind::ZvStop);
    let r = replay(&stop, &swaying, &mode, stop.duration() + 3.0);
    assert!(r.trolley.v.abs() < 1e-6, "{}", r.trolley.v);
    assert!(r.max_u <= 0.5 && r.max_jerk <= 4.0 * (1.0 + 1e-9));
}

#[test]
fn shaped_stop_cancels_the_sway_where_it_can() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = PlanStart::at_rest(0.0, 25.0);
    let base = pl.plan(&start, 40.0, &mode).unwrap();
    for t in [2.0, 4.0, 10.0, 15.0] {
        let now = state_at(&base, &start, &mode, t);
        let stop = pl.shaped_stop(&now, &mode);
        assert_eq!(stop.kind(), PlanKind::ShapedStop, "t {t}");
        let r = replay(&stop, &now, &mode, stop.duration() + 3.0);
        assert!(r.trolley.v.abs() < 1e-6, "t {t}: {}", r.trolley.v);
        assert!(r.sway() < 1e-5, "t {t}: {:e}", r.sway());
        assert!(r.max_u <= 0.5 && r.max_jerk <= 4.0 * (1.0 + 1e-9));
    }
}

#[test]
fn shaped_stop_is_always_a_finite_plan_within_the_limits() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let bad_mode = |_: f64| ModeParams {
        omega: f64::NAN,
        coupling: 1.0,
        modal_mass: 1.0,
    };
    let garbage = PlanStart {
        trolley: LaggedTrolley {
            x: f64::NAN,
            v: 1e12,
            a: f64::INFINITY,
        },
        command: f64::NAN,
        sway: Oscillator {
            phi: f64::NAN,
            rate: 1.0,
        },
        rope_length: -3.0,
        hoist: Some(HoistForecast {
            target: f64::NAN,
            speed: -1.0,
        }),
    };
    let moving = PlanStart {
        trolley: LaggedTrolley {
            x: 1.0,
            v: -2.0,
            a: 0.0,
        },
        ..PlanStart::at_rest(0.0, 25.0)
    };
    let cases: [(&PlanStart, &dyn Fn(f64) -> ModeParams); 3] = [
        (&garbage, &mode),
        (&moving, &bad_mode),
        (&garbage, &bad_mode),
    ];
    for (start, m) in cases {
        let stop = pl.shaped_stop(start, m);
        assert!(stop.duration().is_finite());
        for k in 0..20_000 {
            let u = stop.command(k as f64 * 0.01);
            assert!(u.is_finite() && u.abs() <= 0.5);
        }
    }
    // Without a mode: a plain stop from -2 m/s.
    let stop = pl.shaped_stop(&moving, &bad_mode);
    let mut tr = moving.trolley;
    for k in 0..2000 {
        tr.step(stop.command_mean(k as f64 * 0.01, 0.01), 0.1, 0.01);
    }
    assert!(tr.v.abs() < 1e-6, "{}", tr.v);
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let ok = PlanStart::at_rest(0.0, 25.0);
    assert!(matches!(
        pl.plan(&ok, f64::NAN, &mode),
        Err(PlanError::InvalidInput { .. })
    ));
    let mut s = ok;
    s.trolley.v = f64::INFINITY;
    assert!(matches!(
        pl.plan(&s, 10.0, &mode),
        Err(PlanError::InvalidInput {
            name: "trolley velocity",
            ..
        })
    ));
    let mut s = ok;
    s.hoist = Some(HoistForecast {
        target: 30.0,
        speed: f64::NAN,
    });
    assert!(matches!(
        pl.plan(&s, 10.0, &mode),
        Err(PlanError::InvalidInput {
            name: "hoist speed",
            ..
        })
    ));
    let bad_mode = |lo: f64| ModeParams {
        omega: if lo > 30.0 { -1.0 } else { 0.6 },
        coupling: 0.04,
        modal_mass: 3e7,
    };
    let mut s = ok;
    s.hoist = Some(HoistForecast {
        target: 35.0,
        speed: 1.0,
    });
    assert!(matches!(
        pl.plan(&s, 10.0, &bad_mode),
        Err(PlanError::InvalidMode { .. })
    ));
}

#[test]
fn target_outside_the_travel_limits_is_refused() {
    let settings = PlannerSettings {
        travel_min: Some(-5.0),
        travel_max: Some(60.0),
        ..PlannerSettings::default()
    };
    let mut pl = Planner::new(settings, PlanLimits::default()).unwrap();
    let mode = crane_mode(50e3);
    let start = PlanStart::at_rest(0.0, 25.0);
    assert!(matches!(
        pl.plan(&start, 61.0, &mode),
        Err(PlanError::TargetOutOfRange { .. })
    ));
    assert!(matches!(
        pl.plan(&start, -6.0, &mode),
        Err(PlanError::TargetOutOfRange { .. })
    ));
    assert!(pl.plan(&start, 60.0, &mode).is_ok());
}

#[test]
fn at_the_target_is_a_hold() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = PlanStart::at_rest(12.0, 25.0);
    let plan = pl.plan(&start, 12.0005, &mode).unwrap();
    assert_eq!(plan.kind(), PlanKind::Hold);
    assert_eq!(plan.duration(), 0.0);
    assert_eq!(plan.command(0.0), 0.0);
}

#[test]
fn settings_are_validated_with_the_key_named() {
    let cases: [(PlannerSettings, &str); 4] = [
        (
            PlannerSettings {
                feedforward_fraction: 1.2,
                ..PlannerSettings::default()
            },
            "planner.feedforward_fraction (fixed in code)",
        ),
        (
            PlannerSettings {
                drive_lag: f64::NAN,
                ..PlannerSettings::default()
            },
            "controller.drive_lag",
        ),
        (
            PlannerSettings {
                step: 0.5,
                ..PlannerSettings::default()
            },
            "planner.step (fixed in code)",
        ),
        (
            PlannerSettings {
                travel_min: Some(10.0),
                travel_max: Some(5.0),
                ..PlannerSettings::default()
            },
            "controller.positioning.travel_max",
        ),
    ];
    for (s, key) in cases {
        assert_eq!(Planner::new(s, PlanLimits::default()).unwrap_err().key, key);
    }
    let limits = PlanLimits {
        max_jerk: 0.0,
        ..PlanLimits::default()
    };
    assert_eq!(
        Planner::new(PlannerSettings::default(), limits)
            .unwrap_err()
            .key,
        "controller.limits.max_jerk"
    );
}

#[test]
fn plan_is_a_small_copy_value() {
    fn is_copy<T: Copy>() {}
    is_copy::<Plan>();
    assert!(
        std::mem::size_of::<Plan>() <= 320,
        "{}",
        std::mem::size_of::<Plan>()
    );
}

#[test]
fn command_mean_integrates_the_command_exactly() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = PlanStart {
        command: -0.3,
        ..PlanStart::at_rest(0.0, 25.0)
    };
    let plan = pl.plan(&start, 20.0, &mode).unwrap();
    // Midpoint sums of the command at 0.1 ms against the closed-form mean over 10 ms.
    for k in 0..1500 {
        let t = k as f64 * 0.01;
        let mut sum = 0.0;
        for j in 0..100 {
            sum += plan.command(t + (j as f64 + 0.5) * 1e-4);
        }
        assert!(
            (sum / 100.0 - plan.command_mean(t, 0.01)).abs() < 1e-6,
            "t {t}"
        );
    }
    assert_eq!(plan.command(plan.duration() + 0.01), 0.0);
    assert_eq!(plan.command(f64::NAN), plan.command(0.0));
}

/// Drives the nonlinear two-cable model open loop with `plan` (held at its 10 ms means, a
/// 0.1 s drive lag, RK4 at 1 ms); returns the residual sway max |x - u| from 5 s to 30 s
/// after the plan's command has ended and the drive settled (+1 s) [m], and the final
/// trolley position [m].
fn nonlinear_residual(plan: &Plan, m: f64, start: &PlanStart) -> (f64, f64) {
    use crate::model::{Hoist, NonlinearModel};
    use crate::sim::drive::TrolleyDrive;
    let model = NonlinearModel::new(CraneParams::default(), m).unwrap();
    let mut state = model.equilibrium(0.0, start.rope_length);
    let mut drive = TrolleyDrive::new(0.0, 0.5, 3.5, 0.1);
    let h = 1e-3;
    let stop = plan.duration() + 1.0;
    let n = ((stop + 30.0) / h).round() as usize;
    let mut u = 0.0;
    let mut residual: f64 = 0.0;
    for k in 0..n {
        let t = k as f64 * h;
        if k % 10 == 0 {
            u = plan.command_mean(t, 0.01);
        }
        let (l0, l1) = (length_at(start, t), length_at(start, t + h));
        let seg = drive.step(u, h);
        model.step(
            &mut state,
            seg,
            Hoist {
                length: l0,
                rate: (l1 - l0) / h,
            },
            h,
        );
        if t >= stop + 5.0 {
            residual = residual.max((state.x - drive.position).abs());
        }
    }
    (residual, drive.position)
}

#[test]
fn against_the_nonlinear_model_open_loop() {
    // Open loop, Eq. 47 on the stretched ropes: what is left is the single-mode model's
    // error against the two-cable model (the feedback on the model error removes it).
    // Measured [mm] (20/50/80 t x 15/25/35 m; `print_nonlinear_table`):
    //   20 t: 0.3 2.1 1.5   50 t: 5.5 5.5 2.3   80 t: 8.1 6.2 2.3
    // hoisting 15 -> 35 m at 1 m/s, 50 t: 110 mm; 35 -> 15 m: 100 mm.
    let mut pl = planner();
    let mut worst: f64 = 0.0;
    for m in [20e3, 50e3, 80e3] {
        for lo in [15.0, 25.0, 35.0] {
            let mode = crane_mode(m);
            let start = PlanStart::at_rest(0.0, lo);
            let plan = pl.plan(&start, 40.0, &mode).unwrap();
            let (r, x) = nonlinear_residual(&plan, m, &start);
            assert!((x - 40.0).abs() < 2e-3, "{m} {lo}: {x}");
            worst = worst.max(r);
        }
    }
    assert!(worst < 0.012, "worst residual {worst} m");
    let mode = crane_mode(50e3);
    for (from, to) in [(15.0, 35.0), (35.0, 15.0)] {
        let start = hoisting(from, to, 1.0);
        let plan = pl.plan(&start, 40.0, &mode).unwrap();
        let (r, x) = nonlinear_residual(&plan, 50e3, &start);
        assert!(
            (x - 40.0).abs() < 2e-3 && r < 0.2,
            "{from} -> {to}: {r} m, at {x}"
        );
    }
}

#[test]
#[ignore = "prints the nonlinear-plant table: cargo test --lib planner -- --ignored --nocapture"]
fn print_nonlinear_table() {
    let p = CraneParams::default();
    let mut pl = planner();
    for model in [FrequencyModel::Elastic, FrequencyModel::ElasticUnstretched] {
        println!("{model:?}: residual sway 5..30 s after the stop [mm] (15 / 25 / 35 m)");
        let mode_of =
            |m: f64| move |lo: f64| sway_mode(&p, model, EffectiveLength::Modal, lo, m).params();
        for m in [20e3, 50e3, 80e3] {
            let mut row = format!("{:>3} t:", m / 1e3);
            for lo in [15.0, 25.0, 35.0] {
                let mode = mode_of(m);
                let start = PlanStart::at_rest(0.0, lo);
                let plan = pl.plan(&start, 40.0, &mode).unwrap();
                let (r, _) = nonlinear_residual(&plan, m, &start);
                row += &format!(" {:6.1}", r * 1e3);
            }
            println!("{row}");
        }
        for (from, to) in [(15.0, 35.0), (35.0, 15.0)] {
            let mode = mode_of(50e3);
            let start = hoisting(from, to, 1.0);
            let plan = pl.plan(&start, 40.0, &mode).unwrap();
            let (r, _) = nonlinear_residual(&plan, 50e3, &start);
            println!("50 t, hoisting {from} -> {to} m at 1 m/s: {:.1}", r * 1e3);
        }
    }
}

#[test]
#[ignore = "prints replan statistics: cargo test --lib planner -- --ignored --nocapture"]
fn print_replan_stats() {
    let mut pl = planner();
    let cases = [
        (50e3, PlanStart::at_rest(0.0, 25.0)),
        (20e3, PlanStart::at_rest(0.0, 15.0)),
        (80e3, PlanStart::at_rest(0.0, 35.0)),
        (50e3, hoisting(15.0, 35.0, 1.0)),
        (50e3, hoisting(35.0, 15.0, 1.0)),
    ];
    for (m, start) in cases {
        let mode = crane_mode(m);
        let base = pl.plan(&start, 40.0, &mode).unwrap();
        let (mut its, mut failed) = (vec![], vec![]);
        let mut t = 0.5;
        while t < base.duration() {
            let now = state_at(&base, &start, &mode, t);
            for target in [-10.0, 0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0] {
                // Timing lives in benches/control.rs (plan_replan_mid_acceleration).
                match pl.replan(&base, t, &now, target, &mode) {
                    Ok(p) => its.push(p.iterations()),
                    Err(_) => failed.push((t, target)),
                }
            }
            t += 0.5;
        }
        its.sort_unstable();
        let n = its.len() + failed.len();
        println!(
            "{} t, {} m, hoist {:?}: {n} replans, {} failed {:?}; iterations median {} max {}",
            m / 1e3,
            start.rope_length,
            start.hoist.map(|h| h.target),
            failed.len(),
            failed,
            its[its.len() / 2],
            its[its.len() - 1]
        );
    }
}

/// The sway `plan` leaves (replayed 3 s past its end) when the true frequency is
/// (1 + `error`) times the model's.
fn sway_left_off(
    plan: &Plan,
    start: &PlanStart,
    mode: &dyn Fn(f64) -> ModeParams,
    error: f64,
) -> f64 {
    let off = |l: f64| {
        let mut m = mode(l);
        m.omega *= 1.0 + error;
        m
    };
    replay(plan, start, &off, plan.duration() + 3.0).sway()
}

/// The frequency-robust move: exact at the model frequency, and a 1 % frequency error
/// (what a load cell 20 % off does to Eq. 47) leaves a small fraction of what the plain
/// move leaves, for a little more time.
#[test]
fn a_robust_move_keeps_a_frequency_error_second_order() {
    let mode = crane_mode(50e3);
    let robust_settings = PlannerSettings {
        frequency_robustness: 0.01,
        ..PlannerSettings::default()
    };
    for lo in [15.0, 25.0, 35.0] {
        let start = PlanStart::at_rest(0.0, lo);
        let plain = planner().plan(&start, 40.0, &mode).unwrap();
        let mut pl = Planner::new(robust_settings, PlanLimits::default()).unwrap();
        let robust = pl.plan(&start, 40.0, &mode).unwrap();
        assert!(!plain.is_robust());
        assert!(robust.is_robust(), "lo {lo}: no robust move");
        check(&robust, &start, &mode, 40.0);
        let period = mode(lo).period();
        assert!(
            robust.duration() <= plain.duration() + robust::ROBUST_PRICE * period,
            "lo {lo}: {} s against {} s",
            robust.duration(),
            plain.duration()
        );
        for error in [-0.01, 0.01] {
            let (a, b) = (
                sway_left_off(&plain, &start, &mode, error),
                sway_left_off(&robust, &start, &mode, error),
            );
            eprintln!(
                "lo {lo} m, w {:+.0} %: plain {:.2} mrad, robust {:.3} mrad; {:.2} / {:.2} s",
                error * 100.0,
                a * 1e3,
                b * 1e3,
                plain.duration(),
                robust.duration()
            );
            assert!(
                a > 1e-3,
                "lo {lo}: the plain move should feel the error ({a:e})"
            );
            assert!(
                b < 0.1 * a,
                "lo {lo}, error {error}: {b:e} against {a:e} rad"
            );
        }
    }
}

#[test]
fn frequency_robustness_is_validated_with_the_key_named() {
    let s = PlannerSettings {
        frequency_robustness: 0.2,
        ..PlannerSettings::default()
    };
    assert_eq!(
        Planner::new(s, PlanLimits::default()).unwrap_err().key,
        "controller.positioning.frequency_robustness"
    );
}

/// A hoist that starts after the move did (the forecast held the rope until it moved):
/// the replan keeps the speed change under way and makes the stop robust, three pulses
/// instead of two, so the 1 % frequency error still leaves a fraction of the plain stop's.
#[test]
fn a_replan_while_lowering_gets_a_robust_stop() {
    let mode = crane_mode(40e3);
    let robust_settings = PlannerSettings {
        frequency_robustness: 0.01,
        ..PlannerSettings::default()
    };
    let start = PlanStart::at_rest(0.0, 15.0);
    let mut pl = Planner::new(robust_settings, PlanLimits::default()).unwrap();
    let first = pl.plan(&start, 40.0, &mode).unwrap();
    assert!(first.is_robust());
    for t in [3.0, 5.0, 8.0] {
        let mut now = state_at(&first, &start, &mode, t);
        now.rope_length = 15.5;
        now.hoist = Some(HoistForecast {
            target: 35.0,
            speed: 1.5,
        });
        let robust = pl.replan(&first, t, &now, 40.0, &mode).unwrap();
        let plain = planner().replan(&first, t, &now, 40.0, &mode).unwrap();
        assert!(robust.is_robust(), "t {t}: plain replan");
        assert!(!plain.is_robust());
        check(&robust, &now, &mode, 40.0);
        // The price: at most 0.3 of the period at the stop (35 m).
        assert!(
            robust.duration() <= plain.duration() + 0.3 * mode(35.0).period(),
            "t {t}: {} s against {} s",
            robust.duration(),
            plain.duration()
        );
        for error in [-0.01, 0.01] {
            let (a, b) = (
                sway_left_off(&plain, &now, &mode, error),
                sway_left_off(&robust, &now, &mode, error),
            );
            eprintln!(
                "replan at {t} s, w {:+.0} %: plain {:.2} mrad, robust {:.3} mrad; {:.2} / {:.2} s",
                error * 100.0,
                a * 1e3,
                b * 1e3,
                plain.duration() + t,
                robust.duration() + t
            );
            assert!(
                a > 1e-3,
                "t {t}: the plain replan should feel the error ({a:e})"
            );
            assert!(b < 0.2 * a, "t {t}, error {error}: {b:e} against {a:e} rad");
        }
    }
}

/// With a sway sensor the controller wants no robust move that costs time: at 25 m the
/// plain move (1.3 s quicker) is taken, at 35 m the robust one still is (it is quicker).
#[test]
fn without_a_price_a_robust_move_is_taken_only_where_it_is_quicker() {
    let mode = crane_mode(50e3);
    let robust_settings = PlannerSettings {
        frequency_robustness: 0.01,
        ..PlannerSettings::default()
    };
    for (lo, robust_kept) in [(25.0, false), (35.0, true)] {
        let start = PlanStart::at_rest(0.0, lo);
        let plain = planner().plan(&start, 40.0, &mode).unwrap();
        let mut pl = Planner::new(robust_settings, PlanLimits::default()).unwrap();
        let priced = pl.plan(&start, 40.0, &mode).unwrap();
        pl.set_robust_moves(false);
        let free = pl.plan(&start, 40.0, &mode).unwrap();
        assert!(priced.is_robust(), "lo {lo}");
        assert_eq!(free.is_robust(), robust_kept, "lo {lo}");
        assert!(free.duration() <= plain.duration() + 1e-9, "lo {lo}");
        if !robust_kept {
            assert!(priced.duration() > plain.duration() + 0.5, "lo {lo}");
            assert_eq!(free.duration(), plain.duration());
        }
        check(&free, &start, &mode, 40.0);
    }
}
