//! Commissioning on a crane that is not the default one (k = 0.6e6 N/m, J = 1.5 x the
//! default, rope-length encoder reading 0.8 m long): six moves recorded through the daemon
//! in SHADOW (its cycle core against the simulated PLC in the deterministic harness, each
//! cycle recorded by the flight recorder's `record_of`, written with the recorder's CSV
//! writer), then `antisway calibrate` on those files. Asserts:
//! - k within 20 %, J within 30 %, the encoder offset within 0.15 m of the truth, each
//!   within twice its reported standard error;
//! - the calibrated Eq. 47 period within 0.1 % of the true crane's at every recorded point
//!   and at 3 held-out points, and the model with its amplitude factors within 0.1 % of
//!   every recorded (large) swing;
//! - on a crane equal to the configured model: "no significant change", nothing written;
//! - the calibrated settings load as settings;
//! - the default controller's residual sway on that crane on the 9-point grid, before and
//!   after calibration (printed), meets the tender goal after.

use std::path::{Path, PathBuf};
use std::process::Command;

use antisway::calibrate::reference::factors;
use antisway::calibrate::{
    calibrate, free_sway_segments, measure, predicted_period, PeriodOptions, SegmentRules,
};
use antisway::daemon::recorder_writer::record_of;
use antisway::model::CraneParams;
use antisway::plc::{RegisterMap, Signal};
use antisway::recorder::{read_records, write_records, Record};
use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::score::{compute, Sample, ScoreSpec};
use antisway::sim::sim_config::apply_overrides;
use antisway::sim::Scenario;

const K: f64 = 0.6e6;
const OFFSET: f64 = 0.8;

fn true_crane() -> CraneParams {
    CraneParams {
        k: K,
        gyration_radius: CraneParams::default().gyration_radius * 1.5_f64.sqrt(),
        ..CraneParams::default()
    }
}

fn crane_section() -> String {
    crane_section_of(&true_crane())
}

fn crane_section_of(c: &CraneParams) -> String {
    format!(
        "\n[crane]\nk = {:?}\ngyration_radius = {:?}\n",
        c.k, c.gyration_radius
    )
}

/// A commissioning move: 1 s still, 20 m at up to 2 m/s and 0.5 m/s^2, then 80 s of free
/// sway, at rope length `l` (true) and mass `m`.
fn commissioning_scenario(l: f64, m: f64) -> Scenario {
    commissioning_scenario_on(l, m, &true_crane(), OFFSET, 7)
}

/// [`commissioning_scenario`] on crane `crane` with encoder offset `offset` and noise seed
/// `seed`.
fn commissioning_scenario_on(
    l: f64,
    m: f64,
    crane: &CraneParams,
    offset: f64,
    seed: u64,
) -> Scenario {
    let text = format!(
        "name = \"commissioning_{l}m_{m}kg\"\nseed = {seed}\n[payload]\nmass = {m:?}\n\
[hoist]\ninitial_length = {l:?}\nlength_encoder_offset = {offset:?}\n\
[sensor]\nnoise = 0.0005\nlatency = 0.02\nsample_period = 0.02\n[load_cell]\nnoise = 200.0\n\
[[operator.steps]]\nwait = 1.0\n[[operator.steps]]\ntravel = {{ distance = 20.0, speed = 2.0, acceleration = 0.5 }}\n\
[[operator.steps]]\nwait = 80.0\n{}",
        crane_section_of(crane)
    );
    let mut s = Scenario::from_toml_str(&text, "commissioning").unwrap();
    // The PLC drives these moves itself (SHADOW); recorded on the operator's acceleration
    // demand (a PLC speed ramp instead changes the swings' amplitudes, not the method).
    s.operator.interface = antisway::sim::scenario::OperatorInterface::Acceleration;
    s
}

/// Records a scenario through the daemon in SHADOW into `path`.
fn record(scenario: &Scenario, path: &Path, seconds: f64) -> Vec<Record> {
    let mut s = Settings::default();
    s.sim.control_word = 3; // enable + shadow: commissioning, the operator drives
    let scenario = apply_overrides(scenario.clone(), &s.sim);
    let mut h = Harness::with_scenario(&s, &scenario).unwrap();
    let mut records = Vec::new();
    while h.time() < seconds {
        let t = h.time();
        let report = h.cycle();
        records.push(record_of(t, &report));
    }
    let mut out = Vec::new();
    write_records(&mut out, "commissioning recording (test)", records.iter()).unwrap();
    std::fs::write(path, out).unwrap();
    records
}

