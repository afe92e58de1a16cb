//! The frequency-robust moves: what a frequency error leaves, and when one is taken.

use super::*;

/// The sway `plan` leaves (replayed 3 s past its end) when the true frequency is
/// (1 + `error`) times the model's.
fn sway_left_off(
    plan: &Plan,
    start: &PlanStart,
    mode: &dyn Fn(f64) -> SwayMode,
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
        let period = mode(lo).period;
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
            profile: None,
        });
        let robust = pl.replan(&first, t, &now, 40.0, &mode).unwrap();
        let plain = planner().replan(&first, t, &now, 40.0, &mode).unwrap();
        assert!(robust.is_robust(), "t {t}: plain replan");
        assert!(!plain.is_robust());
        check(&robust, &now, &mode, 40.0);
        // The price: at most 0.3 of the period at the stop (35 m).
        assert!(
            robust.duration() <= plain.duration() + 0.3 * mode(35.0).period,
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
