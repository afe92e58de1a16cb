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

use antisway::daemon::service::{self, ServiceOptions, ServiceSummary};
use antisway::daemon::shutdown;
use antisway::daemon::stats::{self, quantile};
use antisway::telemetry::{logging, Notifier};

use super::bench_baseline::{self as baseline, Baseline};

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
    let record = bench.map(|b| (b * 1000.0 / s.cycle.period_ms).ceil() as usize + 16);
    let cpu0 = stats::process_cpu_time();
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
    let cpu1 = stats::process_cpu_time();
    if let Some(secs) = bench {
        // The yardstick in the same run: a bare tokio-modbus loop, same PLC, same period,
        // same thread settings, right after the daemon (at most 60 s).
        let bare = baseline::run(&s, Duration::from_secs_f64(secs.min(60.0)));
        print_bench(&s, &summary, cpu0, cpu1, bare);
    }
    Ok(())
}

fn print_bench(
    s: &antisway::settings::Settings,
    r: &ServiceSummary,
    cpu0: Option<Duration>,
    cpu1: Option<Duration>,
    bare: Result<Baseline, String>,
) {
    let us = |v: f64| v * 1e6;
    let st = &r.stats;
    let cpu = match (cpu0, cpu1) {
        (Some(a), Some(b)) => 100.0 * b.saturating_sub(a).as_secs_f64() / r.wall.as_secs_f64(),
        _ => f64::NAN,
    };
    let (rss, peak) = stats::process_rss().unwrap_or((0, 0));
    let pct = |n: u64| 100.0 * n as f64 / (st.cycles.max(1)) as f64;
    println!(
        "antisway run --bench-seconds {:.0}: period {} ms ({:.0} Hz), PLC {}, realtime_priority {}",
        r.wall.as_secs_f64(),
        s.cycle.period_ms,
        1000.0 / s.cycle.period_ms,
        s.plc.address,
        s.cycle.realtime_priority
    );
    println!("| metric | daemon cycle | bare tokio-modbus loop | ratio |");
    println!("|---|---|---|---|");
    let (bare_lat, bare_line) = match &bare {
        Ok(b) => (
            b.latency.clone(),
            format!(
                "{} ({} failed, {} overruns)",
                b.latency.len(),
                b.failed,
                b.overruns
            ),
        ),
        Err(e) => (Vec::new(), format!("not run: {e}")),
    };
    println!(
        "| cycles | {} ({} with a fault) | {bare_line} | |",
        st.cycles, st.faulted
    );
    for (name, q) in [("p50", 0.5), ("p99", 0.99), ("p99.9", 0.999), ("max", 1.0)] {
        let d = quantile(&st.latency, q);
        let b = quantile(&bare_lat, q);
        println!(
            "| latency read->write {name} | {:.1} us | {:.1} us | {:.2} |",
            us(d),
            us(b),
            d / b
        );
    }
    println!(
        "| wake-up after the deadline p50 / p99 / p99.9 | {:.1} / {:.1} / {:.1} us | | |",
        us(quantile(&st.wake, 0.5)),
        us(quantile(&st.wake, 0.99)),
        us(quantile(&st.wake, 0.999))
    );
    println!(
        "| period jitter p50 / p99 | {:.1} / {:.1} us | | |",
        us(quantile(&st.jitter, 0.5)),
        us(quantile(&st.jitter, 0.99))
    );
    println!(
        "| overruns (ended after the next deadline) | {} ({:.3} %) | | |",
        st.overruns,
        pct(st.overruns)
    );
    println!("| skipped deadlines | {} | | |", st.skipped);
    println!("| coasted cycles | {} | | |", st.coasted);
    println!(
        "| stale-input FAULTs (link / time to live) | {} | | |",
        st.stale_faults
    );
    println!("| CPU (daemon process) | {cpu:.2} % of one core | | |");
    println!(
        "| RSS now / peak | {:.1} MB / {:.1} MB | | |",
        rss as f64 / 1e6,
        peak as f64 / 1e6
    );
    println!("| bypass written at stop | {} | | |", r.bypass_written);
}
