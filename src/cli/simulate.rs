//! `antisway simulate --scenario FILE [--variants LIST] [--out DIR]`: offline closed-loop runs
//! of the controller variants on the nonlinear model, a metrics table on stdout and, with
//! `--out`, per-variant CSV time series, a metrics CSV and SVG time plots.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use rayon::prelude::*;

use antisway::control::ControllerSettings;
use antisway::plot::{self, Chart, Series};
use antisway::sim::closed_loop::Run;
use antisway::sim::score::Sample;
use antisway::sim::variant::{run_variant_with, Variant};
use antisway::sim::Scenario;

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
    #[arg(long)]
    pub markdown: bool,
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
    s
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
    s
}

fn write_csv(out: &Path, scenario: &Scenario, runs: &[(Variant, Run)]) -> anyhow::Result<()> {
    let path = out.join(format!("{}_metrics.csv", scenario.name));
    let mut f =
        std::fs::File::create(&path).with_context(|| format!("create {}", path.display()))?;
    writeln!(
        f,
        "scenario,variant,peak_sway_m,residual_sway_m,residual_sway_fixed_window_m,settle_time_s,transfer_time_s,final_position_error_m,stop_time_s,max_command_m_s2,window_complete,operator_move_time_s,period_at_stop_s,meets_goal"
    )?;
    for (v, r) in runs {
        let m = &r.score;
        writeln!(
            f,
            "{},{},{:.6},{:.6},{:.6},{},{:.3},{:.6},{:.3},{:.6},{},{:.3},{:.3},{}",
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
            m.meets_goal(GOAL_BAND)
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

pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let scenarios = args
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
    if let Some(out) = &args.out {
        std::fs::create_dir_all(out).with_context(|| format!("create {}", out.display()))?;
    }
    for scenario in &scenarios {
        let runs: Vec<(Variant, Run)> = variants
            .par_iter()
            .map(|&v| run_variant_with(scenario, v, &base).map(|r| (v, r)))
            .collect::<Result<_, _>>()
            .map_err(|e| UsageError(e.to_string()))?;
        if args.markdown {
            print!("{}", markdown_table(scenario, &runs));
        } else {
            print!("{}", table(scenario, &runs));
        }
        if let Some(out) = &args.out {
            write_csv(out, scenario, &runs)?;
            write_plots(out, scenario, &runs)?;
        }
    }
    if let Some(out) = &args.out {
        println!("wrote CSV and SVG files to {}", out.display());
    }
    Ok(())
}
