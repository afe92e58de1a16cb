//! Monte-Carlo check of the calibration's reported uncertainties: cranes drawn over a
//! range of rope stiffness, payload inertia and encoder offset, each commissioned as in
//! `tests/offline/ops/calibration.rs` (20 m moves at 15/25/35 m x 20/65 t, recorded through the daemon's
//! cycle core in SHADOW with the flight recorder's `record_of`, its own noise seed), then
//! calibrated. Counts how often the truth lies within 1 and 2 reported standard errors of
//! the fit with every parameter free, over the cranes where the parameter was determined
//! (standard error within the calibration's limits; J needs a rotation line).
//!
//! `CALIBRATE_MC_RUNS` sets the number of cranes (default 2, sized for a debug
//! build in CI; docs/commissioning.md quotes a 40-crane run:
//! `CALIBRATE_MC_RUNS=40 cargo test --release --test offline calibration_coverage -- --nocapture`).

use antisway::calibrate::{calibrate, SegmentRules, Verdict};
use antisway::daemon::recorder_writer::record_of;
use antisway::model::CraneParams;
use antisway::recorder::Record;
use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::sim_config::apply_overrides;
use antisway::sim::Scenario;

/// A commissioning move (as in `tests/offline/ops/calibration.rs`) on `crane`, in memory.
fn record(l: f64, m: f64, crane: &CraneParams, offset: f64, seed: u64) -> Vec<Record> {
    let text = format!(
        "name = \"mc\"\nseed = {seed}\n[payload]\nmass = {m:?}\n\
[hoist]\ninitial_length = {l:?}\nlength_encoder_offset = {offset:?}\n\
[sensor]\nnoise = 0.0005\nlatency = 0.02\nsample_period = 0.02\n[load_cell]\nnoise = 200.0\n\
[[operator.steps]]\nwait = 1.0\n[[operator.steps]]\ntravel = {{ distance = 20.0, speed = 2.0, acceleration = 0.5 }}\n\
[[operator.steps]]\nwait = 80.0\n\
[crane]\nk = {:?}\ngyration_radius = {:?}\n",
        crane.k, crane.gyration_radius
    );
    let mut s = Scenario::from_toml_str(&text, "mc").unwrap();
    s.operator.interface = antisway::sim::scenario::OperatorInterface::Acceleration;
    let mut settings = Settings::default();
    settings.sim.control_word = 3;
    let s = apply_overrides(s, &settings.sim);
    let mut h = Harness::with_scenario(&settings, &s).unwrap();
    let mut records = Vec::new();
    while h.time() < 100.0 {
        let t = h.time();
        let report = h.cycle();
        records.push(record_of(t, &report));
    }
    records
}

/// A deterministic number in [0, 1) from `i` and `j` (splitmix64).
fn unit(i: u64, j: u64) -> f64 {
    let mut z = i
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(j.wrapping_mul(0xBF58_476D_1CE4_E5B9))
        .wrapping_add(0x94D0_49BB_1331_11EB);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn reported_uncertainties_cover_the_truth() {
    let runs: u64 = std::env::var("CALIBRATE_MC_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    let base = CraneParams::default();
    // z per run for k, rg, offset (NaN: not determined).
    let mut z: Vec<[f64; 3]> = Vec::new();
    for i in 0..runs {
        let crane = CraneParams {
            k: 1e6 * (0.5 + 1.0 * unit(i, 1)),
            gyration_radius: base.gyration_radius * (0.7 + 0.9 * unit(i, 2)).sqrt(),
            ..base
        };
        let offset = -1.0 + 2.0 * unit(i, 3);
        let mut recs = Vec::new();
        for &l in &[15.0, 25.0, 35.0] {
            for &m in &[20_000.0, 65_000.0] {
                let name = format!("crane {i} {l} m {} t", m / 1000.0);
                recs.push((name, record(l, m, &crane, offset, 1000 + i)));
            }
        }
        let cal = calibrate(&base, &recs, &SegmentRules::default(), 0.005).unwrap();
        let f = &cal.full;
        let determined = |i: usize| !matches!(cal.verdicts[i], Verdict::NotDetermined { .. });
        let raw = [
            (f.crane.k - crane.k) / f.k_std,
            (f.crane.gyration_radius - crane.gyration_radius) / f.gyration_radius_std,
            (f.offset - offset) / f.offset_std,
        ];
        let zi: [f64; 3] = std::array::from_fn(|i| if determined(i) { raw[i] } else { f64::NAN });
        eprintln!(
            "crane {i}: k {:.0} fitted {:.0} +- {:.0} ({:+.2} sigma); rg {:.4} fitted {:.4} +- {:.4} ({:+.2} sigma); offset {:+.3} fitted {:+.3} +- {:.3} ({:+.2} sigma); {} rotation line(s)",
            crane.k,
            f.crane.k,
            f.k_std,
            zi[0],
            crane.gyration_radius,
            f.crane.gyration_radius,
            f.gyration_radius_std,
            zi[1],
            offset,
            f.offset,
            f.offset_std,
            zi[2],
            f.rotation_points
        );
        if zi.iter().any(|v| v.abs() > 3.0) {
            eprintln!("{}", cal.table());
        }
        z.push(zi);
    }
    let mut failures = Vec::new();
    for (p, name) in ["k", "gyration radius", "offset"].iter().enumerate() {
        let det: Vec<f64> = z.iter().map(|r| r[p]).filter(|v| !v.is_nan()).collect();
        let n = det.len() as f64;
        eprintln!("{name}: determined on {n} of {} cranes", z.len());
        let within = |s: f64| det.iter().filter(|v| v.abs() <= s).count() as f64 / n.max(1.0);
        let worst = det
            .iter()
            .fold(0.0_f64, |w, v| if v.abs() <= w { w } else { v.abs() });
        eprintln!(
            "{name}: truth within 1 sigma in {:.0} %, within 2 sigma in {:.0} % of {n} cranes; worst {worst:.2} sigma",
            within(1.0) * 100.0,
            within(2.0) * 100.0
        );
        // Any crane: never beyond 4 sigma (NaN fails too). Enough cranes: the 1-sigma
        // band holds the truth at least half the time, the 2-sigma band 85 %.
        if worst.is_nan() || worst > 4.0 {
            failures.push(format!("{name}: {worst:.2} sigma"));
        }
        if n >= 10.0 && (within(1.0) < 0.5 || within(2.0) < 0.85) {
            failures.push(format!(
                "{name}: coverage {:.2} / {:.2}",
                within(1.0),
                within(2.0)
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
