//! `antisway calibrate FILE...`: fit the crane's rope stiffness k, payload radius of
//! gyration and rope-length encoder offset to the free sways in flight recordings, print
//! measured vs model periods before and after, and write the calibrated settings.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use antisway::calibrate::{calibrate, drop_implausible, Calibration, Dropped, SegmentRules};
use antisway::daemon::validate::PhysicalLimits;
use antisway::model::CraneParams;
use antisway::plc::{RegisterMap, Signal};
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
    print!("{}", table(&cal));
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
# k = {:.0} +- {:.0} N/m, gyration_radius = {:.4} +- {:.4} m, encoder offset {:+.3} +- {:.3} m\n\
# (folded into plc.map.cable_length.offset and plc.map.hoist_target.offset).\n\
# RMS period error after the fit: {:.3} %.\n\
# Replace the [crane] and [plc.map] sections of the crane's settings file with these\n\
# (a [plc.map] replaces the whole map, so it is written out in full), then\n\
#     antisway check-config --config <the settings file>\n\n",
        cal.segments.len(),
        args.files.len(),
        cal.fit.crane.k,
        cal.fit.k_std,
        cal.fit.crane.gyration_radius,
        cal.fit.gyration_radius_std,
        cal.fit.offset,
        cal.fit.offset_std,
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

fn table(cal: &Calibration) -> String {
    let mut s = String::new();
    s.push_str(
        "segment                                   L_enc [m]  mass [t]  T_meas [s]        zeta     T_before [s]  err       T_after [s]  err\n",
    );
    for seg in &cal.segments {
        let (before, eb, after, ea) = cal.errors(seg);
        let name = format!("{} {:.0}-{:.0} s", short(&seg.source), seg.start, seg.end);
        s.push_str(&format!(
            "{name:<40}  {:>9.3}  {:>8.2}  {:>7.4} +- {:.4}  {:>6.4}   {:>8.4}   {:>+7.3} %   {:>8.4}   {:>+7.3} %\n",
            seg.cable_length,
            seg.mass / 1000.0,
            seg.sway.period,
            seg.sway.period_std,
            seg.sway.damping,
            before,
            eb * 100.0,
            after,
            ea * 100.0
        ));
    }
    for r in &cal.rejected {
        s.push_str(&format!(
            "not used: {} {:.0}-{:.0} s: {}\n",
            short(&r.source),
            r.start,
            r.end,
            r.reason
        ));
    }
    let f = &cal.fit;
    s.push_str("\nparameter              before          after           +- (1 sigma)\n");
    if f.k_fitted {
        s.push_str(&format!(
            "k [N/m]                {:<15.0} {:<15.0} {:.0}\n",
            cal.before.k, f.crane.k, f.k_std
        ));
    } else {
        s.push_str(&format!(
            "k [N/m]                {:<15.0} {:<15.0} held (loads within 25 % of each other: record a second, different load to fit k)\n",
            cal.before.k, f.crane.k
        ));
    }
    s.push_str(&format!(
        "gyration_radius [m]    {:<15.4} {:<15.4} {:.4}\n",
        cal.before.gyration_radius, f.crane.gyration_radius, f.gyration_radius_std
    ));
    s.push_str(&format!(
        "encoder offset [m]     {:<15.3} {:<+15.3} {:.3}\n",
        0.0, f.offset, f.offset_std
    ));
    s.push_str(&format!(
        "RMS period error: {:.3} % after the fit ({} iterations)\n",
        f.rms_error * 100.0,
        f.iterations
    ));
    s
}

fn short(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}
