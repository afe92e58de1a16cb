//! `antisway demo`: the simulated crane PLC and the daemon on loopback, in one process, zero
//! setup. Runs the standard container move (50 t at 25 m, 40 m at up to 3 m/s and
//! 0.5 m/s^2) twice from rest: first in bypass (the PLC drives from the operator demand),
//! then with the daemon ACTIVE; shows live progress; ends with a side-by-side summary,
//! SVG plots (sway, sway after the stop zoomed on the ±50 mm band, trolley position,
//! command vs demand) and `runs.csv` in `out/demo/`. Then a path-mode move (65 t from the
//! quay over a 25 m deck stack onto the ship: the PLC requests it with control word bit 3,
//! the daemon plans trolley and hoist) with its figures and `path_xz.svg`, the load's path
//! over the profile with the clearance drawn. `--forever` then keeps the daemon running against the
//! repeating container cycle, metrics served, for the dashboards.
//!
//! The sim runs `--speed` times faster than the wall clock (default 2, so the demo takes
//! about 85 s); the daemon's controller is told the same time scale (`cycle.time_scale`).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use clap::Args;
use tokio::sync::{oneshot, watch};

use antisway::daemon::publish::Snapshot;
use antisway::daemon::service::{self, ServiceOptions};
use antisway::daemon::shutdown;
use antisway::plot::{self, Chart, Extras, Mark, Series};
use antisway::settings::Settings;
use antisway::settings::SimSettings;
use antisway::sim::plc_logic::DriveSource;
use antisway::sim::score::{compute, Sample, Score, ScoreSpec};
use antisway::sim::{RunningSim, Scenario, SimHandle, SimServer};
use antisway::telemetry::logging;

use super::UsageError;

mod path;

use path::{path_run, path_summary, write_path_plot};

/// The standard move, from the scenario grid.
const STANDARD_MOVE: &str = include_str!("../../config/scenarios/grid_50t_25m.toml");
/// The path-mode run: 65 t from the quay over a 25 m deck stack onto the ship.
const PATH_MOVE: &str = include_str!("../../config/scenarios/path_quay_to_ship_65t.toml");
/// Crane time before the trolley starts [s] (daemon connected and switched in by then).
const MOVE_START: f64 = 3.0;
/// The operator's own move time: 40 m at up to 3 m/s and 0.5 m/s^2 (40/3 + 3/0.5) [s].
const MOVE_TIME: f64 = 19.33;
/// Crane time of one controller cycle [s], the daemon's shipped 100 Hz; the wall period is
/// this over the speed (at least 2 ms, so at --speed above 5 the crane cycle grows). The
/// operator demand is sampled once a cycle: each edge of it is seen up to one cycle late,
/// and at 20 ms the difference between two edges' lateness left the joystick run up to
/// about 35 mm from the operator's own move (0.5 m/s^2 x 10 ms x 7 s of cruise).
const CRANE_CYCLE: f64 = 0.01;
/// Crane time between two recorded samples of the demo's own table and plots [s].
const SAMPLE_EVERY: f64 = 0.02;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Crane time per wall-clock time (0.5 to 10). 2 finishes in about 85 s.
    #[arg(long, default_value_t = 2.0)]
    pub speed: f64,
    /// After the two runs keep the sim (repeating container cycle) and the daemon running,
    /// metrics served on telemetry.bind, until Ctrl-C.
    #[arg(long)]
    pub forever: bool,
    /// Where the plot and the CSV go.
    #[arg(long, default_value = "out/demo", value_name = "DIR")]
    pub out: PathBuf,
    /// Settings file (crane, controller, map, telemetry); same layering as `antisway run`.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

/// One recorded run.
struct Run {
    label: &'static str,
    samples: Vec<Sample>,
    score: Score,
}

pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    if !(args.speed.is_finite() && (0.5..=10.0).contains(&args.speed)) {
        return Err(UsageError(format!(
            "--speed: must be between 0.5 and 10, got {}",
            args.speed
        ))
        .into());
    }
    let mut settings = super::check_config::load(args.config.as_deref())?.settings;
    settings.cycle.time_scale = args.speed;
    settings.cycle.period_ms = (CRANE_CYCLE * 1000.0 / args.speed).clamp(2.0, 40.0);
    // The demo's flight recordings go beside its plots unless a directory was chosen.
    if settings.recorder.dir == antisway::settings::RecorderSettings::default().dir {
        settings.recorder.dir = args.out.join("recordings").display().to_string();
    }
    settings
        .validate()
        .map_err(|e| UsageError(format!("settings for --speed {}: {e}", args.speed)))?;
    let filter = std::env::var("RUST_LOG").ok().filter(|s| !s.is_empty());
    logging::init(
        settings.telemetry.log_format,
        Some(filter.as_deref().unwrap_or("warn")),
    )
    .map_err(|e| UsageError(e.to_string()))?;
    let scenario = Scenario::from_toml_str(
        &STANDARD_MOVE.replace("wait = 1.0", &format!("wait = {MOVE_START:.1}")),
        "built-in standard move (grid_50t_25m)",
    )
    .map_err(|e| anyhow::anyhow!("standard move scenario: {e}"))?;

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the tokio runtime")?;
    println!(
        "antisway demo: simulated crane PLC + daemon on loopback, crane time x{} \
         (controller cycle {:.0} ms crane = {:.1} ms wall)",
        args.speed,
        settings.cycle.period_ms * args.speed,
        settings.cycle.period_ms
    );
    println!(
        "standard move: {} — 40 m at up to 3 m/s and 0.5 m/s^2",
        scenario.description
    );
    println!(
        "simulated PLC on {} (sim.bind), daemon metrics on http://{}/metrics (telemetry.bind)",
        settings.sim.bind, settings.telemetry.bind
    );
    // The same move as a positioning move: the PLC publishes the end point as the target
    // (control word bit 2 comes from the simulated PLC's operator program).
    let mut target_scenario = scenario.clone();
    target_scenario.operator.positioning = true;
    let runs = rt.block_on(async {
        let bypass = one_run(&settings, &scenario, args.speed, 0, "bypass").await?;
        let active = one_run(&settings, &scenario, args.speed, 1, "anti-sway").await?;
        let target = one_run(&settings, &target_scenario, args.speed, 1, "target mode").await?;
        anyhow::Ok([bypass, active, target])
    })?;
    summary(&runs);
    write_outputs(&args.out, &runs)?;
    let path_scenario =
        Scenario::from_toml_str(PATH_MOVE, "built-in path move (path_quay_to_ship_65t)")
            .map_err(|e| anyhow::anyhow!("path move scenario: {e}"))?;
    println!(
        "\npath mode: {} (control word bit 3, the daemon plans trolley and hoist)",
        path_scenario.description
    );
    let path = rt.block_on(path_run(&settings, &path_scenario, args.speed))?;
    path_summary(&path);
    write_path_plot(&args.out, &path)?;
    if args.forever {
        rt.block_on(forever(&settings, args.speed))?;
    }
    Ok(())
}

/// A sim on a free loopback port with `control_word`, running `scenario`.
async fn start_sim(
    settings: &Settings,
    scenario: &Scenario,
    speed: f64,
    control_word: u16,
) -> anyhow::Result<RunningSim> {
    // sim.bind (ANTISWAY__SIM__BIND; default 127.0.0.1:5020): the runs follow one another,
    // and the listener re-binds the port at once (SO_REUSEADDR).
    let sim = SimSettings {
        speed,
        control_word,
        ..settings.sim.clone()
    };
    let server = SimServer::bind_with_path(
        &sim,
        scenario,
        &settings.plc.map,
        &settings.path,
        &settings.plc.profile,
    )
    .await
    .map_err(|e| anyhow::Error::new(e).context("simulated PLC"))?;
    Ok(server.spawn())
}

/// The daemon against `addr` until the returned sender fires.
fn start_daemon(
    settings: &Settings,
    addr: std::net::SocketAddr,
) -> (
    oneshot::Sender<()>,
    watch::Receiver<Snapshot>,
    tokio::task::JoinHandle<anyhow::Result<()>>,
) {
    let mut s = settings.clone();
    s.plc.address = addr.to_string();
    let (stop_tx, stop_rx) = oneshot::channel::<()>();
    let (snap_tx, snap_rx) = watch::channel(Snapshot::default());
    let task = tokio::spawn(async move {
        let opts = ServiceOptions {
            snapshot: Some(snap_tx),
            ..ServiceOptions::default()
        };
        service::run(&s, opts, async {
            let _ = stop_rx.await;
        })
        .await
        .map(|_| ())
        .map_err(|e| anyhow::Error::new(e).context("daemon"))
    });
    (stop_tx, snap_rx, task)
}

fn spec() -> ScoreSpec {
    ScoreSpec {
        move_start: MOVE_START,
        gust_end: None,
        stop_speed: 0.05,
        settle_band: 0.05,
        operator_move_time: MOVE_TIME,
    }
}

