//! The demo's path-mode run: the simulated PLC requests the 65 t move over the ship profile
//! (control word bit 3) and the daemon plans trolley and hoist over Modbus; the run's
//! figures and `path_xz.svg`. Apart from the standard move's runs because it records, judges
//! and draws other things (the clearance to the profile, the landing), over the same sim
//! and daemon.

use std::io::{IsTerminal, Write};
use std::path::Path;
use std::time::Duration;

use anyhow::Context;

use antisway::plot::{self, Chart, Series};
use antisway::settings::Settings;
use antisway::sim::path_plc::PathView;
use antisway::sim::Scenario;

use super::{start_daemon, start_sim, SAMPLE_EVERY};

/// One sample of the path-mode run.
#[derive(Debug, Clone, Copy)]
struct PathSample {
    t: f64,
    trolley: f64,
    trolley_speed: f64,
    rope: f64,
    hoist_rate: f64,
    offset: f64,
    view: PathView,
}

/// The recorded path-mode run.
pub(super) struct PathDemo {
    samples: Vec<PathSample>,
    /// Crane time of the request [s].
    request_at: f64,
    /// The profile's outline under the way: (x, top) [m].
    outline: Vec<(f64, f64)>,
    clearance: f64,
}

/// The path move over Modbus: the simulated PLC requests it (control word bit 3) and serves
/// the profile; the daemon plans and writes the hoist speed command. Until both axes are at
/// rest on the target (or 120 s of crane time).
pub(super) async fn path_run(
    settings: &Settings,
    scenario: &Scenario,
    speed: f64,
) -> anyhow::Result<PathDemo> {
    let sim = start_sim(settings, scenario, speed, 1).await?;
    let (stop, snap, daemon) = start_daemon(settings, sim.local_addr());
    let handle = sim.handle().clone();
    let tty = std::io::stdout().is_terminal();
    let request_at = scenario.path.as_ref().map_or(1.0, |p| p.request_at);
    let mut samples: Vec<PathSample> = Vec::with_capacity(8192);
    let mut tick = tokio::time::interval(Duration::from_secs_f64(SAMPLE_EVERY / speed));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut last_print = -1.0;
    let print_every = if tty { 0.25 } else { 5.0 } * speed;
    let mut lowered = false;
    loop {
        tick.tick().await;
        if daemon.is_finished() {
            break;
        }
        let s = handle.snapshot();
        let Some(view) = s.path else { break };
        let p = PathSample {
            t: s.time,
            trolley: s.truth.trolley.position,
            trolley_speed: s.truth.trolley.velocity,
            rope: s.truth.cable_length,
            hoist_rate: s.truth.hoist_rate,
            offset: s.truth.lateral_offset,
            view,
        };
        if samples.last().is_none_or(|q| p.t > q.t) {
            samples.push(p);
        }
        if p.t - last_print >= print_every {
            last_print = p.t;
            let d = snap.borrow();
            let mode = if d.cycles == 0 { "-" } else { d.mode.as_str() };
            let line = format!(
                "  path mode  t {:5.1} s  trolley {:6.2} m  rope {:5.2} m  hoist {:+5.2} m/s{}  clearance {:5.2} m  daemon {mode}",
                p.t, p.trolley, p.rope, p.hoist_rate,
                if view.forwarded { " (daemon)" } else { "         " },
                view.clearance
            );
            if tty {
                print!("\r{line}");
                let _ = std::io::stdout().flush();
            } else {
                println!("{line}");
            }
        }
        lowered |= p.hoist_rate > 0.05;
        let landed = lowered
            && (p.trolley - view.target).abs() <= 0.02
            && p.trolley_speed.abs() <= 0.01
            && (p.rope - view.target_length).abs() <= 0.01
            && p.hoist_rate.abs() <= 0.01;
        if landed || p.t > request_at + 120.0 {
            break;
        }
    }
    if tty {
        println!();
    }
    let _ = stop.send(());
    daemon.await.context("daemon task")??;
    let outline = {
        let (lo, hi) = samples
            .iter()
            .map(|p| p.view.load_x)
            .filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            });
        let (lo, hi) = if lo.is_finite() {
            (lo - 5.0, hi + 5.0)
        } else {
            (-5.0, 50.0)
        };
        let top = |x: f64| scenario.path.as_ref().map_or(0.0, |sec| sec.top_over(x, x));
        (0..=400)
            .map(|i| {
                let x = lo + (hi - lo) * f64::from(i) / 400.0;
                (x, top(x))
            })
            .collect()
    };
    let _ = sim.stop().await;
    Ok(PathDemo {
        samples,
        request_at,
        outline,
        clearance: settings.path.clearance,
    })
}

