//! `Controller::step` cost per cycle (criterion). Baseline in the same run: one Eq. 47
//! evaluation, the cheapest thing the cycle must do anyway.

use std::hint::black_box;

use antisway::control::{Controller, ControllerInputs, ControllerSettings, ShaperKind, SwaySource};
use antisway::model::{elastic_omega_sq, CraneParams};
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
    let variants = [
        ("step_ssc_sensor", ShaperKind::None, SwaySource::Sensor),
        (
            "step_ssc_sensorless",
            ShaperKind::None,
            SwaySource::Estimate,
        ),
        ("step_ssc_zvd", ShaperKind::Zvd, SwaySource::Auto),
    ];
    for (name, shaper, source) in variants {
        let settings = ControllerSettings {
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
