//! `antisway simulate --scenario FILE [--variants LIST] [--out DIR]`: offline closed-loop runs
//! of the controller variants on the nonlinear model, a metrics table on stdout and, with
//! `--out`, per-variant CSV time series, a metrics CSV and SVG time plots.
//!
//! Matrix and robustness runs change single scenario keys from the command line
//! (`--load-cell-error 0,20,-20 --mode target --sensorless --drive-lag 0.2 ...`): every
//! scenario is run once per load-cell error, each case named with its overrides
//! (`grid_50t_25m_lc+20_target`). `--json` prints every case x variant with all metrics
//! for scripts; `--markdown` the same tables as Markdown for the docs.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use rayon::prelude::*;
use serde::Serialize;

use antisway::control::ControllerSettings;
use antisway::plot::{self, Chart, Series};
use antisway::sim::closed_loop::Run;
use antisway::sim::score::{Sample, Score, TargetScore};
use antisway::sim::variant::{run_variant_with, Variant};
use antisway::sim::{ProgramMode, Scenario, ScenarioError, ScenarioOverrides, TravelMode};

use super::UsageError;

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Scenario file (TOML), e.g. config/scenarios/grid_80t_15m.toml. Repeat the option
    /// to run several scenarios.
    #[arg(long, required = true)]
    pub scenario: Vec<PathBuf>,
    /// Comma-separated controller variants, or "all".
    #[arg(long, default_value = "all")]
    pub variants: String,
    /// Directory for CSV time series, the metrics CSV and SVG plots.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Controller settings (TOML, the keys of the daemon's [controller] section, without
    /// the section header) that every variant starts from; default: the tuned defaults.
    #[arg(long)]
    pub controller: Option<PathBuf>,
    /// Print the tables as Markdown (for docs/simulate.md).
    #[arg(long, conflicts_with = "json")]
    pub markdown: bool,
    /// Print every scenario x variant with all metrics and the goal verdict as JSON on
    /// stdout instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Load-cell gain error [%] (the reading is the true mass x (1 + PCT / 100)), replacing
    /// the scenario's `load_cell.gain_error_percent`. Repeat the option or give a list
    /// (`0,20,-20`): every scenario runs once per value.
    #[arg(
        long = "load-cell-error",
        value_name = "PCT",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub load_cell_error: Vec<f64>,
    /// Drive every travel with the joystick or as a positioning (target) move, replacing
    /// the scenario's `operator.positioning`.
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Run without a sway sensor (`sensor.present = false`): the controller must estimate.
    #[arg(long)]
    pub sensorless: bool,
    /// True trolley drive lag [s] (`trolley.lag`); the controller keeps its nominal value.
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub drive_lag: Option<f64>,
    /// Sway-sensor latency [s] (`sensor.latency`).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub sensor_latency: Option<f64>,
    /// Sway-sensor noise, standard deviation [rad] (`sensor.noise`).
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub sensor_noise: Option<f64>,
    /// The plant's sway period this much longer than the controller's model [%]
    /// (`truth.period_error_percent`; negative: shorter). The controller keeps its model.
    #[arg(long, value_name = "PCT", allow_hyphen_values = true)]
    pub period_error: Option<f64>,
    /// Practically rigid ropes on the plant (`truth.rope_stiffness` = 1e9 N/m); the
    /// controller keeps its elastic model.
    #[arg(long)]
    pub rigid_ropes: bool,
}

/// `--mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// The operator drives; the anti-sway shapes the demand.
    Joystick,
    /// Positioning moves: the PLC gives the target, the anti-sway plans the move.
    Target,
    /// Path mode: trolley and hoist together over the scenario's profile (its `[path]`
    /// section), against the sequential move, a skilled driver's overlapped move and the
    /// rigid limit (docs/path.md).
    Path,
}

impl ModeArg {
    /// The travel mode of the operator program (`None` for path mode, which runs the
    /// scenario's path move instead).
    fn travel(self) -> Option<TravelMode> {
        match self {
            ModeArg::Joystick => Some(TravelMode::Joystick),
            ModeArg::Target => Some(TravelMode::Target),
            ModeArg::Path => None,
        }
    }
}

