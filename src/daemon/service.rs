//! The whole daemon as one async function: telemetry HTTP, PLC session, control loop, and
//! the shutdown write. `antisway run`, `antisway demo` and the integration tests call this.
//!
//! Two schedulers: the control cycle runs on an OS thread of its own ([`super::cycle`], a
//! current-thread runtime for the Modbus I/O, optional SCHED_FIFO / CPU pinning / locked
//! memory); HTTP, metrics rendering, logging and systemd run on the caller's runtime (the
//! [`Publisher`], polled every `max(period, 10 ms)`, at most 100 ms). The cycle never waits
//! on them: it hands over a snapshot (triple buffer) and log events (bounded queue).

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use std::sync::atomic::{AtomicBool, Ordering};
use thiserror::Error;

use tokio::sync::watch;

use crate::plc::session::Session;
use crate::settings::Settings;
use crate::telemetry::{HttpServer, Notifier, Readiness};

use super::core::CycleCore;
use super::cycle::{CycleRunner, LoopSummary, PathIo};
use super::cycle_log;
use super::link::{session_settings, PlcLink};
use super::path_planner::{self, PlannerThread};
use super::publish::LiveContext;
use super::publish::{daemon_metrics, handoff, CycleSink, PublishContext, Publisher, Snapshot};
use super::realtime;
use super::recorder_writer::FlightRecorder;
use super::stats::CycleStats;
use crate::telemetry::commissioning::CommissioningMetrics;
use crate::telemetry::live::LiveBoard;

