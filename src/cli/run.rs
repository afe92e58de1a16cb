//! `antisway run [--config FILE]`: the daemon. Settings are validated before anything starts
//! (exit 2 with the key named); SIGTERM/SIGINT write the bypass status and exit 0.
//!
//! `--bench-seconds N` runs for N seconds and prints a timing/footprint table (cycle latency
//! read -> write p50/p99, period jitter p99, overruns, CPU, RSS) instead of running forever.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use clap::Args;

use antisway::daemon::service::{self, ServiceOptions};
use antisway::daemon::shutdown;
use antisway::telemetry::{logging, Notifier};

use super::bench_baseline as baseline;
use super::bench_report::{print_bench, process_cpu_time};

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Settings file (TOML). Default: /etc/antisway/antisway.toml if present, else
    /// config/default.toml if present, else built-in defaults. ANTISWAY__SECTION__KEY
    /// environment variables override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Bench mode: run this many seconds, then print cycle timing, CPU and RSS and exit.
    #[arg(long, value_name = "SECONDS")]
    pub bench_seconds: Option<f64>,
}

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let loaded = super::check_config::load(args.config.as_deref())?;
    let s = loaded.settings;
    if let Some(b) = args.bench_seconds {
        if !(b.is_finite() && b > 0.0 && b <= 86_400.0) {
            return Err(super::UsageError(format!(
                "--bench-seconds: must be between 0 and 86400, got {b}"
            ))
            .into());
        }
    }
    logging::init(s.telemetry.log_format, Some(&s.telemetry.log_level))
        .map_err(|e| super::UsageError(format!("telemetry.log_level: {e}")))?;
    for d in s.deprecated_keys() {
        tracing::warn!(
            key = d.key,
            replaced_by = d.replaced_by,
            "deprecated setting"
        );
    }
    let notifier = match Notifier::from_env() {
        Ok(n) => n,
        Err(e) => {
            tracing::warn!(error = %e, "systemd notification socket unusable; continuing without");
            Notifier::disabled()
        }
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .thread_name("antisway")
        .build()
        .context("cannot start the tokio runtime")?;
    let bench = args.bench_seconds;
    let record = bench.map(|b| (b / s.cycle.wall_period_s()).ceil() as usize + 16);
    let cpu0 = process_cpu_time();
    let summary = rt.block_on(async {
        let slot = shutdown::RecorderSlot::default();
        let set = slot.clone();
        let opts = ServiceOptions {
            notifier: Arc::new(notifier),
            record,
            on_recorder: Some(Box::new(move |r| {
                let _ = set.set(r);
            })),
            ..ServiceOptions::default()
        };
        match bench {
            Some(secs) => {
                let stop = async move {
                    tokio::select! {
                        _ = tokio::time::sleep(Duration::from_secs_f64(secs)) => {}
                        _ = shutdown::signal_with(slot) => {}
                    }
                };
                service::run(&s, opts, stop).await
            }
            None => service::run(&s, opts, shutdown::signal_with(slot)).await,
        }
    })?;
    let cpu1 = process_cpu_time();
    if let Some(secs) = bench {
        // The yardstick in the same run: a bare tokio-modbus loop, same PLC, same period,
        // same thread settings, right after the daemon (at most 60 s).
        let bare = baseline::run(&s, Duration::from_secs_f64(secs.min(60.0)));
        print_bench(&s, &summary, cpu0, cpu1, bare);
    }
    Ok(())
}