fn grid_scenario(m: &str, l: &str) -> Scenario {
    let path = format!(
        "{}/config/scenarios/grid_{m}_{l}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).unwrap().replace(
        "[hoist]\n",
        &format!("[hoist]\nlength_encoder_offset = {OFFSET:?}\n"),
    ) + &crane_section();
    Scenario::from_toml_str(&text, "grid").unwrap()
}

/// Residual sway [m], transfer [s] and its bound [s] of the default controller (ACTIVE) with
/// `settings` on `scenario`, the PLC sending the raw (uncorrected) encoder reading.
fn score(settings: &Settings, scenario: &Scenario) -> (f64, f64, f64) {
    let mut s = settings.clone();
    s.sim.control_word = 1;
    let scenario = apply_overrides(scenario.clone(), &s.sim);
    let mut h = Harness::with_plc_map(&s, &scenario, &RegisterMap::default()).unwrap();
    let mut samples = Vec::new();
    while h.time() < 75.0 {
        h.cycle();
        let snap = h.snapshot();
        let t = snap.truth;
        samples.push(Sample {
            t: snap.time,
            trolley_position: t.trolley.position,
            trolley_velocity: t.trolley.velocity,
            command: snap.drive_command,
            operator_acceleration: snap.operator_demand,
            lateral_offset: t.lateral_offset,
            sway_angle: t.sway_angle,
            sway_angle_used: f64::NAN,
            frequency_hz: f64::NAN,
            cable_length: t.cable_length,
            mass: t.mass,
            operator_position: t.operator_position,
        });
    }
    let spec = ScoreSpec {
        move_start: 1.0,
        gust_end: None,
        stop_speed: 0.05,
        settle_band: 0.05,
        operator_move_time: 40.0 / 3.0 + 3.0 / 0.5,
    };
    let sc = compute(&samples, &spec);
    assert!(sc.window_complete, "run too short");
    let l = samples.last().map_or(f64::NAN, |x| x.cable_length);
    let m = samples.last().map_or(f64::NAN, |x| x.mass);
    let period = predicted_period(&true_crane(), 0.0, l, m);
    (
        sc.residual_sway,
        sc.transfer_time,
        spec.operator_move_time + 0.5 * period,
    )
}

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("calibrate");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn calibrate_recovers_the_period_and_the_goal_on_a_different_crane() {
    let dir = out_dir();
    let mut files = Vec::new();
    for &l in &[15.0, 25.0, 35.0] {
        for &m in &[20_000.0, 65_000.0] {
            let path = dir.join(format!("move_{l}m_{}t.csv", m / 1000.0));
            record(&commissioning_scenario(l, m), &path, 100.0);
            files.push(path);
        }
    }
    let out = dir.join("calibration.toml");
    let cmd = Command::new(env!("CARGO_BIN_EXE_antisway"))
        .arg("calibrate")
        .args(&files)
        .arg("--out")
        .arg(&out)
        .env_remove("ANTISWAY__CRANE__K")
        .current_dir(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&cmd.stdout);
    eprintln!("{stdout}{}", String::from_utf8_lossy(&cmd.stderr));
    assert!(cmd.status.success(), "calibrate failed");

    let after = antisway::settings::load(Some(&out)).unwrap().settings;
    let offset = -after
        .plc
        .map
        .spec(Signal::CableLength)
        .map_or(f64::NAN, |s| s.offset);

    // The library gives the same fit as the command, with its standard errors.
    let recs: Vec<(String, Vec<Record>)> = files
        .iter()
        .map(|f| (f.display().to_string(), read_records(f).unwrap()))
        .collect();
    let cal = calibrate(
        &CraneParams::default(),
        &recs,
        &SegmentRules::default(),
        0.005,
    )
    .unwrap();
    assert!((cal.fit.crane.k - after.crane.k).abs() <= 1.0);
    assert!((cal.fit.offset - offset).abs() <= 1e-9);
    assert!(
        cal.verdicts.iter().all(|v| v.changed()),
        "{:?}",
        cal.verdicts
    );
    let truth = true_crane();
    let f = &cal.fit;
    let j_ratio = (f.crane.gyration_radius / truth.gyration_radius).powi(2);
    // J = m rg^2: its relative standard error is twice rg's.
    let j_std = 2.0 * f.gyration_radius_std / f.crane.gyration_radius * j_ratio;
    eprintln!(
        "k {:.0} +- {:.0} N/m (true {K}, {:+.1} %), J {:.3} +- {:.3} x the true J (rg {:.4} +- {:.4} m, true {:.4}), offset {:.3} +- {:.3} m (true {OFFSET})",
        f.crane.k,
        f.k_std,
        (f.crane.k / K - 1.0) * 100.0,
        j_ratio,
        j_std,
        f.crane.gyration_radius,
        f.gyration_radius_std,
        truth.gyration_radius,
        f.offset,
        f.offset_std
    );
    assert!((f.crane.k / K - 1.0).abs() <= 0.2, "k {}", f.crane.k);
    assert!(
        (f.crane.k - K).abs() <= 2.0 * f.k_std,
        "k {} +- {}",
        f.crane.k,
        f.k_std
    );
    assert!((j_ratio - 1.0).abs() <= 0.3, "J ratio {j_ratio}");
    assert!(
        (j_ratio - 1.0).abs() <= 2.0 * j_std,
        "J ratio {j_ratio} +- {j_std}"
    );
    assert!((f.offset - OFFSET).abs() <= 0.15, "offset {}", f.offset);
    assert!(
        (f.offset - OFFSET).abs() <= 2.0 * f.offset_std,
        "offset {} +- {}",
        f.offset,
        f.offset_std
    );
    // The fitted model with its amplitude factors reproduces every recorded swing.
    for seg in &cal.segments {
        let (_, _, model, err) = cal.errors(seg);
        eprintln!(
            "{} {:.1} m {:.0} t, swing {:.0} mrad: measured {:.4} s, model with factors {model:.4} s ({:+.3} %)",
            seg.source.rsplit('/').next().unwrap_or(""),
            seg.cable_length,
            seg.mass / 1000.0,
            seg.sway.mean_square_amplitude.sqrt() * 1e3,
            seg.sway.period,
            err * 100.0
        );
        assert!(err.abs() <= 0.001, "{}: {:+.3} %", seg.source, err * 100.0);
    }

    // Every recorded point and three held out: the calibrated small-swing period (what the
    // controller uses) against the true crane's (its nonlinear model released at 5 mrad).
    let mut points: Vec<(f64, f64, PathBuf)> = Vec::new();
    for &l in &[15.0, 25.0, 35.0] {
        for &m in &[20_000.0, 65_000.0] {
            points.push((l, m, dir.join(format!("move_{l}m_{}t.csv", m / 1000.0))));
        }
    }
    // Held out: inside the recorded envelope (15..35 m, 20..65 t), where a commissioning
    // engineer calibrates. (Below the shortest recorded rope the fit extrapolates: 12 m,
    // 40 t is printed as well, not asserted; docs/commissioning.md gives the figure.)
    for &(l, m) in &[
        (20.0, 40_000.0),
        (30.0, 50_000.0),
        (18.0, 30_000.0),
        (12.0, 40_000.0),
    ] {
        let path = dir.join(format!("heldout_{l}m_{}t.csv", m / 1000.0));
        record(&commissioning_scenario(l, m), &path, 100.0);
        points.push((l, m, path));
    }
    let mut worst: f64 = 0.0;
    for (i, (l, m, path)) in points.iter().enumerate() {
        let records = read_records(path).unwrap();
        let segs = free_sway_segments(&records, &SegmentRules::default());
        assert_eq!(segs.len(), 1, "{}: {} segments", path.display(), segs.len());
        let seg = &segs[0];
        let opts = PeriodOptions {
            expected_period: 8.0,
            ..PeriodOptions::default()
        };
        let sway = measure(&seg.times, &seg.angles, &opts).unwrap();
        // The model after: the daemon's decoded length is reading + map offset.
        let model = predicted_period(&after.crane, 0.0, seg.cable_length - offset, seg.mass);
        let before = predicted_period(&CraneParams::default(), 0.0, seg.cable_length, seg.mass);
        // The true crane's Eq. 47 (what a perfect calibration gives the controller) and its
        // nonlinear small-swing period (printed: Eq. 47's own error).
        let eq47 = predicted_period(&truth, 0.0, *l, *m);
        let small = factors(&truth, 0.0, *l, *m, 0.005, 80.0).unwrap().sway * eq47;
        let err = (model - eq47) / eq47;
        let err_before = (before - eq47) / eq47;
        let kind = match i {
            0..6 => "recorded",
            6..9 => "held-out",
            _ => "extrapolated",
        };
        eprintln!(
            "{kind} {l} m {:.0} t: swing {:.0} mrad timed {:.4} s; true crane: small-swing {small:.4} s, Eq. 47 {eq47:.4} s; Eq. 47 before {before:.4} s ({:+.3} %), after {model:.4} s ({:+.3} %)",
            m / 1000.0,
            sway.mean_square_amplitude.sqrt() * 1e3,
            sway.period,
            err_before * 100.0,
            err * 100.0,
        );
        if i < 9 {
            worst = worst.max(err.abs());
        }
    }
    assert!(
        worst <= 0.001,
        "worst Eq. 47 period error after calibration {:.3} %",
        worst * 100.0
    );

    // The grid: before (default model on this crane) vs after (calibrated settings).
    let before = Settings::default();
    let mut failures = Vec::new();
    let (mut worst_blind_before, mut worst_blind_after) = (0.0_f64, 0.0_f64);
    eprintln!("grid on the k = 0.6e6 crane: residual [mm] / transfer [s] (bound)");
    for m in ["20t", "50t", "80t"] {
        for l in ["15m", "25m", "35m"] {
            let sc = grid_scenario(m, l);
            let (rb, tb, bound) = score(&before, &sc);
            let (ra, ta, _) = score(&after, &sc);
            eprintln!(
                "  {m} {l}: before {:5.0} mm {:5.2} s | after {:5.0} mm {:5.2} s (bound {bound:.2} s)",
                rb * 1e3,
                tb,
                ra * 1e3,
                ta
            );
            if ra > 0.05 || ta > bound {
                failures.push(format!("{m} {l}: {:.0} mm {ta:.2} s", ra * 1e3));
            }
            // Sensorless (the sway estimated from the model alone): where the model's error
            // shows most. Printed for docs/commissioning.md.
            let mut blind = sc.clone();
            blind.sensor.present = false;
            let (rbs, tbs, _) = score(&before, &blind);
            let (ras, tas, bound_s) = score(&after, &blind);
            worst_blind_before = worst_blind_before.max(rbs);
            worst_blind_after = worst_blind_after.max(ras);
            if ras > 0.05 || tas > bound_s {
                failures.push(format!(
                    "{m} {l} sensorless: {:.0} mm {tas:.2} s",
                    ras * 1e3
                ));
            }
            eprintln!(
                "  {m} {l} sensorless: before {:5.0} mm {tbs:5.2} s | after {:5.0} mm {tas:5.2} s",
                rbs * 1e3,
                ras * 1e3
            );
        }
    }
    assert!(
        failures.is_empty(),
        "after calibration, off the goal: {failures:?}"
    );
}

