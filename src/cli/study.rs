//! `antisway study`: the paper's validation (Figs. 4, 5, 6) on the nonlinear model, run in
//! parallel; a table on stdout, CSV files and SVG plots in `--out`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use antisway::model::{
    elastic_omega_sq, rigid_omega_sq, stretched_elastic_omega_sq, CraneParams, Frequencies,
};
use antisway::plot::{write_svg, Chart, Series};
use antisway::study::{paper_cases, run_case, CaseResult, Figure, PulseSpec, StudySettings};

use super::UsageError;

#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Directory for the CSV files and SVG plots (created if missing).
    #[arg(long, default_value = "out/study")]
    pub out: PathBuf,
    /// RK4 integration step [s].
    #[arg(long, default_value_t = PulseSpec::default().step)]
    pub step: f64,
    /// Crane time integrated per case [s].
    #[arg(long, default_value_t = PulseSpec::default().duration)]
    pub duration: f64,
    /// Print the wall time of the computation (all cases) to stderr.
    #[arg(long)]
    pub timing: bool,
}

pub fn run(args: StudyArgs) -> anyhow::Result<()> {
    let settings = StudySettings {
        pulse: PulseSpec {
            step: args.step,
            duration: args.duration,
            ..PulseSpec::default()
        }
        .validated()
        .map_err(|e| UsageError(format!("--step/--duration: {e}")))?,
        ..StudySettings::default()
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| UsageError(format!("--out {}: cannot create: {e}", args.out.display())))?;
    let params = CraneParams::default();
    let cases = paper_cases();

    let bar = ProgressBar::new(cases.len() as u64).with_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} cases, {elapsed}")
            .context("progress bar template")?
            .progress_chars("=> "),
    );
    bar.set_prefix("study");
    let started = Instant::now();
    let results: Vec<CaseResult> = cases
        .par_iter()
        .map(|c| {
            let r = run_case(&params, *c, &settings);
            bar.inc(1);
            r
        })
        .collect::<Result<_, _>>()
        .context("study case failed")?;
    let elapsed = started.elapsed();
    bar.finish_and_clear();

    print!("{}", table(&results));
    write_outputs(&args.out, &params, &results)?;
    eprintln!(
        "antisway: study: wrote CSV and SVG files to {}",
        args.out.display()
    );
    if args.timing {
        eprintln!(
            "timing: {} cases x {} s of crane time at {} s steps: {:.3} s wall on {} threads",
            results.len(),
            settings.pulse.duration,
            settings.pulse.step,
            elapsed.as_secs_f64(),
            rayon::current_num_threads()
        );
    }
    Ok(())
}

/// The results table: simulated vs Eq. 47 as published (at lo), Eq. 47 on the stretched ropes
/// (at l_s) and Eq. 1 (periods, errors in % of the simulated period), and the stretch mode vs
/// Eq. 46.
pub fn table(results: &[CaseResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<5} {:>6} {:>6} {:>9} {:>8} {:>8} {:>7} {:>8} {:>7} {:>8} {:>7} {:>9} {:>9} {:>7}",
        "fig",
        "lo[m]",
        "m[t]",
        "sim[Hz]",
        "sim T[s]",
        "Eq47 T",
        "err47%",
        "Eq47s T",
        "err47s%",
        "Eq1 T",
        "err1%",
        "str.sim",
        "Eq46[Hz]",
        "err46%"
    );
    for r in results {
        let _ = writeln!(
            s,
            "{:<5} {:>6.1} {:>6.0} {:>9.6} {:>8.4} {:>8.4} {:>7.3} {:>8.4} {:>7.3} {:>8.4} {:>7.3} {:>9.5} {:>9.5} {:>7.3}",
            r.case.figure.name(),
            r.case.length,
            r.case.mass / 1e3,
            r.sway_sim_hz,
            r.sway_sim_period(),
            r.sway_eq47_period(),
            r.eq47_error_pct(),
            r.sway_eq47_stretched_period(),
            r.eq47_stretched_error_pct(),
            r.sway_eq1_period(),
            r.eq1_error_pct(),
            r.stretch_sim_hz,
            r.stretch_eq46_hz,
            r.eq46_error_pct(),
        );
    }
    s
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

