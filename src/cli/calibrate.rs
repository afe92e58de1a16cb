//! `antisway calibrate FILE...`: fit the crane's rope stiffness k, payload radius of
//! gyration and rope-length encoder offset to the free sways in flight recordings, print
//! measured vs model periods before and after, and write the calibrated settings.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use antisway::calibrate::{
    calibrate, drop_implausible, Calibration, Dropped, SegmentRules, Verdict,
};
use antisway::model::CraneParams;
use antisway::plc::{PhysicalLimits, RegisterMap, Signal};
use antisway::recorder::{read_records_limited, ReadLimits};

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Recordings (CSV from the flight recorder: `recorder.continuous = true`, or dumps).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Settings the crane ran with (the model before calibration, the register map).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Where to write the calibrated settings (a TOML with `[crane]` and `[plc.map]`).
    #[arg(long, value_name = "FILE", default_value = "calibration.toml")]
    pub out: PathBuf,
    /// Smallest sway amplitude worth timing [mrad].
    #[arg(long, default_value_t = 5.0)]
    pub min_amplitude_mrad: f64,
    /// Shortest free-sway stretch used [s].
    #[arg(long, default_value_t = 20.0)]
    pub min_duration: f64,
    /// Most records read from all the files together (memory: about 112 bytes each; the
    /// default, 4 million, is 11 hours at 100 Hz, about 450 MB).
    #[arg(long, default_value_t = ReadLimits::default().max_records)]
    pub max_records: usize,
}

#[derive(Serialize)]
struct PlcOut {
    map: RegisterMap,
}

#[derive(Serialize)]
struct CalibrationFile {
    crane: CraneParams,
    plc: PlcOut,
}

pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    let loaded = super::check_config::load(args.config.as_deref())?;
    let settings = loaded.settings;
    check_out(&args.out)?;
    // Rows the daemon's input validator would have refused are dropped and counted (the
    // same rules: `PhysicalLimits::plausible`).
    let limits = PhysicalLimits::for_settings(&settings);
    let mut recordings = Vec::new();
    let mut budget = args.max_records;
    for f in &args.files {
        let mut records = read_records_limited(
            f,
            ReadLimits {
                max_records: budget,
            },
        )
        .map_err(|e| super::UsageError(e.to_string()))?;
        budget = budget.saturating_sub(records.len());
        let dropped = drop_implausible(&limits, &mut records);
        println!("{}", dropped_line(&f.display().to_string(), &dropped));
        recordings.push((f.display().to_string(), records));
    }
    let rules = SegmentRules {
        min_duration: args.min_duration,
        ..SegmentRules::default()
    };
    let cal = calibrate(
        &settings.crane,
        &recordings,
        &rules,
        args.min_amplitude_mrad / 1000.0,
    )
    .map_err(|e| super::UsageError(format!("cannot calibrate: {e}")))?;
    print!("{}", report(&cal));
    if cal.no_significant_change() {
        println!(
            "no significant change: the recordings agree with the configured model within their uncertainty (2 sigma); nothing written to {}",
            args.out.display()
        );
        return Ok(());
    }
    let mut map = settings.plc.map.clone();
    for signal in [Signal::CableLength, Signal::HoistTarget] {
        if let Some(spec) = map.spec_mut(signal).as_mut() {
            spec.offset -= cal.fit.offset;
        }
    }
    let file = CalibrationFile {
        crane: cal.fit.crane,
        plc: PlcOut { map },
    };
    let body = toml::to_string_pretty(&file).context("cannot format the calibration")?;
    let header = format!(
        "# antisway calibration from {} free-sway segment(s) in {} file(s).\n\
# {}\n# {}\n# {}\n\
# (the offset folded into plc.map.cable_length.offset and plc.map.hoist_target.offset).\n\
# RMS period error after the fit: {:.3} %.\n\
# Replace the [crane] and [plc.map] sections of the crane's settings file with these\n\
# (a [plc.map] replaces the whole map, so it is written out in full), then\n\
#     antisway check-config --config <the settings file>\n\n",
        cal.segments.len(),
        args.files.len(),
        verdict_line(&cal, 0),
        verdict_line(&cal, 1),
        verdict_line(&cal, 2),
        cal.fit.rms_error * 100.0
    );
    std::fs::write(&args.out, format!("{header}{body}")).map_err(|e| {
        super::UsageError(format!("cannot write --out {}: {e}", args.out.display()))
    })?;
    println!("calibrated settings written to {}", args.out.display());
    Ok(())
}