impl SimulateArgs {
    /// One set of overrides per requested load-cell error (one set when none is given).
    pub fn overrides(&self) -> Vec<ScenarioOverrides> {
        let common = ScenarioOverrides {
            load_cell_error_percent: None,
            mode: self.mode.and_then(ModeArg::travel),
            sensorless: self.sensorless,
            drive_lag: self.drive_lag,
            sensor_latency: self.sensor_latency,
            sensor_noise: self.sensor_noise,
            period_error_percent: self.period_error,
            rigid_ropes: self.rigid_ropes,
        };
        if self.load_cell_error.is_empty() {
            return vec![common];
        }
        self.load_cell_error
            .iter()
            .map(|&e| ScenarioOverrides {
                load_cell_error_percent: Some(e),
                ..common
            })
            .collect()
    }
}

/// The flag that sets a scenario key, for error messages.
fn flag_of(key: &str) -> Option<&'static str> {
    match key {
        "load_cell.gain_error_percent" => Some("--load-cell-error"),
        "trolley.lag" => Some("--drive-lag"),
        "sensor.latency" => Some("--sensor-latency"),
        "sensor.noise" => Some("--sensor-noise"),
        _ => None,
    }
}

/// The scenario of one case: `base` with `overrides`, an error naming the flag when an
/// override is what made it invalid.
pub fn case_scenario(
    base: &Scenario,
    overrides: &ScenarioOverrides,
) -> Result<Scenario, UsageError> {
    overrides.apply(base).map_err(|e| {
        let flag = match &e {
            ScenarioError::Invalid { key, .. } => flag_of(key),
            _ => None,
        };
        match flag {
            Some(f) => UsageError(format!("{f}: {e}")),
            None => UsageError(e.to_string()),
        }
    })
}

/// Reads a controller settings file (absent keys keep the tuned defaults).
pub fn load_controller_settings(path: &Path) -> Result<ControllerSettings, UsageError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| UsageError(format!("--controller {}: {e}", path.display())))?;
    let s: ControllerSettings = toml::from_str(&text)
        .map_err(|e| UsageError(format!("--controller {}: {e}", path.display())))?;
    s.validate()
        .map_err(|e| UsageError(format!("--controller {}: {e}", path.display())))?;
    Ok(s)
}

/// Parses the `--variants` list.
pub fn parse_variants(list: &str) -> Result<Vec<Variant>, UsageError> {
    if list.trim() == "all" {
        return Ok(Variant::ALL.to_vec());
    }
    list.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| {
            Variant::parse(s).ok_or_else(|| {
                UsageError(format!(
                    "--variants: unknown variant {s:?}; use \"all\" or some of {}",
                    Variant::names()
                ))
            })
        })
        .collect()
}

fn mm(v: f64) -> String {
    format!("{:.0}", v * 1000.0)
}

/// The target line of a positioning case ("" for joystick moves): where each variant ended
/// and how far it ran past the target, which the table's final error (against the
/// operator's own trapezoid) does not show.
fn target_line(runs: &[(Variant, Run)]) -> Option<String> {
    let target = runs.iter().find_map(|(_, r)| r.target)?.target;
    let per_variant: Vec<String> = runs
        .iter()
        .filter_map(|(v, r)| {
            r.target
                .map(|t| format!("{} {} / {}", v.name(), mm(t.end_error), mm(t.overshoot)))
        })
        .collect();
    Some(format!(
        "target {target:.3} m, end error / overshoot past it [mm]: {}",
        per_variant.join(", ")
    ))
}