fn summary_csv(results: &[CaseResult]) -> String {
    let mut s = String::from(
        "figure,length_m,mass_kg,sway_sim_hz,sway_sim_period_s,eq47_period_s,eq47_error_pct,\
         eq1_period_s,eq1_error_pct,stretch_sim_hz,eq46_stretch_hz,eq46_error_pct,\
         eq47_stretched_period_s,eq47_stretched_error_pct,stretched_length_m\n",
    );
    for r in results {
        let _ = writeln!(
            s,
            "{},{},{},{:.8},{:.6},{:.6},{:.4},{:.6},{:.4},{:.6},{:.6},{:.4},{:.6},{:.4},{:.6}",
            r.case.figure.name(),
            r.case.length,
            r.case.mass,
            r.sway_sim_hz,
            r.sway_sim_period(),
            r.sway_eq47_period(),
            r.eq47_error_pct(),
            r.sway_eq1_period(),
            r.eq1_error_pct(),
            r.stretch_sim_hz,
            r.stretch_eq46_hz,
            r.eq46_error_pct(),
            r.sway_eq47_stretched_period(),
            r.eq47_stretched_error_pct(),
            r.stretched_length
        );
    }
    s
}

fn write_outputs(out: &Path, params: &CraneParams, results: &[CaseResult]) -> anyhow::Result<()> {
    write_file(&out.join("summary.csv"), &summary_csv(results))?;

    // Fig. 4: spectra at 25 m.
    let fig4: Vec<&CaseResult> = results
        .iter()
        .filter(|r| r.case.figure == Figure::Fig4)
        .collect();
    let mut csv = String::from("mass_kg,frequency_hz,lateral_amplitude_m,vertical_amplitude_m\n");
    let mut lateral = Vec::new();
    let mut vertical = Vec::new();
    for r in &fig4 {
        for (l, v) in r.lateral_spectrum.iter().zip(&r.vertical_spectrum) {
            let _ = writeln!(csv, "{},{:.6},{:.6e},{:.6e}", r.case.mass, l.0, l.1, v.1);
        }
        let label = |what: &str| {
            format!(
                "{} t {what} (sway peak {:.4} Hz)",
                r.case.mass / 1e3,
                r.sway_sim_hz
            )
        };
        let log = |pts: &[(f64, f64)]| -> Vec<(f64, f64)> {
            let kept: Vec<(f64, f64)> = pts.iter().copied().filter(|p| p.0 >= 0.02).collect();
            max_pool(&kept, 1500)
                .into_iter()
                .map(|p| (p.0, p.1.log10()))
                .collect()
        };
        lateral.push(Series::line(label("x - u"), log(&r.lateral_spectrum)));
        vertical.push(Series::line(
            format!(
                "{} t vertical (stretch peak {:.3} Hz)",
                r.case.mass / 1e3,
                r.stretch_sim_hz
            ),
            log(&r.vertical_spectrum),
        ));
    }
    write_file(&out.join("fig4_spectrum.csv"), &csv)?;
    write_svg(
        &out.join("fig4_spectrum.svg"),
        Chart {
            title: "Fig. 4: FFT of the payload lateral response x - u, lo = 25 m",
            x_label: "frequency [Hz]",
            y_label: "log10 amplitude [m]",
        },
        &lateral,
    )?;
    write_svg(
        &out.join("fig4_vertical_spectrum.svg"),
        Chart {
            title: "Fig. 4 (stretch): FFT of the payload vertical response, lo = 25 m",
            x_label: "frequency [Hz]",
            y_label: "log10 amplitude [m]",
        },
        &vertical,
    )?;

    // Figs. 5 and 6: period vs cable length and vs mass.
    sweep(
        out,
        results,
        Figure::Fig5,
        "fig5_period_vs_length",
        "Fig. 5: period of oscillation vs cable length, 50 t",
        "cable length lo [m]",
        |r| r.case.length,
        |x| {
            [
                elastic_omega_sq(params, x, 50e3),
                stretched_elastic_omega_sq(params, x, 50e3),
                rigid_omega_sq(params, x),
            ]
        },
    )?;
    sweep(
        out,
        results,
        Figure::Fig6,
        "fig6_period_vs_mass",
        "Fig. 6: period of oscillation vs payload mass, lo = 30 m",
        "payload mass [t]",
        |r| r.case.mass / 1e3,
        |x| {
            [
                elastic_omega_sq(params, 30.0, x * 1e3),
                stretched_elastic_omega_sq(params, 30.0, x * 1e3),
                rigid_omega_sq(params, 30.0),
            ]
        },
    )?;
    Ok(())
}

