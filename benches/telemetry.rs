//! Cost of telemetry on the control path: the per-cycle metric update against a floor of the
//! same number of bare atomic stores, plus a full `/metrics` encode (the scrape, off the
//! control path).
//!
//! cargo bench --bench telemetry

use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use antisway::control::io::Mode;
use antisway::telemetry::{CycleSample, Metrics, ModbusErrorKind, ModbusOp, Notifier, Readiness};
use criterion::{criterion_group, criterion_main, Criterion};

fn sample(i: u64) -> CycleSample {
    let x = (i % 1000) as f64 * 1e-3;
    CycleSample {
        duration: Duration::from_micros(200 + i % 500),
        trolley_position: 10.0 + x,
        trolley_velocity: 1.2 + x,
        hoist_length: 25.0,
        mass: 30_000.0,
        operator_demand: 0.5,
        command: 0.4 + x,
        sway_angle: 0.01 * x,
        frequency_hz: 0.0991,
        rigid_frequency_hz: 0.0997,
        mode: Mode::Active,
    }
}

fn per_cycle(c: &mut Criterion) {
    let m = Metrics::new(Duration::from_millis(10)).unwrap();
    let health = Readiness::new(Duration::from_millis(100));
    let notifier = Notifier::disabled();
    let mut g = c.benchmark_group("per_cycle");

    // Floor: the 13 gauge/counter words observe_cycle writes, as bare relaxed atomics.
    let cells: Vec<AtomicU64> = (0..13).map(|_| AtomicU64::new(0)).collect();
    let mut i = 0u64;
    g.bench_function("baseline_13_atomic_stores", |b| {
        b.iter(|| {
            i += 1;
            let s = sample(i);
            for (k, cell) in cells.iter().enumerate() {
                cell.store((s.command + k as f64).to_bits(), Ordering::Relaxed);
            }
            black_box(&cells);
        })
    });

    let mut i = 0u64;
    g.bench_function("observe_cycle", |b| {
        b.iter(|| {
            i += 1;
            m.observe_cycle(black_box(&sample(i)));
        })
    });

    // What the daemon does every cycle: 2 requests, observe, health, paced watchdog.
    let mut i = 0u64;
    g.bench_function("full_cycle_telemetry", |b| {
        b.iter(|| {
            i += 1;
            m.modbus_request(ModbusOp::Read);
            m.modbus_request(ModbusOp::Write);
            m.observe_cycle(black_box(&sample(i)));
            health.set_plc_connected(true);
            health.set_mode(Mode::Active);
            health.cycle_completed_at(Instant::now());
            black_box(notifier.watchdog().ok());
        })
    });

    g.bench_function("modbus_error_counter", |b| {
        b.iter(|| m.modbus_error(black_box(ModbusErrorKind::Timeout)))
    });
    g.bench_function("fault_by_reason_label", |b| {
        b.iter(|| m.fault(black_box("plc_unreachable")))
    });
    g.finish();

    let mut g = c.benchmark_group("scrape");
    g.bench_function("encode", |b| b.iter(|| black_box(m.encode())));
    g.finish();
}

criterion_group!(benches, per_cycle);
criterion_main!(benches);
