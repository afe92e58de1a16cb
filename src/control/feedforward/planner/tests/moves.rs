//! Plans from a start: the cruise speed chosen for the distance and the rope, hoisting
//! during the move, an initial sway, a drive still accelerating.

use super::*;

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
    let goal = 40.0 / 3.0 + 3.0 / 0.5 + 0.5 * mode(25.0).period;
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
    let t = mode(8.0).period;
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