#[test]
fn calibrate_refuses_recordings_that_cannot_determine_the_model() {
    let dir = out_dir().join("refuse");
    std::fs::create_dir_all(&dir).unwrap();
    // One rope length only.
    let mut files = Vec::new();
    for &m in &[20_000.0, 65_000.0] {
        let path = dir.join(format!("one_length_{}t.csv", m / 1000.0));
        record(&commissioning_scenario(25.0, m), &path, 100.0);
        files.push(path);
    }
    let run = |files: &[PathBuf]| {
        Command::new(env!("CARGO_BIN_EXE_antisway"))
            .arg("calibrate")
            .args(files)
            .arg("--out")
            .arg(dir.join("never.toml"))
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let o = run(&files);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("rope length"), "{err}");
    // The refusal carries the segment table: what each free sway gave.
    assert!(
        err.contains("L_enc [m]") && err.contains("one_length_65t.csv"),
        "{err}"
    );

    // No sway sensor.
    let mut sc = commissioning_scenario(25.0, 20_000.0);
    sc.sensor.present = false;
    let path = dir.join("sensorless.csv");
    record(&sc, &path, 100.0);
    let o = run(&[path]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("sway sensor"), "{err}");
    assert!(!dir.join("never.toml").exists());
}

#[test]
fn calibrate_on_the_configured_crane_reports_no_significant_change() {
    // The crane is the default model, the encoder reads true: 20 m moves at 15/25/35 m x
    // 20/65 t, as in the commissioning above.
    let dir = out_dir().join("default_crane");
    std::fs::create_dir_all(&dir).unwrap();
    let mut files = Vec::new();
    for &l in &[15.0, 25.0, 35.0] {
        for &m in &[20_000.0, 65_000.0] {
            let path = dir.join(format!("move_{l}m_{}t.csv", m / 1000.0));
            record(
                &commissioning_scenario_on(l, m, &CraneParams::default(), 0.0, 11),
                &path,
                100.0,
            );
            files.push(path);
        }
    }
    let out = dir.join("never.toml");
    let _ = std::fs::remove_file(&out);
    let cmd = Command::new(env!("CARGO_BIN_EXE_antisway"))
        .arg("calibrate")
        .args(&files)
        .arg("--out")
        .arg(&out)
        .env_remove("ANTISWAY__CRANE__K")
        .current_dir(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&cmd.stdout);
    eprintln!("{stdout}{}", String::from_utf8_lossy(&cmd.stderr));
    assert!(cmd.status.success(), "calibrate failed");
    assert!(
        stdout.contains("no significant change: the recordings agree"),
        "{stdout}"
    );
    for name in ["k:", "gyration_radius:", "encoder offset:"] {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_default();
        assert!(
            line.contains("no significant change") || line.contains("not determined"),
            "{line}"
        );
    }
    assert!(!out.exists(), "a calibration file was written");
}
