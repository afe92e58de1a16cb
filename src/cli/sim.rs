//! `antisway sim`: the simulated crane PLC, a Modbus TCP server, until Ctrl-C / SIGTERM.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use antisway::sim::metrics::{SimMetrics, CONTENT_TYPE as METRICS_CONTENT_TYPE};
use antisway::sim::{SimError, SimServer};

use super::UsageError;

#[derive(Debug, Args)]
pub struct SimArgs {
    /// Settings file (TOML); its [sim], [plc.map] and [crane] sections apply. Default:
    /// /etc/antisway/antisway.toml if present, else config/default.toml if present, else
    /// built-in defaults; ANTISWAY__SECTION__KEY environment variables override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Modbus TCP listen address (sim.bind), e.g. 127.0.0.1:5020; port 0 = any free port.
    #[arg(long, value_name = "ADDR")]
    pub bind: Option<String>,
    /// Crane time per wall-clock time (sim.speed), 0.01 ..= 100.
    #[arg(long, value_name = "N")]
    pub speed: Option<f64>,
    /// Scenario file with the operator program (sim.scenario_file).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// PLC control word at start (sim.control_word): 0 off, 1 enable, 3 enable + shadow;
    /// decimal or 0x hex.
    #[arg(long, value_name = "N", value_parser = parse_word)]
    pub control_word: Option<u16>,
    /// Daemon-heartbeat watchdog [ms of wall time] (sim.watchdog_ms).
    #[arg(long, value_name = "MS")]
    pub watchdog_ms: Option<f64>,
    /// A fixed operator trolley demand [m/s^2] instead of the scenario's program.
    #[arg(long, value_name = "A", allow_negative_numbers = true)]
    pub demand: Option<f64>,
    /// No sway sensor: the sway register reads NaN (or the map's sentinel).
    #[arg(long)]
    pub no_sensor: bool,
    /// Serve the simulator's own /metrics and /healthz on this address (e.g.
    /// 127.0.0.1:9188): scan time, connected clients, requests. Off by default.
    #[arg(long, value_name = "ADDR")]
    pub metrics: Option<String>,
}

fn parse_word(s: &str) -> Result<u16, String> {
    let r = match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(hex) => u16::from_str_radix(hex, 16),
        None => s.parse::<u16>(),
    };
    r.map_err(|e| format!("{s:?} is not a 16-bit word ({e})"))
}

/// Errors the user fixes by changing a setting or an argument exit with code 2.
fn usage(e: SimError) -> anyhow::Error {
    match e {
        SimError::Setting { .. }
        | SimError::Config { .. }
        | SimError::Scenario(_)
        | SimError::Map(_) => UsageError(e.to_string()).into(),
        // A busy or unbindable port exits 3 (cli::EXIT_BIND), not 2: it may free itself.
        other => other.into(),
    }
}

pub fn run(args: SimArgs) -> anyhow::Result<()> {
    // The same layers and validation as `antisway run` (file, then ANTISWAY__* variables).
    let loaded = super::check_config::load(args.config.as_deref())?;
    let mut cfg = antisway::sim::SimConfig::from_settings(&loaded.settings);
    let s = &mut cfg.settings;
    if let Some(b) = args.bind {
        s.bind = b;
    }
    if let Some(v) = args.speed {
        s.speed = v;
    }
    if let Some(f) = args.scenario {
        s.scenario_file = f.display().to_string();
    }
    if let Some(w) = args.control_word {
        s.control_word = w;
    }
    if let Some(w) = args.watchdog_ms {
        s.watchdog_ms = w;
    }
    if args.demand.is_some() {
        s.operator_demand = args.demand;
    }
    if args.no_sensor {
        s.sensor_present = Some(false);
    }
    s.validate().map_err(|e| usage(e.into()))?;
    let metrics_bind = match &args.metrics {
        Some(a) => Some(a.parse::<std::net::SocketAddr>().map_err(|e| {
            UsageError(format!("--metrics: {a:?} is not an ip:port address ({e})"))
        })?),
        None => None,
    };
    let scenario = cfg.scenario().map_err(usage)?;
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .try_init();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the tokio runtime")?;
    runtime.block_on(async move {
        let server = SimServer::bind_with_path(&cfg.settings, &scenario, &cfg.map, &cfg.path, &cfg.profile)
            .await
            .map_err(usage)?;
        let metrics = match metrics_bind {
            Some(addr) => Some(serve_metrics(addr, server.handle()).await?),
            None => None,
        };
        let s = &cfg.settings;
        // One line on stdout that scripts can parse for the real port.
        println!(
            "antisway sim: Modbus TCP on {} (scenario {}, speed {}x, watchdog {} ms wall = {:.0} ms crane, control word {:#x})",
            server.local_addr(),
            scenario.name,
            s.speed,
            s.watchdog_ms,
            s.watchdog_crane_seconds() * 1000.0,
            s.control_word
        );
        if let Some((local, _)) = &metrics {
            println!("antisway sim: metrics on http://{local}/metrics");
        }
        let last = server.run(shutdown_signal()).await?;
        println!(
            "antisway sim: stopped at crane time {:.3} s after {} scans ({} watchdog trips, {} handovers, {} physics steps slipped)",
            last.time,
            last.scans,
            last.watchdog_trips,
            last.handovers,
            last.slipped_steps
        );
        Ok(())
    })
}

/// `/metrics` (the simulator's [`SimMetrics`]) and `/healthz` on `addr`, on its own task;
/// returns the bound address.
async fn serve_metrics(
    addr: std::net::SocketAddr,
    handle: antisway::sim::SimHandle,
) -> anyhow::Result<(std::net::SocketAddr, tokio::task::JoinHandle<()>)> {
    use axum::http::header;
    use axum::routing::get;
    let metrics = std::sync::Arc::new(SimMetrics::new(handle).context("simulator metrics")?);
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|source| antisway::telemetry::HttpError::Bind { addr, source })?;
    let local = listener.local_addr().unwrap_or(addr);
    let app = axum::Router::new()
        .route(
            "/metrics",
            get(move || {
                let m = std::sync::Arc::clone(&metrics);
                async move { ([(header::CONTENT_TYPE, METRICS_CONTENT_TYPE)], m.encode()) }
            }),
        )
        .route("/healthz", get(|| async { "ok" }));
    Ok((
        local,
        tokio::spawn(async move {
            if let Err(e) = axum::serve(listener, app).await {
                tracing::warn!(error = %e, "simulator metrics server stopped");
            }
        }),
    ))
}

/// Ctrl-C or SIGTERM (systemd, docker stop).
async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {},
                    _ = term.recv() => {},
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}
