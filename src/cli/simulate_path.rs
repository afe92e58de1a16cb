//! `antisway simulate --mode path`: the path move of each profile scenario (its `[path]`
//! section), on the plant, against the baselines in the same run: (a) the sequential move,
//! (b) a skilled driver's overlapped move with today's joystick anti-sway, (c) the rigid
//! load's physical limit; a table, `--markdown`, or `--json`; with `--out`, the time series
//! as CSV and an x-z plot of the load's path over the profile with the clearance drawn.

use std::path::Path;

use anyhow::Context;
use serde::Serialize;

use antisway::control::path::{PathSettings, Schedule};
use antisway::control::ControllerSettings;
use antisway::plot::{self, Chart, Series};
use antisway::sim::path_run::{self, PathRun, PathRunError};
use antisway::sim::skilled_driver::{self, DriverRun};
use antisway::sim::Scenario;

use super::UsageError;

/// One scenario's path move, its baselines and its verdict.
#[derive(Debug, Serialize)]
struct PathReport<'a> {
    scenario: &'a str,
    /// Cycle time of the path move, measured on the plant [s].
    path_s: f64,
    /// Cycle time of the sequential move (raise, travel, lower) [s].
    sequential_s: f64,
    /// path_s / sequential_s (0.8 asked).
    ratio: f64,
    /// Cycle time of the skilled driver's overlapped move, baseline (b) [s].
    driver_s: f64,
    /// path_s / driver_s (at most 1 asked).
    driver_ratio: f64,
    /// The driver's move measured like the path move.
    driver: DriverReport,
    /// The rigid load's physical limit [s].
    rigid_limit_s: f64,
    /// Least true distance from the load to the profile [m].
    least_clearance_m: f64,
    residual_mm: f64,
    end_error_mm: f64,
    landing_speed_m_s: f64,
    /// The clearance monitor stopped the move.
    stopped: bool,
    /// Every bound met: clearance, residual 50 mm, end 20 mm, landing speed.
    meets_bounds: bool,
}

/// Baseline (b), measured on the plant like the path move.
#[derive(Debug, Serialize)]
struct DriverReport {
    least_clearance_m: f64,
    residual_mm: f64,
    end_error_mm: f64,
    landing_speed_m_s: f64,
    /// The nudges the driver needed to put the trolley on the target.
    corrections: u32,
    /// The height margin he drove with beyond the expected sway [m] (the least of 1, 1.5,
    /// ... m that kept the clearance).
    height_margin_m: f64,
    /// How far short of the target he aims his lever's stop, learnt from his practice
    /// runs [m].
    release_lead_m: f64,
    /// When he pushed the trolley lever and began to lower, after the request [s].
    trolley_start_s: f64,
    lowering_start_s: f64,
    /// When the trolley first came to rest after his stop [s], the load's swing then
    /// [mm], and when he began the landing [s].
    trolley_at_rest_s: f64,
    swing_at_rest_mm: f64,
    landing_start_s: f64,
    /// He lowered during the trolley's stop (else only once his lever's ramp had stopped).
    lowers_in_stop: bool,
}

impl DriverReport {
    fn new(d: &DriverRun) -> Self {
        let r = &d.run.score;
        Self {
            least_clearance_m: r.least_clearance,
            residual_mm: 1e3 * r.residual,
            end_error_mm: 1e3 * r.end_error,
            landing_speed_m_s: r.landing_speed,
            corrections: d.corrections,
            height_margin_m: d.height_margin,
            release_lead_m: d.release_lead,
            trolley_start_s: r.release,
            lowering_start_s: r.lowering,
            trolley_at_rest_s: d.arrived,
            swing_at_rest_mm: 1e3 * d.arrival_swing,
            landing_start_s: d.landing_at,
            lowers_in_stop: d.lower_in_stop,
        }
    }
}

fn error(e: PathRunError) -> anyhow::Error {
    match e {
        PathRunError::NoPath(name) => UsageError(format!(
            "scenario {name} has no [path] section: --mode path runs the profile scenarios \
             (config/scenarios/path_*.toml)"
        ))
        .into(),
        other => anyhow::Error::new(other),
    }
}

