//! Replans from a moving trolley, while hoisting and with the same target.

use super::*;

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
