//! `Controller::step` cost per cycle and the target-mode planner's cost per plan
//! (criterion). Baseline in the same run: one Eq. 47 evaluation, the cheapest thing the cycle
//! must do anyway.

use std::hint::black_box;

use antisway::control::feedforward::planner::{
    HoistForecast, PlanLimits, PlanStart, Planner, PlannerSettings,
};
use antisway::control::modal::Oscillator;
use antisway::control::Structure;
use antisway::control::{Controller, ControllerInputs, ControllerSettings, ShaperKind, SwaySource};
use antisway::model::sway_mode;
use antisway::model::SwayMode;
use antisway::model::{elastic_omega_sq, CraneParams, FrequencyModel};
use criterion::{criterion_group, criterion_main, Criterion};

fn inputs(k: usize) -> ControllerInputs {
    let t = k as f64 * 0.01;
    ControllerInputs {
        trolley_position: 10.0 + t.sin(),
        trolley_velocity: 1.5 + 0.1 * t.cos(),
        cable_length: 25.0 + 0.5 * (0.1 * t).sin(),
        mass: 50e3 + 300.0 * (7.0 * t).sin(),
        sway_angle: Some(0.02 * (0.6 * t).sin()),
        operator_acceleration: 0.5 * (0.2 * t).sin(),
        enable: true,
        shadow: false,
        ..ControllerInputs::default()
    }
}

fn bench(c: &mut Criterion) {
    let p = CraneParams::default();
    let mut g = c.benchmark_group("control");
    g.bench_function("eq47_baseline", |b| {
        let mut k = 0usize;
        b.iter(|| {
            k = k.wrapping_add(1);
            black_box(elastic_omega_sq(
                &p,
                black_box(25.0 + (k % 7) as f64),
                black_box(5e4),
            ))
        })
    });
    // The default (two-degree-of-freedom, UM-ZV + LQR) in joystick mode with the sensor and
    // sensorless, and the classic SSC on the whole sway for comparison.
    let variants = [
        (
            "step_default_joystick",
            Structure::TwoDof,
            ShaperKind::UmZv,
            SwaySource::Auto,
        ),
        (
            "step_default_sensorless",
            Structure::TwoDof,
            ShaperKind::UmZv,
            SwaySource::Estimate,
        ),
        (
            "step_classic_ssc",
            Structure::Classic,
            ShaperKind::None,
            SwaySource::Auto,
        ),
    ];
    for (name, structure, shaper, source) in variants {
        let settings = ControllerSettings {
            structure,
            shaper,
            sway_source: source,
            ..ControllerSettings::default()
        };
        let mut ctl = Controller::new(p, settings, 0.01).unwrap();
        let inp: Vec<ControllerInputs> = (0..1024).map(inputs).collect();
        for i in &inp {
            ctl.step(i, 0.01);
        }
        g.bench_function(name, |b| {
            let mut k = 0usize;
            b.iter(|| {
                k = (k + 1) & 1023;
                black_box(ctl.step(black_box(&inp[k]), 0.01))
            })
        });
    }
    plans(&mut g, &p);
    g.finish();
    bench_path(c);
}