/// The metrics table as Markdown.
pub fn markdown_table(scenario: &Scenario, runs: &[(Variant, Run)]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "**{}** — {}\n", scenario.name, scenario.description);
    let _ = writeln!(
        s,
        "| variant | peak [mm] | residual [mm] | fixed-window residual [mm] | settle [s] | transfer [s] | final error [mm] | max \\|a\\| [m/s^2] | goal |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|:---:|");
    for (v, r) in runs {
        let m = &r.score;
        let settle = m
            .settle_time
            .map_or_else(|| "never".to_string(), |t| format!("{t:.1}"));
        let _ = writeln!(
            s,
            "| {} | {} | {}{} | {} | {} | {:.2} | {} | {:.3} | {} |",
            v.name(),
            mm(m.peak_sway),
            mm(m.residual_sway),
            if m.window_complete { "" } else { " (cut)" },
            mm(m.residual_sway_fixed_window),
            settle,
            m.transfer_time,
            mm(m.final_position_error),
            m.max_command,
            if m.meets_goal(GOAL_BAND) { "yes" } else { "no" }
        );
    }
    let t = runs
        .first()
        .map_or(f64::NAN, |(_, r)| r.score.period_at_stop);
    let op = runs
        .first()
        .map_or(f64::NAN, |(_, r)| r.score.operator_move_time);
    let _ = writeln!(
        s,
        "\nGoal: residual <= 50 mm and transfer <= {op:.2} + 0.5 x {t:.2} = {:.2} s.\n",
        op + 0.5 * t
    );
    if let Some(line) = target_line(runs) {
        let _ = writeln!(s, "{}.\n", capitalise(&line));
    }
    s
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next().map_or_else(String::new, |f| {
        f.to_uppercase().chain(c).collect::<String>()
    })
}

/// Residual sway band of the goal [m].
const GOAL_BAND: f64 = 0.05;

/// The metrics table as printed on stdout.
pub fn table(scenario: &Scenario, runs: &[(Variant, Run)]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "scenario {}: {}", scenario.name, scenario.description);
    let _ = writeln!(
        s,
        "{:<15} {:>10} {:>13} {:>10} {:>10} {:>12} {:>14} {:>9} {:>5}",
        "variant",
        "peak [mm]",
        "residual [mm]",
        "fixed [mm]",
        "settle [s]",
        "transfer [s]",
        "final err [mm]",
        "max |a|",
        "goal"
    );
    for (v, r) in runs {
        let m = &r.score;
        let settle = m
            .settle_time
            .map_or_else(|| "never".to_string(), |t| format!("{t:.1}"));
        let _ = writeln!(
            s,
            "{:<15} {:>10} {:>13} {:>10} {:>10} {:>12.2} {:>14} {:>9.3} {:>5}{}",
            v.name(),
            mm(m.peak_sway),
            mm(m.residual_sway),
            mm(m.residual_sway_fixed_window),
            settle,
            m.transfer_time,
            mm(m.final_position_error),
            m.max_command,
            if m.meets_goal(GOAL_BAND) { "yes" } else { "no" },
            if m.window_complete {
                ""
            } else {
                "  (residual window cut by the run end)"
            }
        );
    }
    let t = runs
        .first()
        .map_or(f64::NAN, |(_, r)| r.score.period_at_stop);
    let op = runs
        .first()
        .map_or(f64::NAN, |(_, r)| r.score.operator_move_time);
    let _ = writeln!(
        s,
        "goal: residual <= 50 mm and transfer <= {op:.2} + 0.5 x T({t:.2} s) = {:.2} s",
        op + 0.5 * t
    );
    if let Some(line) = target_line(runs) {
        let _ = writeln!(s, "{line}");
    }
    s
}

/// A CSV cell: the value, or empty when there is none.
fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x:.6}"))
}