/// At most about `buckets` points: the largest of each run of consecutive points, so the
/// plotted spectrum keeps its peaks (the full resolution is in the CSV).
fn max_pool(pts: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    let width = pts.len().div_ceil(buckets.max(1)).max(1);
    pts.chunks(width)
        .filter_map(|c| c.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1)))
        .collect()
}

/// One sweep figure: simulated points; Eq. 47 as published, Eq. 47 on the stretched ropes and
/// Eq. 1 as curves (`omegas_at` returns their omega^2 in that order); and its CSV (the
/// stretched columns come last so that older readers of the first six columns still work).
#[allow(clippy::too_many_arguments)]
fn sweep(
    out: &Path,
    results: &[CaseResult],
    fig: Figure,
    stem: &str,
    title: &str,
    x_label: &str,
    x_of: impl Fn(&CaseResult) -> f64,
    omegas_at: impl Fn(f64) -> [f64; 3],
) -> anyhow::Result<()> {
    let pts: Vec<&CaseResult> = results.iter().filter(|r| r.case.figure == fig).collect();
    let mut csv = String::from(
        "x,simulated_period_s,eq47_period_s,eq1_period_s,eq47_error_pct,eq1_error_pct,\
         eq47_stretched_period_s,eq47_stretched_error_pct\n",
    );
    for r in &pts {
        let _ = writeln!(
            csv,
            "{},{:.6},{:.6},{:.6},{:.4},{:.4},{:.6},{:.4}",
            x_of(r),
            r.sway_sim_period(),
            r.sway_eq47_period(),
            r.sway_eq1_period(),
            r.eq47_error_pct(),
            r.eq1_error_pct(),
            r.sway_eq47_stretched_period(),
            r.eq47_stretched_error_pct()
        );
    }
    write_file(&out.join(format!("{stem}.csv")), &csv)?;
    let (x0, x1) = pts
        .iter()
        .map(|r| x_of(r))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    let curve: Vec<(f64, [f64; 3])> = (0..=100)
        .map(|i| {
            let x = x0 + (x1 - x0) * i as f64 / 100.0;
            (
                x,
                omegas_at(x).map(|w2| Frequencies::from_omega_sq(w2).period),
            )
        })
        .collect();
    let line = |label: &str, k: usize| {
        Series::line(label, curve.iter().map(|(x, t)| (*x, t[k])).collect())
    };
    write_svg(
        &out.join(format!("{stem}.svg")),
        Chart {
            title,
            x_label,
            y_label: "period of oscillation [s]",
        },
        &[
            Series::points(
                "simulated (nonlinear model + FFT)",
                pts.iter().map(|r| (x_of(r), r.sway_sim_period())).collect(),
            ),
            // Drawn last, so on top: the stretched curve runs through the simulated points.
            line("inextensible, Eq. 1", 2),
            line("elastic, Eq. 47 as published (unstretched lo)", 0),
            line("elastic, Eq. 47 on the stretched ropes (l_s)", 1),
        ],
    )?;
    Ok(())
}
