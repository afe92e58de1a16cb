//! What a start the plan cannot move from directly gets: a slowdown, a stop then a
//! move, and the shaped stop when no plan exists.

use super::*;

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
    let bad_mode = |_: f64| SwayMode::from_oscillator(f64::NAN, 1.0, 1.0);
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
            profile: None,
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
    let cases: [(&PlanStart, &dyn Fn(f64) -> SwayMode); 3] = [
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
