//! How fast the simulated PLC can run: one second of crane time (1000 physics steps of the
//! nonlinear plant + 100 PLC scans refreshing the register image) on the container cycle.
//! The ratio "1 s / median" is the largest `--speed` one core sustains.
//!
//! Baseline in the same run: the same 1000 physics steps without the PLC scans.

use antisway::plc::RegisterMap;
use antisway::settings::SimSettings;
use antisway::sim::simulated_plc::scenario_for;
use antisway::sim::{Plant, SimulatedPlc};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let settings = SimSettings::default();
    let scenario = scenario_for(&settings).unwrap();
    let mut g = c.benchmark_group("sim");
    let mut plc = SimulatedPlc::new(&scenario, &RegisterMap::default(), &settings).unwrap();
    let mut image = plc.new_image();
    g.bench_function("plc_1s_crane_time", |b| {
        b.iter(|| plc.run_for(1.0, &mut image));
    });
    let mut plant = Plant::new(&scenario).unwrap();
    g.bench_function("plant_only_1s_crane_time", |b| {
        b.iter(|| {
            for _ in 0..1000 {
                let a = plant.measurements().operator_acceleration;
                plant.step(a, 1e-3);
            }
        });
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
