//! The planner's inputs and settings checked, and what a plan is as a value.

use super::*;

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
        profile: None,
    });
    assert!(matches!(
        pl.plan(&s, 10.0, &mode),
        Err(PlanError::InvalidInput {
            name: "hoist speed",
            ..
        })
    ));
    let bad_mode =
        |lo: f64| SwayMode::from_oscillator(if lo > 30.0 { -1.0 } else { 0.6 }, 0.04, 3e7);
    let mut s = ok;
    s.hoist = Some(HoistForecast {
        target: 35.0,
        speed: 1.0,
        profile: None,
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