fn write_csv(out: &Path, scenario: &Scenario, runs: &[(Variant, Run)]) -> anyhow::Result<()> {
    let path = out.join(format!("{}_metrics.csv", scenario.name));
    let mut f =
        std::fs::File::create(&path).with_context(|| format!("create {}", path.display()))?;
    writeln!(
        f,
        "scenario,variant,peak_sway_m,residual_sway_m,residual_sway_fixed_window_m,settle_time_s,transfer_time_s,final_position_error_m,stop_time_s,max_command_m_s2,window_complete,operator_move_time_s,period_at_stop_s,meets_goal,transfer_bound_s,target_position_m,target_end_error_m,target_overshoot_m"
    )?;
    for (v, r) in runs {
        let m = &r.score;
        writeln!(
            f,
            "{},{},{:.6},{:.6},{:.6},{},{:.3},{:.6},{:.3},{:.6},{},{:.3},{:.3},{},{:.3},{},{},{}",
            scenario.name,
            v.name(),
            m.peak_sway,
            m.residual_sway,
            m.residual_sway_fixed_window,
            m.settle_time
                .map_or_else(String::new, |t| format!("{t:.3}")),
            m.transfer_time,
            m.final_position_error,
            m.stop_time,
            m.max_command,
            m.window_complete,
            m.operator_move_time,
            m.period_at_stop,
            m.meets_goal(GOAL_BAND),
            m.transfer_bound(),
            opt(r.target.map(|t| t.target)),
            opt(r.target.map(|t| t.end_error)),
            opt(r.target.map(|t| t.overshoot)),
        )?;
    }
    for (v, r) in runs {
        let path = out.join(format!("{}_{}.csv", scenario.name, v.name()));
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(&path).with_context(|| format!("create {}", path.display()))?,
        );
        writeln!(
            f,
            "t_s,trolley_position_m,trolley_velocity_m_s,command_m_s2,operator_acceleration_m_s2,lateral_offset_m,sway_angle_rad,sway_angle_used_rad,frequency_hz,cable_length_m,mass_kg,operator_position_m"
        )?;
        for s in &r.samples {
            writeln!(
                f,
                "{:.3},{:.6},{:.6},{:.6},{:.6},{:.6},{:.7},{:.7},{:.6},{:.4},{:.1},{:.6}",
                s.t,
                s.trolley_position,
                s.trolley_velocity,
                s.command,
                s.operator_acceleration,
                s.lateral_offset,
                s.sway_angle,
                s.sway_angle_used,
                s.frequency_hz,
                s.cable_length,
                s.mass,
                s.operator_position
            )?;
        }
        f.flush()?;
    }
    Ok(())
}

/// Picks the plotted quantity out of a sample.
type Pick = fn(&Sample) -> f64;

fn write_plots(out: &Path, scenario: &Scenario, runs: &[(Variant, Run)]) -> anyhow::Result<()> {
    // Every 5th sample (50 ms) is plenty for a 0.1 Hz sway and keeps the SVGs small.
    let series = |f: Pick| -> Vec<Series> {
        runs.iter()
            .map(|(v, r)| {
                Series::line(
                    v.name(),
                    r.samples.iter().step_by(5).map(|s| (s.t, f(s))).collect(),
                )
            })
            .collect()
    };
    let charts: [(&str, &str, Pick); 3] = [
        ("sway", "payload offset x - u [m]", |s| s.lateral_offset),
        ("trolley", "trolley position [m]", |s| s.trolley_position),
        ("command", "trolley acceleration command [m/s^2]", |s| {
            s.command
        }),
    ];
    for (tag, y_label, f) in charts {
        let path = out.join(format!("{}_{}.svg", scenario.name, tag));
        let title = format!("{}: {}", scenario.name, y_label);
        plot::write_svg(
            &path,
            Chart {
                title: &title,
                x_label: "t [s]",
                y_label,
            },
            &series(f),
        )?;
    }
    Ok(())
}

/// One case x variant in the `--json` output.
#[derive(Debug, Serialize)]
struct JsonRun<'a> {
    /// The scenario file's own name.
    scenario: &'a str,
    /// The case: the scenario name with the overrides appended (`grid_50t_25m_lc+20`).
    case: &'a str,
    description: &'a str,
    variant: &'static str,
    /// The plant as run (after the overrides).
    mode: &'static str,
    sensor: bool,
    load_cell_error_percent: f64,
    drive_lag_s: f64,
    sensor_latency_s: f64,
    sensor_noise_rad: f64,
    score: &'a Score,
    /// Residual band of the goal [m].
    goal_band_m: f64,
    /// Longest transfer the goal allows [s].
    transfer_bound_s: f64,
    meets_goal: bool,
    /// Positioning moves only: end error and overshoot against the target.
    target: Option<&'a TargetScore>,
}

