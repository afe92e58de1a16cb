//! Unit tests of `controller` (the module's private items through `super::*`).

use super::*;
use crate::control::settings::ShaperKind;

fn inputs() -> ControllerInputs {
    ControllerInputs {
        trolley_position: 0.0,
        trolley_velocity: 0.0,
        cable_length: 25.0,
        mass: 50e3,
        sway_angle: None,
        operator_acceleration: 0.0,
        enable: true,
        shadow: false,
        ..ControllerInputs::default()
    }
}

#[test]
fn builds_with_defaults_and_reports_eq47() {
    let mut c =
        Controller::new(CraneParams::default(), ControllerSettings::default(), 0.01).unwrap();
    let out = c.step(&inputs(), 0.01);
    assert_eq!(out.mode, Mode::Active);
    assert!(
        (out.frequency_hz - 0.1).abs() < 0.005,
        "{}",
        out.frequency_hz
    );
    assert!(out.rigid_frequency_hz > out.frequency_hz);
    assert_eq!(out.acceleration, 0.0);
}

#[test]
fn bad_settings_and_cycle_are_rejected() {
    let s = ControllerSettings {
        gain: 1.3,
        ..ControllerSettings::default()
    };
    let e = Controller::new(CraneParams::default(), s, 0.01).unwrap_err();
    assert!(e.to_string().contains("controller.gain"), "{e}");
    let e =
        Controller::new(CraneParams::default(), ControllerSettings::default(), 0.0).unwrap_err();
    assert!(matches!(e, ControlError::CyclePeriod(_)));
    let s = ControllerSettings {
        cable_length_min: 1.0,
        ..ControllerSettings::default()
    };
    assert!(matches!(
        Controller::new(CraneParams::default(), s, 0.01),
        Err(ControlError::CableRangeBelowReeving { .. })
    ));
}

#[test]
fn nan_input_faults_in_bypass_and_recovers() {
    let mut c =
        Controller::new(CraneParams::default(), ControllerSettings::default(), 0.01).unwrap();
    c.step(&inputs(), 0.01);
    let bad = ControllerInputs {
        trolley_position: f64::NAN,
        operator_acceleration: 0.3,
        ..inputs()
    };
    let out = c.step(&bad, 0.01);
    assert_eq!(out.mode, Mode::Fault);
    assert_eq!(out.fault, Some(FaultReason::NonFiniteInput));
    assert_eq!(out.acceleration, 0.3, "bypass: the operator demand");
    // No recovery time of its own: the next step it can compute is not FAULT (the hold-off
    // before the crane is driven again is the daemon's supervisor's, `cycle.recovery_ms`).
    let next = c.step(&inputs(), 0.01);
    assert_eq!(next.mode, Mode::Active);
    assert!(next.fault.is_none());
}

fn classic() -> ControllerSettings {
    ControllerSettings {
        structure: Structure::Classic,
        shaper: ShaperKind::None,
        ..ControllerSettings::default()
    }
}

#[test]
fn shadow_commands_the_demand_and_publishes_the_anti_sway_command() {
    let mut c = Controller::new(CraneParams::default(), classic(), 0.01).unwrap();
    let mut last = None;
    for k in 0..300 {
        let i = ControllerInputs {
            shadow: true,
            operator_acceleration: 0.3,
            trolley_velocity: 0.003 * k as f64,
            sway_angle: Some(0.02),
            ..inputs()
        };
        last = Some(c.step(&i, 0.01));
    }
    let o = last.unwrap();
    assert_eq!(o.mode, Mode::Shadow);
    assert!(o.status.shadow && !o.status.active);
    assert_eq!(o.acceleration, 0.3);
    assert!(o.correction.abs() > 0.05, "the law runs in shadow: {o:?}");
    assert!(o.anti_sway_acceleration != 0.3);
}

#[test]
fn sensor_only_without_a_sensor_flags_and_fades_the_feedback() {
    let s = ControllerSettings {
        sway_source: crate::control::SwaySource::Sensor,
        ..classic()
    };
    let mut c = Controller::new(CraneParams::default(), s, 0.01).unwrap();
    // A real sensor's reading is never bit-identical for seconds (the sway monitor
    // rejects a frozen one): 0.1 mrad of noise on it.
    let noisy = |k: usize| Some(0.02 + if k % 2 == 0 { 1e-4 } else { -1e-4 });
    for k in 0..300 {
        c.step(
            &ControllerInputs {
                sway_angle: noisy(k),
                ..inputs()
            },
            0.01,
        );
    }
    let with = c.step(
        &ControllerInputs {
            sway_angle: noisy(300),
            ..inputs()
        },
        0.01,
    );
    assert!(with.correction.abs() > 0.05 && !with.status.no_sway_source);
    let mut o = with;
    for _ in 0..200 {
        o = c.step(
            &ControllerInputs {
                sway_angle: Some(f64::NAN),
                ..inputs()
            },
            0.01,
        );
        assert!(o.status.no_sway_source && o.fault.is_none());
    }
    assert_eq!(o.correction, 0.0, "faded out after the transfer time");
    assert_eq!(o.mode, Mode::Active);
}
