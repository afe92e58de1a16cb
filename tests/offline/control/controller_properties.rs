//! Property: for ANY sequence of inputs and time steps (NaN, infinities, huge values, zero or
//! negative dt), every output is finite and the command is within the limits.

use antisway::control::limits::speed_window;
use antisway::control::{
    Controller, ControllerInputs, ControllerSettings, Mode, ShaperKind, SwaySource,
};
use antisway::model::CraneParams;
use proptest::prelude::*;

fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -50.0..50.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => any::<f64>(),
        1 => -1e12..1e12f64,
    ]
}

fn plausible_length() -> impl Strategy<Value = f64> {
    prop_oneof![3 => 5.0..60.0f64, 1 => wild()]
}

fn plausible_mass() -> impl Strategy<Value = f64> {
    prop_oneof![3 => 5e3..1e5f64, 1 => wild()]
}

fn inputs() -> impl Strategy<Value = (ControllerInputs, f64)> {
    (
        (wild(), wild(), plausible_length(), plausible_mass()),
        (
            prop::option::of(wild()),
            wild(),
            any::<bool>(),
            any::<bool>(),
        ),
        prop_oneof![6 => Just(0.01), 1 => 0.0..0.2f64, 1 => wild()],
    )
        .prop_map(|((x, v, lo, m), (phi, a, enable, shadow), dt)| {
            (
                ControllerInputs {
                    trolley_position: x,
                    trolley_velocity: v,
                    cable_length: lo,
                    mass: m,
                    sway_angle: phi,
                    operator_acceleration: a,
                    enable,
                    shadow,
                    ..ControllerInputs::default()
                },
                dt,
            )
        })
}

fn settings() -> impl Strategy<Value = ControllerSettings> {
    (
        prop_oneof![
            Just(ShaperKind::None),
            Just(ShaperKind::Zv),
            Just(ShaperKind::Zvd),
            Just(ShaperKind::Ei)
        ],
        prop_oneof![
            Just(SwaySource::Auto),
            Just(SwaySource::Sensor),
            Just(SwaySource::Estimate)
        ],
        any::<bool>(),
    )
        .prop_map(|(shaper, sway_source, feedback)| ControllerSettings {
            shaper,
            sway_source,
            feedback,
            ..ControllerSettings::default()
        })
}

/// 300 cases in CI; `PROPTEST_CASES=20000` for a long hunt.
fn config() -> ProptestConfig {
    ProptestConfig {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(300),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn outputs_are_finite_and_within_limits(
        s in settings(),
        seq in prop::collection::vec(inputs(), 1..120),
    ) {
        let limits = s.limits;
        let mut c = Controller::new(CraneParams::default(), s, 0.01).unwrap();
        let mut previous: Option<f64> = None;
        for (i, dt) in &seq {
            let o = c.step(i, *dt);
            prop_assert!(o.acceleration.is_finite());
            prop_assert!(o.acceleration.abs() <= limits.max_acceleration);
            for v in [o.frequency_hz, o.rigid_frequency_hz, o.sway_angle, o.anti_sway_acceleration,
                      o.delay, o.correction, o.filtered_mass] {
                prop_assert!(v.is_finite(), "{o:?}");
            }
            prop_assert!(o.correction.abs() <= limits.max_correction + 1e-12);
            // Speed: never accelerate further beyond the speed limit.
            let (lo, hi) = speed_window(&limits, i.trolley_velocity, *dt);
            prop_assert!(o.acceleration >= lo - 1e-12 && o.acceleration <= hi + 1e-12,
                "{} outside [{lo}, {hi}] at v = {}", o.acceleration, i.trolley_velocity);
            if i.trolley_velocity.is_finite() {
                if i.trolley_velocity >= limits.max_speed {
                    prop_assert!(o.acceleration <= 0.0);
                }
                if i.trolley_velocity <= -limits.max_speed {
                    prop_assert!(o.acceleration >= 0.0);
                }
            }
            // Jerk: while ACTIVE with a sane step and a velocity well inside the limit, the
            // command moves by at most max_jerk * dt per cycle.
            if let Some(p) = previous {
                let sane = dt.is_finite() && *dt > 0.0
                    && i.trolley_velocity.abs() < 0.5 * limits.max_speed;
                if o.mode == Mode::Active && sane {
                    prop_assert!((o.acceleration - p).abs() <= limits.max_jerk * dt + 1e-9,
                        "jerk: {p} -> {}", o.acceleration);
                }
            }
            previous = (o.mode == Mode::Active).then_some(o.acceleration);
        }
    }
}