impl<'a> JsonRun<'a> {
    fn new(base_name: &'a str, case: &'a Scenario, variant: Variant, run: &'a Run) -> Self {
        let m = &run.score;
        Self {
            scenario: base_name,
            case: &case.name,
            description: &case.description,
            variant: variant.name(),
            mode: ProgramMode::of(case).name(),
            sensor: case.sensor.present,
            load_cell_error_percent: case.load_cell.gain_error_percent,
            drive_lag_s: case.trolley.lag,
            sensor_latency_s: case.sensor.latency,
            sensor_noise_rad: case.sensor.noise,
            score: m,
            goal_band_m: GOAL_BAND,
            transfer_bound_s: m.transfer_bound(),
            meets_goal: m.meets_goal(GOAL_BAND),
            target: run.target.as_ref(),
        }
    }
}

pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let files = args
        .scenario
        .iter()
        .map(|p| Scenario::from_file(p).map_err(|e| UsageError(e.to_string())))
        .collect::<Result<Vec<_>, _>>()?;
    let variants = parse_variants(&args.variants)?;
    if variants.is_empty() {
        return Err(UsageError("--variants: give at least one variant".into()).into());
    }
    let base = match &args.controller {
        Some(p) => load_controller_settings(p)?,
        None => ControllerSettings::default(),
    };
    // Every scenario file once per set of overrides: (index of the file, case scenario).
    let overrides = args.overrides();
    let mut cases = Vec::with_capacity(files.len() * overrides.len());
    for (i, file) in files.iter().enumerate() {
        for o in &overrides {
            cases.push((i, case_scenario(file, o)?));
        }
    }
    if args.mode == Some(ModeArg::Path) {
        let cases: Vec<Scenario> = cases.into_iter().map(|(_, c)| c).collect();
        return super::simulate_path::run(
            &cases,
            &base,
            args.json,
            args.markdown,
            args.out.as_deref(),
        );
    }
    if let Some(out) = &args.out {
        std::fs::create_dir_all(out).with_context(|| format!("create {}", out.display()))?;
    }
    // Without --out only the metrics are kept, so every case x variant runs in one parallel
    // batch (a matrix of one variant still uses every core); with --out the time series are
    // written case by case, so that memory holds one case's runs at a time.
    let batch = if args.out.is_some() { 1 } else { cases.len() };
    let keep_samples = args.out.is_some();
    // (index into `cases`, variant, run), kept for the one JSON document printed at the end.
    let mut json: Vec<(usize, Variant, Run)> = Vec::new();
    for (chunk_no, chunk) in cases.chunks(batch.max(1)).enumerate() {
        let jobs: Vec<(&Scenario, Variant)> = chunk
            .iter()
            .flat_map(|(_, c)| variants.iter().map(move |&v| (c, v)))
            .collect();
        let mut results = jobs
            .par_iter()
            .map(|&(c, v)| {
                run_variant_with(c, v, &base).map(|mut r| {
                    if !keep_samples {
                        r.samples = Vec::new();
                    }
                    (v, r)
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| UsageError(e.to_string()))?
            .into_iter();
        for (k, (_, case)) in chunk.iter().enumerate() {
            let runs: Vec<(Variant, Run)> = results.by_ref().take(variants.len()).collect();
            if let Some(out) = &args.out {
                write_csv(out, case, &runs)?;
                write_plots(out, case, &runs)?;
            }
            if args.json {
                let index = chunk_no * batch + k;
                json.extend(runs.into_iter().map(|(v, mut r)| {
                    r.samples = Vec::new();
                    (index, v, r)
                }));
            } else if args.markdown {
                print!("{}", markdown_table(case, &runs));
            } else {
                print!("{}", table(case, &runs));
            }
        }
    }
    if args.json {
        let entries: Vec<JsonRun<'_>> = json
            .iter()
            .filter_map(|(index, v, r)| {
                let (file, case) = cases.get(*index)?;
                let name = files.get(*file)?.name.as_str();
                Some(JsonRun::new(name, case, *v, r))
            })
            .collect();
        let text = serde_json::to_string_pretty(&entries).context("encode the JSON output")?;
        println!("{text}");
    }
    if let Some(out) = &args.out {
        // On stderr with --json, so that stdout stays one JSON document.
        let note = format!("wrote CSV and SVG files to {}", out.display());
        if args.json {
            eprintln!("{note}");
        } else {
            println!("{note}");
        }
    }
    Ok(())
}