fn sample(h: &SimHandle) -> Sample {
    let s = h.snapshot();
    Sample {
        t: s.time,
        trolley_position: s.truth.trolley.position,
        trolley_velocity: s.truth.trolley.velocity,
        command: s.drive_command,
        operator_acceleration: s.operator_demand,
        lateral_offset: s.truth.lateral_offset,
        sway_angle: s.truth.sway_angle,
        sway_angle_used: s.daemon.sway_angle,
        frequency_hz: s.daemon.frequency_hz,
        cable_length: s.truth.cable_length,
        mass: s.truth.mass,
        operator_position: s.truth.operator_position,
    }
}

/// One move from rest: bypass (control word 0) or with the daemon ACTIVE (1).
async fn one_run(
    settings: &Settings,
    scenario: &Scenario,
    speed: f64,
    control_word: u16,
    label: &'static str,
) -> anyhow::Result<Run> {
    let sim = start_sim(settings, scenario, speed, control_word).await?;
    let (stop, snap, daemon) = start_daemon(settings, sim.local_addr());
    let handle = sim.handle().clone();
    let tty = std::io::stdout().is_terminal();
    let mut samples: Vec<Sample> = Vec::with_capacity(8192);
    let mut tick = tokio::time::interval(Duration::from_secs_f64(SAMPLE_EVERY / speed));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut last_print = -1.0;
    let print_every = if tty { 0.25 } else { 5.0 } * speed;
    let cap = MOVE_START + 150.0;
    loop {
        tick.tick().await;
        if daemon.is_finished() {
            // It stopped on its own: an error (a busy telemetry port, say), reported below.
            break;
        }
        let s = sample(&handle);
        if samples.last().is_none_or(|p| s.t > p.t) {
            samples.push(s);
        }
        if s.t - last_print >= print_every {
            last_print = s.t;
            live_line(
                label,
                &s,
                &snap.borrow(),
                handle.snapshot().source == DriveSource::Daemon,
                tty,
            );
        }
        // done 31 s after the trolley stopped (or at the cap)
        if s.t > MOVE_START + MOVE_TIME + 31.0 && samples.len() % 50 == 0 {
            let m = compute(&samples, &spec());
            if m.window_complete && m.stop_time + 31.0 <= s.t {
                break;
            }
        }
        if s.t > cap {
            break;
        }
    }
    if tty {
        println!();
    }
    let _ = stop.send(());
    daemon.await.context("daemon task")??;
    let _ = sim.stop().await;
    let score = compute(&samples, &spec());
    Ok(Run {
        label,
        samples,
        score,
    })
}

fn live_line(label: &str, s: &Sample, d: &Snapshot, daemon_drives: bool, tty: bool) {
    let mode = if d.cycles == 0 { "-" } else { d.mode.as_str() };
    let f = if d.frequency_hz > 0.0 {
        format!(
            "{:.4} Hz (T {:5.2} s)",
            d.frequency_hz,
            1.0 / d.frequency_hz
        )
    } else {
        "   -   ".into()
    };
    let line = format!(
        "{label:>9} | t {:6.1} s | trolley {:6.2} m {:5.2} m/s | sway {:+6.3} m | {f} | mode {mode:<6} | drive {}",
        s.t,
        s.trolley_position,
        s.trolley_velocity,
        s.lateral_offset,
        if daemon_drives { "daemon" } else { "operator" }
    );
    let mut out = std::io::stdout().lock();
    if tty {
        let _ = write!(out, "\r{line}\x1b[K");
    } else {
        let _ = writeln!(out, "{line}");
    }
    let _ = out.flush();
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "never".into(), |v| format!("{v:.1} s"))
}

fn summary(runs: &[Run; 3]) {
    let [b, a, t] = [&runs[0].score, &runs[1].score, &runs[2].score];
    let pct = |x: f64, y: f64| {
        if x > 0.0 {
            format!("{:+.0}%", 100.0 * (y - x) / x)
        } else {
            "-".into()
        }
    };
    println!();
    println!(
        "| standard move (50 t, 25 m, 40 m) | bypass | anti-sway, joystick | change | anti-sway, target mode | change |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    println!(
        "| transfer time (move start to trolley stop) | {:.1} s | {:.1} s | {} | {:.1} s | {} |",
        b.transfer_time,
        a.transfer_time,
        pct(b.transfer_time, a.transfer_time),
        t.transfer_time,
        pct(b.transfer_time, t.transfer_time)
    );
    println!(
        "| peak sway during the move | {:.0} mm | {:.0} mm | {} | {:.0} mm | {} |",
        b.peak_sway * 1e3,
        a.peak_sway * 1e3,
        pct(b.peak_sway, a.peak_sway),
        t.peak_sway * 1e3,
        pct(b.peak_sway, t.peak_sway)
    );
    println!(
        "| residual sway (5..30 s after the trolley stops) | {:.0} mm | {:.0} mm | {} | {:.0} mm | {} |",
        b.residual_sway * 1e3,
        a.residual_sway * 1e3,
        pct(b.residual_sway, a.residual_sway),
        t.residual_sway * 1e3,
        pct(b.residual_sway, t.residual_sway)
    );
    println!(
        "| settle time within +-50 mm after the stop | {} | {} | | {} | |",
        fmt_opt(b.settle_time),
        fmt_opt(a.settle_time),
        fmt_opt(t.settle_time)
    );
    println!(
        "| final position error vs the operator's move / the target | {:.3} m | {:.3} m | | {:.3} m | |",
        b.final_position_error, a.final_position_error, t.final_position_error
    );
}

