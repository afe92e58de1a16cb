//! Speed of the physics: Eq. 47 (every control cycle; as published and on the stretched
//! ropes, and the whole modal data the controller takes each cycle), one nonlinear-model step
//! (the simulator's inner loop) and the whole `antisway study` computation.
//!
//! Baselines measured in the same run: Eq. 1 (the cheapest formula), the paper's expanded
//! Eq. 47 and the 3x3 nalgebra eigen solve (what Eq. 47 replaces).
//!
//! `cargo bench --bench model -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use antisway::model::linear::{eigenvalues, paper_eq47_omega_sq};
use antisway::model::{
    elastic_omega_sq, rigid_omega_sq, stretched_elastic_omega_sq, stretched_length, sway_mode,
    CraneParams, FrequencyModel, Hoist, NonlinearModel, Trolley,
};
use antisway::study::{paper_cases, run_case, StudySettings};
use criterion::{criterion_group, criterion_main, Criterion};
use rayon::prelude::*;

fn frequency(c: &mut Criterion) {
    let p = CraneParams::default();
    let mut g = c.benchmark_group("frequency");
    g.bench_function("eq47_stable", |b| {
        b.iter(|| elastic_omega_sq(black_box(&p), black_box(25.0), black_box(30e3)))
    });
    g.bench_function("eq47_stretched", |b| {
        b.iter(|| stretched_elastic_omega_sq(black_box(&p), black_box(25.0), black_box(30e3)))
    });
    g.bench_function("stretched_length_newton", |b| {
        b.iter(|| stretched_length(black_box(&p), black_box(25.0), black_box(30e3)))
    });
    g.bench_function("sway_mode_elastic", |b| {
        b.iter(|| {
            sway_mode(
                black_box(&p),
                black_box(FrequencyModel::Elastic),
                black_box(25.0),
                black_box(30e3),
            )
        })
    });
    g.bench_function("eq47_paper_expanded", |b| {
        b.iter(|| paper_eq47_omega_sq(black_box(&p), black_box(25.0), black_box(30e3)))
    });
    g.bench_function("eq1_rigid", |b| {
        b.iter(|| rigid_omega_sq(black_box(&p), black_box(25.0)))
    });
    g.bench_function("eigen_3x3_nalgebra", |b| {
        b.iter(|| eigenvalues(black_box(&p), black_box(25.0), black_box(30e3)))
    });
    g.finish();
}

fn nonlinear_step(c: &mut Criterion) {
    let m = NonlinearModel::new(CraneParams::default(), 30e3).unwrap();
    let mut s = m.displaced(0.0, 25.0, 0.03, 0.0);
    let trolley = Trolley {
        position: 0.0,
        velocity: 0.5,
        acceleration: 0.1,
    };
    c.bench_function("nonlinear/rk4_step", |b| {
        b.iter(|| {
            m.step(
                black_box(&mut s),
                black_box(trolley),
                black_box(Hoist::fixed(25.0)),
                black_box(0.005),
            )
        })
    });
}

fn study(c: &mut Criterion) {
    let p = CraneParams::default();
    let settings = StudySettings::default();
    let cases = paper_cases();
    let mut g = c.benchmark_group("study");
    g.sample_size(10);
    g.bench_function("all_18_cases_900s_parallel", |b| {
        b.iter(|| {
            cases
                .par_iter()
                .map(|c| run_case(&p, *c, &settings).map(|r| r.sway_sim_hz))
                .collect::<Result<Vec<_>, _>>()
                .unwrap()
        })
    });
    g.bench_function("one_case_900s", |b| {
        b.iter(|| run_case(&p, black_box(cases[0]), &settings).unwrap())
    });
    g.finish();
}

criterion_group!(benches, frequency, nonlinear_step, study);
criterion_main!(benches);