/// The path run's figures, measured on the simulated crane's truth.
pub(super) fn path_summary(run: &PathDemo) {
    let after: Vec<&PathSample> = run
        .samples
        .iter()
        .filter(|p| p.t >= run.request_at)
        .collect();
    let Some(end) = after.last() else {
        println!("path mode: no samples");
        return;
    };
    let least = after
        .iter()
        .map(|p| p.view.clearance)
        .fold(f64::INFINITY, f64::min);
    let landing: Vec<&&PathSample> = after
        .iter()
        .filter(|p| p.hoist_rate > 0.0 && p.rope >= p.view.target_length - 1.0)
        .collect();
    let landing_speed = landing.iter().map(|p| p.hoist_rate).fold(0.0, f64::max);
    let residual = landing.iter().map(|p| p.offset.abs()).fold(0.0, f64::max);
    let landed = (end.trolley - end.view.target).abs() <= 0.02
        && (end.rope - end.view.target_length).abs() <= 0.01;
    println!();
    println!("| path mode (65 t, quay to ship over a 25 m stack) | |");
    println!("|---|---:|");
    if landed {
        println!(
            "| path: cycle time (request to both axes at rest on the target) | {:.1} s |",
            end.t - run.request_at
        );
    } else {
        println!("| path: cycle time | not landed within 120 s |");
    }
    println!("| path: least true clearance (load corners to the profile) | {least:.2} m |");
    println!("| path: sway over the landing | {:.0} mm |", residual * 1e3);
    println!(
        "| path: end error (load vs target) | {:.0} mm |",
        (end.view.load_x - end.view.target).abs() * 1e3
    );
    println!("| path: fastest lowering over the last metre | {landing_speed:.2} m/s |");
}

/// `path_xz.svg`: the load's bottom along its way over the profile, with the clearance.
pub(super) fn write_path_plot(dir: &Path, run: &PathDemo) -> anyhow::Result<()> {
    let plot_err = |e: plot::PlotError| anyhow::anyhow!("{}: {}", e.path, e.reason);
    let margin: Vec<(f64, f64)> = run
        .outline
        .iter()
        .map(|&(x, h)| (x, h + run.clearance))
        .collect();
    let track: Vec<(f64, f64)> = run
        .samples
        .iter()
        .filter(|p| p.view.load_bottom.is_finite())
        .map(|p| (p.view.load_x, p.view.load_bottom))
        .collect();
    let file = dir.join("path_xz.svg");
    plot::write_svg(
        &file,
        Chart {
            title: "Path mode through the daemon: the load's path over the ship profile (antisway demo)",
            x_label: "trolley direction [m]",
            y_label: "height above the quay [m]",
        },
        &[
            Series::line("profile (chassis, deck, stacks)", run.outline.clone()).color((90, 90, 90)),
            Series::dashed(format!("profile + {} m clearance", run.clearance), margin)
                .color((150, 150, 150)),
            Series::line("load bottom, path mode (daemon over Modbus)", track),
        ],
    )
    .map_err(plot_err)?;
    println!("path plot: {}", file.display());
    Ok(())
}