/// Runs every case's path move.
pub fn run(
    cases: &[Scenario],
    base: &ControllerSettings,
    json: bool,
    markdown: bool,
    out: Option<&Path>,
) -> anyhow::Result<()> {
    let p = PathSettings::default();
    let mut reports = Vec::new();
    let mut runs = Vec::new();
    for s in cases {
        let over = path_run::run(s, base, &p, Schedule::Overlapped).map_err(error)?;
        let seq = path_run::run(s, base, &p, Schedule::Sequential).map_err(error)?;
        let driver = skilled_driver::run(s, base, &p).map_err(error)?;
        let rigid = path_run::rigid_limit(s, base, &p).map_err(error)?;
        let o = &over.score;
        let meets = o.least_clearance >= p.clearance
            && o.residual <= 0.05
            && o.end_error <= 0.02
            && o.landing_speed <= p.landing_speed + 1e-6
            && !o.stopped;
        reports.push(PathReport {
            scenario: &s.name,
            path_s: o.cycle_time,
            sequential_s: seq.score.cycle_time,
            ratio: o.cycle_time / seq.score.cycle_time,
            driver_s: driver.run.score.cycle_time,
            driver_ratio: o.cycle_time / driver.run.score.cycle_time,
            driver: DriverReport::new(&driver),
            rigid_limit_s: rigid,
            least_clearance_m: o.least_clearance,
            residual_mm: 1e3 * o.residual,
            end_error_mm: 1e3 * o.end_error,
            landing_speed_m_s: o.landing_speed,
            stopped: o.stopped,
            meets_bounds: meets,
        });
        if let Some(dir) = out {
            std::fs::create_dir_all(dir).with_context(|| format!("create {}", dir.display()))?;
            write_csv(&dir.join(format!("{}_path.csv", s.name)), &over)?;
            write_csv(&dir.join(format!("{}_driver.csv", s.name)), &driver.run)?;
            write_plot(
                &dir.join(format!("{}_path_xz.svg", s.name)),
                s,
                &over,
                &[("sequential", &seq), ("skilled driver", &driver.run)],
            )?;
        }
        runs.push(over);
    }
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&reports).context("encode the JSON output")?
        );
    } else {
        let head = [
            "scenario",
            "path [s]",
            "sequential [s]",
            "ratio",
            "driver [s]",
            "path/driver",
            "rigid limit [s]",
            "clearance [m]",
            "residual [mm]",
            "end [mm]",
            "landing [m/s]",
            "bounds",
        ];
        let rows: Vec<[String; 12]> = reports
            .iter()
            .map(|r| {
                [
                    r.scenario.to_string(),
                    format!("{:.2}", r.path_s),
                    format!("{:.2}", r.sequential_s),
                    format!("{:.3}", r.ratio),
                    format!("{:.2}", r.driver_s),
                    format!("{:.3}", r.driver_ratio),
                    format!("{:.2}", r.rigid_limit_s),
                    format!("{:.3}", r.least_clearance_m),
                    format!("{:.1}", r.residual_mm),
                    format!("{:.1}", r.end_error_mm),
                    format!("{:.3}", r.landing_speed_m_s),
                    (if r.meets_bounds { "met" } else { "MISSED" }).to_string(),
                ]
            })
            .collect();
        if markdown {
            println!("| {} |", head.join(" | "));
            println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|");
            for r in &rows {
                println!("| {} |", r.join(" | "));
            }
            println!();
        } else {
            let width = rows
                .iter()
                .map(|r| r[0].len())
                .chain(std::iter::once(head[0].len()))
                .max()
                .unwrap_or(8);
            let line = |cells: Vec<&str>| {
                let mut l = format!("{:<width$}", cells[0]);
                for (i, c) in cells.iter().enumerate().skip(1) {
                    l.push_str(&format!("  {:>w$}", c, w = head[i].len()));
                }
                l
            };
            println!("{}", line(head.to_vec()));
            for r in &rows {
                println!("{}", line(r.iter().map(String::as_str).collect()));
            }
        }
    }
    if !json {
        print_driver_table(&reports, markdown);
    }
    if let Some(dir) = out {
        let note = format!("wrote CSV and SVG files to {}", dir.display());
        if json {
            eprintln!("{note}");
        } else {
            println!("{note}");
        }
    }
    Ok(())
}