/// Crane time of `t` since the move started [s].
fn since_start(t: f64) -> f64 {
    t - MOVE_START
}

/// The trolley-stop marks of `runs` (series `first + i` has run i's colour).
fn stop_marks(runs: &[&Run], first: usize) -> Vec<Mark> {
    runs.iter()
        .enumerate()
        .map(|(i, r)| Mark::VLine {
            x: since_start(r.score.stop_time),
            series: Some(first + i),
            label: format!(
                "trolley stop, {} ({:.1} s)",
                r.label,
                since_start(r.score.stop_time)
            ),
        })
        .collect()
}

/// The residual windows (5..30 s after each run's stop) of `runs`.
fn window_marks(runs: &[&Run], first: usize) -> Vec<Mark> {
    runs.iter()
        .enumerate()
        .map(|(i, r)| Mark::XSpan {
            x0: since_start(r.score.reference_time + 5.0),
            x1: since_start(r.score.reference_time + 30.0),
            series: Some(first + i),
            label: format!("residual window, {} (5..30 s after its stop)", r.label),
        })
        .collect()
}

/// The tender's band, ±50 mm.
fn band_mark() -> Mark {
    Mark::HBand {
        y0: -0.05,
        y1: 0.05,
        label: "±50 mm band (the goal, from 5 s after the stop)".into(),
    }
}

/// The file names `write_outputs` writes into the output directory.
pub const OUTPUT_FILES: [&str; 5] = [
    "sway.svg",
    "sway_residual.svg",
    "trolley.svg",
    "command.svg",
    "runs.csv",
];

/// The header of `runs.csv`: every column with its unit.
pub const CSV_HEADER: &str =
    "run,t_s,trolley_position_m,trolley_velocity_m_per_s,lateral_offset_m,\
sway_angle_rad,drive_command_m_per_s2,operator_acceleration_m_per_s2,frequency_hz";