/// `--out` must be a file we can create in an existing directory: checked before the
/// (possibly long) fit, exit 2 like every other bad argument.
fn check_out(out: &std::path::Path) -> anyhow::Result<()> {
    let bad =
        |why: String| super::UsageError(format!("cannot write --out {}: {why}", out.display()));
    if out.is_dir() {
        return Err(bad("it is a directory".into()).into());
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    };
    if !parent.is_dir() {
        return Err(bad(format!("{} is not a directory", parent.display())).into());
    }
    Ok(())
}

/// The report line of one recording's rows dropped by the plausibility rules.
fn dropped_line(file: &str, d: &Dropped) -> String {
    if d.total() == 0 {
        return format!(
            "{}: {} rows, none outside the daemon's plausibility rules",
            short(file),
            d.kept
        );
    }
    let parts: Vec<String> = d
        .by_signal
        .iter()
        .map(|(reason, n)| format!("{n} {}", reason.name()))
        .collect();
    format!(
        "{}: {} rows kept, {} dropped outside the daemon's plausibility rules ({})",
        short(file),
        d.kept,
        d.total(),
        parts.join(", ")
    )
}

/// One parameter's outcome, in words.
fn verdict_line(cal: &Calibration, i: usize) -> String {
    let (name, before, after, std, unit) = match i {
        0 => ("k", cal.before.k, cal.fit.crane.k, cal.fit.k_std, "N/m"),
        1 => (
            "gyration_radius",
            cal.before.gyration_radius,
            cal.fit.crane.gyration_radius,
            cal.fit.gyration_radius_std,
            "m",
        ),
        _ => (
            "encoder offset",
            0.0,
            cal.fit.offset,
            cal.fit.offset_std,
            "m",
        ),
    };
    let fmt = |v: f64| {
        if i == 0 {
            format!("{v:.0}")
        } else {
            format!("{v:.4}")
        }
    };
    match cal.verdicts[i] {
        Verdict::Changed { z } => format!(
            "{name}: {} -> {} +- {} {unit} (1 sigma; {z:+.1} sigma): changed",
            fmt(before),
            fmt(after),
            fmt(std)
        ),
        Verdict::NotSignificant { value, std, z } => format!(
            "{name}: fitted {} +- {} {unit} ({z:+.1} sigma from {}): no significant change, {} kept",
            fmt(value),
            fmt(std),
            fmt(before),
            fmt(before)
        ),
        Verdict::NotDetermined { value, std } => format!(
            "{name}: not determined by these recordings (fitted {} +- {} {unit}): {} kept",
            fmt(value),
            fmt(std),
            fmt(before)
        ),
        Verdict::NotFitted => format!(
            "{name}: not fitted (loads within 25 % of each other: record a second, different load): {} kept",
            fmt(before)
        ),
    }
}

fn report(cal: &Calibration) -> String {
    let mut s = cal.table();
    let f = &cal.full;
    let sv: Vec<String> = f
        .singular_values
        .iter()
        .filter(|v| v.is_finite())
        .map(|v| format!("{v:.3e}"))
        .collect();
    s.push_str(&format!(
        "\nall free: k {:.0} +- {:.0} N/m, gyration_radius {:.4} +- {:.4} m, encoder offset {:+.3} +- {:.3} m; {} rotation-mode period(s); chi2/dof {:.2}; singular values {}\n",
        f.crane.k,
        f.k_std,
        f.crane.gyration_radius,
        f.gyration_radius_std,
        f.offset,
        f.offset_std,
        f.rotation_points,
        f.reduced_chi2,
        sv.join(" : ")
    ));
    for i in 0..3 {
        s.push_str(&verdict_line(cal, i));
        s.push('\n');
    }
    s.push_str(&format!(
        "RMS period error: {:.3} % after the fit ({} iterations)\n",
        cal.fit.rms_error * 100.0,
        cal.fit.iterations
    ));
    s
}

fn short(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}