/// The daemon could not start.
#[derive(Debug, Error)]
pub enum ServiceError {
    #[error("controller: {0}")]
    Controller(#[from] crate::control::ControlError),
    #[error("register map: {0}")]
    Map(#[from] crate::plc::MapError),
    #[error("metrics: {0}")]
    Metrics(#[from] crate::telemetry::MetricsError),
    #[error("{0}")]
    Http(#[from] crate::telemetry::HttpError),
    #[error("telemetry.bind: not an ip:port address: {0}")]
    Bind(String),
    #[error("cannot start the control cycle thread: {0}")]
    Thread(#[from] std::io::Error),
    #[error("the control cycle thread ended without a summary (panicked)")]
    CycleLost,
    #[error("path mode: {0}")]
    Path(String),
}

/// Path mode's planner thread and the profile block of the settings.
fn path_io(settings: &Settings) -> Result<Option<PathIo>, ServiceError> {
    let (planner, block) = path_planner::for_settings(settings).map_err(ServiceError::Path)?;
    Ok(Some(PathIo::new(PlannerThread::spawn(planner)?, block)))
}

/// Optional hooks for callers other than systemd.
pub struct ServiceOptions {
    /// systemd notifier (`Notifier::from_env()` for `antisway run`).
    pub notifier: Arc<Notifier>,
    /// Live per-cycle snapshot (demo display).
    pub snapshot: Option<watch::Sender<Snapshot>>,
    /// Record timing samples for this many cycles (bench mode).
    pub record: Option<usize>,
    /// Called once the HTTP server is bound, with its address.
    pub on_http: Option<Box<dyn FnOnce(SocketAddr) + Send>>,
    /// Called once with the flight recorder (None when `recorder.seconds` is 0), e.g. to
    /// dump it on SIGUSR1.
    pub on_recorder: Option<Box<dyn FnOnce(Option<FlightRecorder>) + Send>>,
}

impl Default for ServiceOptions {
    fn default() -> Self {
        Self {
            notifier: Arc::new(Notifier::disabled()),
            snapshot: None,
            record: None,
            on_http: None,
            on_recorder: None,
        }
    }
}

/// What a finished run reports.
#[derive(Debug)]
pub struct ServiceSummary {
    pub stats: CycleStats,
    pub wall: Duration,
    /// The shutdown bypass write succeeded.
    pub bypass_written: bool,
}

/// Runs the daemon until `stop` resolves, then writes the bypass registers and returns.
/// Settings must have been validated ([`crate::settings::load`] does).
pub async fn run<S>(
    settings: &Settings,
    opts: ServiceOptions,
    stop: S,
) -> Result<ServiceSummary, ServiceError>
where
    S: Future<Output = ()>,
{
    let period = settings.cycle.wall_period();
    let core = CycleCore::new(settings)?;
    let session = Session::new(session_settings(&settings.plc), &settings.plc.map)?;
    let path_io = path_io(settings)?;
    let metrics = Arc::new(daemon_metrics(period)?);
    // /readyz says "stalled" when no cycle completed for 5 periods (at least 100 ms).
    let readiness = Arc::new(Readiness::new((period * 5).max(Duration::from_millis(100))));
    let bind: SocketAddr = settings
        .telemetry
        .bind
        .parse()
        .map_err(|_| ServiceError::Bind(settings.telemetry.bind.clone()))?;
    let (http_stop_tx, http_stop_rx) = tokio::sync::oneshot::channel::<()>();
    let live = Arc::new(LiveBoard::default());
    let http: HttpServer = crate::telemetry::serve_with_live(
        bind,
        metrics.clone(),
        readiness.clone(),
        settings.telemetry.http_limits(),
        live.clone(),
        async {
            let _ = http_stop_rx.await;
        },
    )
    .await?;
    tracing::info!(
        metrics = %format!("http://{}/metrics", http.local_addr()),
        plc = %settings.plc.address,
        period_ms = settings.cycle.period_ms,
        "antisway daemon starting"
    );
    if let Some(f) = opts.on_http {
        f(http.local_addr());
    }

    let (cycle_end, publish_end) = handoff(metrics.clone());
    let sink = CycleSink::new(
        period,
        metrics.clone(),
        readiness.clone(),
        cycle_end,
        opts.record,
        session.reconnects(),
    )
    .with_live(LiveContext {
        board: live.clone(),
        time_scale: settings.cycle.time_scale,
        epoch: Instant::now(),
    });
    // The flight recorder: the cycle pushes, its own thread writes files and runs the
    // online model check.
    let commissioning = match CommissioningMetrics::register(metrics.registry()) {
        Ok(m) => Some(m),
        Err(e) => {
            tracing::warn!(error = %e, "recorder metrics not registered");
            None
        }
    };
    let recorder = match FlightRecorder::start(settings, commissioning, Some(live.clone())) {
        Ok(r) => r,
        Err(e) => {
            tracing::warn!(error = %e, "flight recorder not started; running without it");
            None
        }
    };
    let (recorder, recorder_thread) = match recorder {
        Some((r, t)) => (Some(r), Some(t)),
        None => (None, None),
    };
    if let Some(f) = opts.on_recorder {
        f(recorder.clone());
    }
    let mut publisher = Publisher::new(
        PublishContext {
            notifier: opts.notifier.clone(),
            status_interval: Duration::from_secs_f64(
                settings.telemetry.status_interval_ms / 1000.0,
            ),
            snapshot: opts.snapshot,
        },
        publish_end,
    );
    let stop_flag = Arc::new(AtomicBool::new(false));
    let epoch = Instant::now();
    let (done_tx, mut done_rx) = tokio::sync::oneshot::channel::<LoopSummary>();
    let cycle_settings = settings.cycle.clone();
    let telemetry = settings.telemetry.clone();
    let limit = Duration::from_secs_f64(settings.plc.request_timeout_ms / 1000.0 * 2.0)
        .max(Duration::from_millis(50));
    let budget = read_budget(settings);
    let flag = stop_flag.clone();
    let cycle_recorder = recorder.clone();
    let thread = std::thread::Builder::new()
        .name("antisway-cycle".into())
        .spawn(move || {
            let _log = cycle_log::install(&telemetry, sink.events());
            let applied = realtime::apply_to_current_thread(&cycle_settings);
            tracing::info!(
                priority = applied.priority,
                cpus = ?applied.cpus,
                memory_locked = applied.memory_locked,
                read_budget_ms = budget.as_secs_f64() * 1000.0,
                "control cycle thread started"
            );
            match CycleRunner::new(session, core, sink, period, budget, epoch, flag) {
                Ok(runner) => {
                    let mut runner = runner.with_recorder(cycle_recorder).with_path(path_io);
                    runner.run(None);
                    let _ = done_tx.send(runner.shutdown(limit));
                }
                Err(e) => tracing::error!(error = %e, "cannot build the control cycle's runtime"),
            }
        })?;

    // The publisher on this runtime until `stop`.
    let every = period
        .max(Duration::from_millis(10))
        .min(Duration::from_millis(100));
    let mut tick = tokio::time::interval(every);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    tokio::pin!(stop);
    let mut early = None;
    loop {
        tokio::select! {
            () = &mut stop => break,
            r = &mut done_rx => { early = Some(r); break; }
            _ = tick.tick() => publisher.poll(Instant::now()),
        }
    }
    stop_flag.store(true, Ordering::Release);
    thread.thread().unpark();
    if let Err(e) = opts.notifier.stopping() {
        tracing::debug!(error = %e, "systemd STOPPING=1 not delivered");
    }
    // Keep publishing (the shutdown's log lines) until the cycle thread hands back.
    let summary = match early {
        Some(r) => r,
        None => loop {
            tokio::select! {
                r = &mut done_rx => break r,
                _ = tick.tick() => publisher.poll(Instant::now()),
            }
        },
    };
    publisher.poll(Instant::now());
    let wall = epoch.elapsed();
    let summary = summary.map_err(|_| ServiceError::CycleLost)?;
    if summary.bypass_written {
        tracing::info!(
            "bypass status written (ACTIVE cleared); the PLC drives from the operator demand"
        );
    }
    if let Some(t) = recorder_thread {
        t.stop();
    }
    let _ = http_stop_tx.send(());
    if let Err(e) = http.wait().await {
        tracing::warn!(error = %e, "telemetry server stopped with an error");
    }
    Ok(ServiceSummary {
        stats: summary.stats,
        wall,
        bypass_written: summary.bypass_written,
    })
}

/// How long a cycle waits for a read: the request timeout, but at most half the coast
/// window (a reply not back by then is a missing read; the cycle coasts on), and not less
/// than 1 ms.
pub fn read_budget(settings: &Settings) -> Duration {
    let timeout = settings.plc.request_timeout_ms;
    let coast = settings.cycle.max_coast_ms;
    let ms = if coast > 0.0 {
        timeout.min(coast / 2.0)
    } else {
        timeout
    };
    Duration::from_secs_f64(ms.max(1.0) / 1000.0)
}