fn write_outputs(dir: &Path, runs: &[Run; 3]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let since = |r: &Run, f: fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        r.samples.iter().map(|s| (since_start(s.t), f(s))).collect()
    };
    let plot_err = |e: plot::PlotError| anyhow::anyhow!("{}: {}", e.path, e.reason);
    let [bypass, joystick, target] = [&runs[0], &runs[1], &runs[2]];
    let x_label = "crane time since the move started [s]";

    let sway = dir.join("sway.svg");
    let mut marks = vec![band_mark()];
    marks.extend(stop_marks(&[bypass, joystick, target], 0));
    marks.extend(window_marks(&[joystick, target], 1));
    plot::write_svg_with(
        &sway,
        Chart {
            title: "Standard move: payload sway x - u, bypass vs anti-sway (antisway demo)",
            x_label,
            y_label: "payload - trolley [m]",
        },
        &[
            Series::line(
                "bypass (the PLC drives from the operator's demand)",
                since(bypass, |s| s.lateral_offset),
            ),
            Series::line(
                "anti-sway ACTIVE, joystick",
                since(joystick, |s| s.lateral_offset),
            ),
            Series::line(
                "anti-sway ACTIVE, target mode",
                since(target, |s| s.lateral_offset),
            ),
        ],
        &Extras {
            marks,
            y_range: None,
        },
    )
    .map_err(plot_err)?;

    // The same, zoomed on the band: what is left after the stops.
    let residual = dir.join("sway_residual.svg");
    let mut marks = vec![band_mark()];
    marks.extend(stop_marks(&[joystick, target], 0));
    marks.extend(window_marks(&[joystick, target], 0));
    plot::write_svg_with(
        &residual,
        Chart {
            title: "Standard move: sway left after the stop, anti-sway runs (zoom, ±0.2 m)",
            x_label,
            y_label: "payload - trolley [m]",
        },
        &[
            Series::line(
                "anti-sway ACTIVE, joystick",
                since(joystick, |s| s.lateral_offset),
            )
            .color(plot::palette(1)),
            Series::line(
                "anti-sway ACTIVE, target mode",
                since(target, |s| s.lateral_offset),
            )
            .color(plot::palette(2)),
        ],
        &Extras {
            marks,
            y_range: Some((-0.2, 0.2)),
        },
    )
    .map_err(plot_err)?;

    // Bypass follows the operator's own motion almost exactly: it is drawn wide underneath,
    // the operator's own motion dashed in black on top, so both stay visible.
    let trolley = dir.join("trolley.svg");
    plot::write_svg_with(
        &trolley,
        Chart {
            title: "Standard move: trolley position (antisway demo)",
            x_label,
            y_label: "trolley position [m]",
        },
        &[
            Series::line("bypass", since(bypass, |s| s.trolley_position)).width(6),
            Series::line(
                "anti-sway, joystick",
                since(joystick, |s| s.trolley_position),
            ),
            Series::line(
                "anti-sway, target mode",
                since(target, |s| s.trolley_position),
            ),
            Series::dashed(
                "operator's own motion (its demand through an ideal drive)",
                since(joystick, |s| s.operator_position),
            )
            .color((0, 0, 0)),
        ],
        &Extras {
            marks: stop_marks(&[bypass, joystick, target], 0),
            y_range: None,
        },
    )
    .map_err(plot_err)?;

    let command = dir.join("command.svg");
    plot::write_svg_with(
        &command,
        Chart {
            title: "Standard move: acceleration command to the drive vs the operator's demand",
            x_label,
            y_label: "trolley acceleration [m/s^2]",
        },
        &[
            Series::line(
                "command in bypass (the PLC's ramp and speed loop)",
                since(bypass, |s| s.command),
            )
            .width(4),
            Series::line(
                "command, anti-sway ACTIVE, joystick",
                since(joystick, |s| s.command),
            ),
            Series::line(
                "command, anti-sway ACTIVE, target mode",
                since(target, |s| s.command),
            ),
            Series::dashed(
                "operator's demand (joystick run)",
                since(joystick, |s| s.operator_acceleration),
            )
            .color((0, 0, 0)),
        ],
        &Extras {
            marks: stop_marks(&[bypass, joystick, target], 0),
            y_range: None,
        },
    )
    .map_err(plot_err)?;

    let csv = dir.join("runs.csv");
    let mut text = format!("{CSV_HEADER}\n");
    for r in runs {
        for s in &r.samples {
            text.push_str(&format!(
                "{},{:.3},{:.4},{:.4},{:.4},{:.5},{:.4},{:.4},{:.5}\n",
                r.label,
                s.t,
                s.trolley_position,
                s.trolley_velocity,
                s.lateral_offset,
                s.sway_angle,
                s.command,
                s.operator_acceleration,
                s.frequency_hz
            ));
        }
    }
    std::fs::write(&csv, text).with_context(|| format!("cannot write {}", csv.display()))?;
    println!("\nwrote {} in {}", OUTPUT_FILES.join(", "), dir.display());
    Ok(())
}

/// `--forever`: the repeating container cycle with the daemon ACTIVE until Ctrl-C.
async fn forever(settings: &Settings, speed: f64) -> anyhow::Result<()> {
    let sim_settings = SimSettings {
        speed,
        control_word: 1,
        ..settings.sim.clone()
    };
    let scenario = antisway::sim::simulated_plc::scenario_for(&sim_settings)
        .map_err(|e| anyhow::anyhow!("scenario: {e}"))?;
    let sim = start_sim(settings, &scenario, speed, 1).await?;
    let (stop, snap, daemon) = start_daemon(settings, sim.local_addr());
    println!(
        "\n--forever: repeating container cycle, daemon ACTIVE; metrics on http://{}/metrics \
         (simulated PLC on {}); Ctrl-C to stop",
        settings.telemetry.bind,
        sim.local_addr()
    );
    let handle = sim.handle().clone();
    let tty = std::io::stdout().is_terminal();
    let every = Duration::from_secs_f64(if tty { 0.25 } else { 5.0 });
    let mut tick = tokio::time::interval(every);
    let stop_signal = shutdown::signal();
    tokio::pin!(stop_signal);
    loop {
        tokio::select! {
            () = &mut stop_signal => break,
            _ = tick.tick() => {
                let s = sample(&handle);
                live_line("cycle", &s, &snap.borrow(), handle.snapshot().source == DriveSource::Daemon, tty);
            }
        }
    }
    let _ = stop.send(());
    daemon.await.context("daemon task")??;
    let _ = sim.stop().await;
    println!();
    Ok(())
}
