//! Property: for ANY start, target, hoist forecast, mode and settings, the target-mode
//! planner terminates within its iteration bound, and every plan it returns - a move, a
//! replan or a shaped stop - is finite and within the limits: |u| <= max acceleration,
//! |du/dt| <= max jerk, the cruise within the max speed. A plan from sane inputs also ends
//! where it says with the sway cancelled. `shaped_stop` always returns such a plan, even
//! for garbage.

use antisway::control::feedforward::drive_model::LaggedTrolley;
use antisway::control::feedforward::planner::{
    HoistForecast, Plan, PlanKind, PlanLimits, PlanStart, Planner, PlannerSettings,
    MAX_PLAN_ITERATIONS,
};
use antisway::control::modal::Oscillator;
use antisway::model::sway_mode;
use antisway::model::SwayMode;
use antisway::model::{CraneParams, FrequencyModel};
use proptest::prelude::*;

fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => any::<f64>(),
        1 => -1e9..1e9f64,
    ]
}

fn maybe_wild(sane: impl Strategy<Value = f64>) -> impl Strategy<Value = f64> {
    prop_oneof![8 => sane, 1 => wild()]
}

fn start() -> impl Strategy<Value = PlanStart> {
    (
        (-100.0..100.0f64, -4.0..4.0f64, -0.6..0.6f64, -0.6..0.6f64),
        (-0.1..0.1f64, -0.1..0.1f64, 3.0..60.0f64),
        prop::option::of((3.0..60.0f64, 0.0..2.0f64)),
    )
        .prop_map(|((x, v, a, u), (phi, rate, lo), hoist)| PlanStart {
            trolley: LaggedTrolley { x, v, a },
            command: u,
            sway: Oscillator { phi, rate },
            rope_length: lo,
            hoist: hoist.map(|(target, speed)| HoistForecast::ramp(target, speed)),
        })
}

fn garbage_start() -> impl Strategy<Value = PlanStart> {
    (
        (maybe_wild(-100.0..100.0f64), maybe_wild(-4.0..4.0f64)),
        (maybe_wild(-0.6..0.6f64), maybe_wild(-0.6..0.6f64)),
        (maybe_wild(-0.1..0.1f64), maybe_wild(-0.1..0.1f64)),
        maybe_wild(3.0..60.0f64),
        prop::option::of((maybe_wild(3.0..60.0f64), maybe_wild(0.0..2.0f64))),
    )
        .prop_map(|((x, v), (a, u), (phi, rate), lo, hoist)| PlanStart {
            trolley: LaggedTrolley { x, v, a },
            command: u,
            sway: Oscillator { phi, rate },
            rope_length: lo,
            hoist: hoist.map(|(target, speed)| HoistForecast::ramp(target, speed)),
        })
}

fn config() -> impl Strategy<Value = (PlannerSettings, PlanLimits)> {
    (
        (
            0.5..=1.0f64,
            prop_oneof![Just(0.0), Just(0.05), Just(0.1), Just(0.3)],
        ),
        prop_oneof![Just(0.01), Just(0.025), Just(0.05)],
        (0.2..1.5f64, 0.5..10.0f64, 0.5..4.0f64),
    )
        .prop_map(|((fraction, lag), step, (a, j, v))| {
            (
                PlannerSettings {
                    feedforward_fraction: fraction,
                    drive_lag: lag,
                    step,
                    ..PlannerSettings::default()
                },
                PlanLimits {
                    max_acceleration: a,
                    max_jerk: j,
                    max_speed: v,
                },
            )
        })
}

/// The paper crane's Eq. 47 mode for a mass [kg], or (`wild`) one that is unusable at
/// some lengths.
fn mode_for(mass: f64, wild: bool) -> impl Fn(f64) -> SwayMode {
    let p = CraneParams::default();
    move |lo: f64| {
        if wild && lo > 40.0 {
            return SwayMode::from_oscillator(f64::NAN, 1.0, 1.0);
        }
        sway_mode(&p, FrequencyModel::Elastic, lo, mass)
    }
}