/// Baseline (b)'s own measures, the path move's bounds beside them.
fn print_driver_table(reports: &[PathReport], markdown: bool) {
    let head = [
        "skilled driver (b)",
        "time [s]",
        "clearance [m]",
        "residual [mm]",
        "end [mm]",
        "landing [m/s]",
        "corrections",
        "margin [m]",
        "lead [m]",
        "lowers in stop",
    ];
    let rows: Vec<[String; 10]> = reports
        .iter()
        .map(|r| {
            let d = &r.driver;
            [
                r.scenario.to_string(),
                format!("{:.2}", r.driver_s),
                format!("{:.3}", d.least_clearance_m),
                format!("{:.1}", d.residual_mm),
                format!("{:.1}", d.end_error_mm),
                format!("{:.3}", d.landing_speed_m_s),
                d.corrections.to_string(),
                format!("{:.1}", d.height_margin_m),
                format!("{:.2}", d.release_lead_m),
                (if d.lowers_in_stop { "yes" } else { "no" }).to_string(),
            ]
        })
        .collect();
    if markdown {
        println!("| {} |", head.join(" | "));
        println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|");
        for r in &rows {
            println!("| {} |", r.join(" | "));
        }
        return;
    }
    let width = rows
        .iter()
        .map(|r| r[0].len())
        .chain(std::iter::once(head[0].len()))
        .max()
        .unwrap_or(8);
    println!();
    let line = |cells: Vec<&str>| {
        let mut l = format!("{:<width$}", cells[0]);
        for (i, c) in cells.iter().enumerate().skip(1) {
            l.push_str(&format!("  {:>w$}", c, w = head[i].len()));
        }
        l
    };
    println!("{}", line(head.to_vec()));
    for r in &rows {
        println!("{}", line(r.iter().map(String::as_str).collect()));
    }
}

fn write_csv(path: &Path, run: &PathRun) -> anyhow::Result<()> {
    let mut text = String::from(
        "t,trolley_position,load_x,load_bottom,rope_length,hoist_rate,true_clearance,lateral_offset\n",
    );
    for s in &run.samples {
        text.push_str(&format!(
            "{:.3},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5}\n",
            s.t,
            s.trolley,
            s.load_x,
            s.load_bottom,
            s.rope,
            s.hoist_rate,
            s.clearance,
            s.lateral_offset
        ));
    }
    std::fs::write(path, text).with_context(|| format!("write {}", path.display()))
}

/// The x-z plot: the profile's outline, the clearance above it, and the load's bottom
/// along its path (path mode and the `baselines` run on the plant).
fn write_plot(
    path: &Path,
    s: &Scenario,
    over: &PathRun,
    baselines: &[(&str, &PathRun)],
) -> anyhow::Result<()> {
    let sec = path_run::section(s).map_err(error)?;
    let clearance = PathSettings::default().clearance;
    let (x_min, x_max) = over
        .samples
        .iter()
        .map(|p| p.load_x)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    let (x_min, x_max) = (x_min - 5.0, x_max + 5.0);
    let mut outline = Vec::new();
    let n = 400;
    for i in 0..=n {
        let x = x_min + (x_max - x_min) * f64::from(i) / f64::from(n);
        outline.push((x, sec.top_over(x, x)));
    }
    let margin: Vec<(f64, f64)> = outline.iter().map(|&(x, h)| (x, h + clearance)).collect();
    let track = |r: &PathRun| {
        r.samples
            .iter()
            .map(|p| (p.load_x, p.load_bottom))
            .collect()
    };
    let mut series = vec![
        Series::line("profile (stacks, hatch covers, quay)", outline).color((90, 90, 90)),
        Series::dashed(format!("profile + {clearance} m clearance"), margin).color((150, 150, 150)),
        Series::line("load bottom, path mode", track(over)),
    ];
    for (name, run) in baselines {
        series.push(Series::line(format!("load bottom, {name}"), track(run)));
    }
    plot::write_svg(
        path,
        Chart {
            title: &format!("{}: the load's path over the profile", s.name),
            x_label: "trolley direction [m]",
            y_label: "height above the quay [m]",
        },
        &series,
    )?;
    Ok(())
}