/// One plan: from rest 40 m at 25 m / 50 t (the typical move); the same while hoisting
/// 15 -> 35 m at 1 m/s (a mode per 0.1 s of hoisting); a replan mid-acceleration (the sway
/// of the first pulse to cancel); a shaped stop from cruise.
fn plans(g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>, p: &CraneParams) {
    let p = *p;
    let mode = move |lo: f64| -> SwayMode { sway_mode(&p, FrequencyModel::Elastic, lo, 50e3) };
    let mut planner = Planner::new(PlannerSettings::default(), PlanLimits::default()).unwrap();
    let rest = PlanStart::at_rest(0.0, 25.0);
    g.bench_function("plan_40m_25m", |b| {
        b.iter(|| black_box(planner.plan(black_box(&rest), black_box(40.0), &mode)))
    });
    // The daemon's default: the move also made insensitive to a 1 % frequency error.
    let mut robust = Planner::new(
        PlannerSettings {
            frequency_robustness: 0.01,
            ..PlannerSettings::default()
        },
        PlanLimits::default(),
    )
    .unwrap();
    g.bench_function("plan_40m_25m_robust", |b| {
        b.iter(|| black_box(robust.plan(black_box(&rest), black_box(40.0), &mode)))
    });
    let hoisting = PlanStart {
        hoist: Some(HoistForecast::ramp(35.0, 1.0)),
        ..PlanStart::at_rest(0.0, 15.0)
    };
    g.bench_function("plan_40m_hoist_15_35", |b| {
        b.iter(|| black_box(planner.plan(black_box(&hoisting), black_box(40.0), &mode)))
    });
    g.bench_function("plan_40m_hoist_15_35_robust", |b| {
        b.iter(|| black_box(robust.plan(black_box(&hoisting), black_box(40.0), &mode)))
    });
    // 4 s into the 40 m move: between the two acceleration pulses, 1.5 m/s, 74 mrad of sway.
    let mid = PlanStart {
        trolley: antisway::control::feedforward::drive_model::LaggedTrolley {
            x: 3.2656,
            v: 1.5,
            a: 0.0,
        },
        command: 0.0,
        sway: Oscillator {
            phi: -0.07366,
            rate: -0.00899,
        },
        rope_length: 25.0,
        hoist: None,
    };
    g.bench_function("plan_replan_mid_acceleration", |b| {
        b.iter(|| black_box(planner.plan(black_box(&mid), black_box(30.0), &mode)))
    });
    let cruise = PlanStart {
        trolley: antisway::control::feedforward::drive_model::LaggedTrolley {
            x: 17.0,
            v: 3.0,
            a: 0.0,
        },
        ..PlanStart::at_rest(0.0, 25.0)
    };
    g.bench_function("shaped_stop_from_cruise", |b| {
        b.iter(|| black_box(planner.shaped_stop(black_box(&cruise), &mode)))
    });
}

/// Path mode's cost per plan: the search over release and lowering (a few dozen trolley
/// plans and predictions), against one trolley plan of the same move in the same group.
fn bench_path(c: &mut Criterion) {
    use antisway::control::path::{PathPlanner, PathRequest, PathSettings, Profile, Schedule};
    let settings = ControllerSettings::default();
    let params = CraneParams::default();
    // A hold 36 m of rope deep with a stack allowing 16 m in the way, 40 m move, 40 t.
    let bins: Vec<f64> = (0..64)
        .map(|i| {
            let x = -20.0 + 1.5 * (f64::from(i) + 0.5);
            if (18.0..24.0).contains(&x) {
                16.0
            } else {
                36.0
            }
        })
        .collect();
    let Ok(profile) = Profile::new(-20.0, 1.5, bins) else {
        return;
    };
    let Ok(mut path) = PathPlanner::new(PathSettings::default(), &settings, params) else {
        return;
    };
    let Ok(mut trolley) = antisway::control::law::two_dof::positioning_planner(&settings) else {
        return;
    };
    let req = PathRequest {
        start: 0.0,
        start_length: 34.0,
        target: 40.0,
        target_length: 34.0,
        mass: 40_000.0,
        sway_sensor: true,
    };
    let mode = move |l: f64| sway_mode(&params, FrequencyModel::Elastic, l, 40e3);
    let mut g = c.benchmark_group("path");
    g.bench_function("trolley_plan_baseline", |b| {
        b.iter(|| black_box(trolley.plan(black_box(&PlanStart::at_rest(0.0, 15.0)), 40.0, &mode)))
    });
    g.bench_function("path_plan_40m_over_a_stack", |b| {
        b.iter(|| black_box(path.plan(black_box(&req), &profile, Schedule::Overlapped)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