/// Samples the command every 1 ms: finite, within |u| <= a_max and |du/dt| <= j.
fn within_limits(plan: &Plan, limits: &PlanLimits) -> Result<(), TestCaseError> {
    prop_assert!(plan.duration().is_finite() && plan.duration() >= 0.0);
    prop_assert!(plan.end_position().is_finite() || plan.kind() == PlanKind::ZvStop);
    let n = ((plan.duration() + 1.0) / 1e-3).min(4.0e6) as usize;
    let mut prev = plan.command(0.0);
    for k in 1..=n {
        let u = plan.command(k as f64 * 1e-3);
        prop_assert!(
            u.is_finite() && u.abs() <= limits.max_acceleration,
            "u {u} at {k} ms"
        );
        prop_assert!(
            (u - prev).abs() <= limits.max_jerk * 1e-3 * (1.0 + 1e-9) + 1e-12,
            "jerk {} at {k} ms",
            (u - prev).abs() / 1e-3
        );
        prev = u;
    }
    prop_assert!(plan.cruise_speed().abs() <= limits.max_speed * (1.0 + 1e-9));
    Ok(())
}

/// Runs the plan through the nominal lagged trolley at the 10 ms cycle: it comes to rest at
/// its end position, never faster than the max speed (or than the start speed, or the speed
/// the drive lag and the ramp-down of the command in flight add to it, if faster).
fn ends_at_rest(
    plan: &Plan,
    s: &PlanStart,
    lag: f64,
    limits: &PlanLimits,
) -> Result<(), TestCaseError> {
    let mut tr = s.trolley;
    let (u0, t_r) = plan.release();
    let bound = limits
        .max_speed
        .max(s.trolley.v.abs())
        .max((s.trolley.v + lag * s.trolley.a).abs())
        .max((s.trolley.v + lag * s.trolley.a + 0.5 * u0 * t_r).abs())
        + 1e-6;
    let n = ((plan.duration() + 10.0 * lag + 1.0) / 0.01).ceil() as usize;
    for k in 0..n {
        tr.step(plan.command_mean(k as f64 * 0.01, 0.01), lag, 0.01);
        prop_assert!(tr.v.abs() <= bound, "speed {} > {bound}", tr.v);
    }
    prop_assert!(tr.v.abs() < 1e-3, "still at {} m/s", tr.v);
    prop_assert!(
        (tr.x - plan.end_position()).abs() < 0.01,
        "at {} not {}",
        tr.x,
        plan.end_position()
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn plans_are_bounded_finite_and_within_limits(
        (settings, limits) in config(),
        s in start(),
        target in -150.0..150.0f64,
        mass in 5e3..1e5f64,
        elapsed in 0.0..30.0f64,
        retarget in -150.0..150.0f64,
    ) {
        let mut pl = Planner::new(settings, limits).unwrap();
        let mode = mode_for(mass, false);
        if let Ok(plan) = pl.plan(&s, target, &mode) {
            prop_assert!(plan.iterations() <= MAX_PLAN_ITERATIONS);
            within_limits(&plan, &limits)?;
            ends_at_rest(&plan, &s, settings.drive_lag, &limits)?;
            prop_assert!((plan.end_position() - target).abs() < 1e-3);
            // A replan part-way through, from the state the nominal models give there.
            let mut tr = s.trolley;
            let cycles = (elapsed.min(plan.duration()) / 0.01) as usize;
            for k in 0..cycles {
                tr.step(plan.command_mean(k as f64 * 0.01, 0.01), settings.drive_lag, 0.01);
            }
            let now = PlanStart {
                trolley: tr,
                command: plan.command(cycles as f64 * 0.01),
                sway: Oscillator::REST,
                ..s
            };
            if let Ok(next) = pl.replan(&plan, cycles as f64 * 0.01, &now, retarget, &mode) {
                prop_assert!(next.iterations() <= MAX_PLAN_ITERATIONS);
                within_limits(&next, &limits)?;
            }
        }
        let stop = pl.shaped_stop(&s, &mode);
        within_limits(&stop, &limits)?;
        prop_assert!(stop.iterations() <= MAX_PLAN_ITERATIONS);
        ends_at_rest(&stop, &s, settings.drive_lag, &limits)?;
    }

    #[test]
    fn garbage_never_panics_and_shaped_stop_is_always_finite(
        (settings, limits) in config(),
        s in garbage_start(),
        target in maybe_wild(-150.0..150.0f64),
        mass in 5e3..1e5f64,
        wild_mode in any::<bool>(),
    ) {
        let mut pl = Planner::new(settings, limits).unwrap();
        let mode = mode_for(mass, wild_mode);
        if let Ok(plan) = pl.plan(&s, target, &mode) {
            prop_assert!(plan.iterations() <= MAX_PLAN_ITERATIONS);
            within_limits(&plan, &limits)?;
        }
        let stop = pl.shaped_stop(&s, &mode);
        within_limits(&stop, &limits)?;
    }
}
