//! The whole daemon as one async function: telemetry HTTP, PLC session, control loop, and
//! the shutdown write. `antisway run`, `antisway demo` and the integration tests call this.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use thiserror::Error;
use tokio::sync::watch;

use crate::plc::session::Session;
use crate::settings::Settings;
use crate::telemetry::{HttpServer, Notifier, Readiness};

use super::core::CycleCore;
use super::cycle;
use super::link::{session_settings, PlcLink};
use super::publish::{daemon_metrics, LiveContext, PublishContext, Publisher, Snapshot};
use super::recording::FlightRecorder;
use super::shutdown;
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
}

impl Default for ServiceOptions {
    fn default() -> Self {
        Self {
            notifier: Arc::new(Notifier::disabled()),
            snapshot: None,
            record: None,
            on_http: None,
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
    let period = Duration::from_secs_f64(settings.cycle.period_ms / 1000.0);
    let mut core = CycleCore::new(settings)?;
    let mut session = Session::new(session_settings(&settings.plc), &settings.plc.map)?;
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
    let ctx = PublishContext {
        period,
        metrics: metrics.clone(),
        readiness: readiness.clone(),
        notifier: opts.notifier.clone(),
        status_interval: Duration::from_secs_f64(settings.telemetry.status_interval_ms / 1000.0),
        snapshot: opts.snapshot,
        record: opts.record,
        live: Some(LiveContext {
            board: live.clone(),
            time_scale: settings.cycle.time_scale,
            payload_arm: settings.crane.r,
            epoch: Instant::now(),
        }),
    };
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
    let epoch = Instant::now();
    let publisher = Publisher::new(ctx, session.reconnects());
    let summary = cycle::run(
        &mut session,
        &mut core,
        publisher,
        period,
        epoch,
        recorder.as_ref().map(|(r, _)| r),
        stop,
    )
    .await;
    let wall = epoch.elapsed();

    if let Err(e) = opts.notifier.stopping() {
        tracing::debug!(error = %e, "systemd STOPPING=1 not delivered");
    }
    let limit = Duration::from_secs_f64(settings.plc.request_timeout_ms / 1000.0 * 2.0)
        .max(Duration::from_millis(50));
    let bypass_written = match shutdown::write_bypass(
        &mut session,
        &mut core,
        summary.last_now,
        limit,
    )
    .await
    {
        Ok(()) => {
            tracing::info!(
                "bypass status written (ACTIVE cleared); the PLC drives from the operator demand"
            );
            true
        }
        Err(e) => {
            tracing::warn!(error = %e, "could not write the bypass status; the PLC falls back on its heartbeat watchdog");
            false
        }
    };
    session.disconnect().await;
    if let Some((_, thread)) = recorder {
        thread.stop();
    }
    let _ = http_stop_tx.send(());
    if let Err(e) = http.wait().await {
        tracing::warn!(error = %e, "telemetry server stopped with an error");
    }
    Ok(ServiceSummary {
        stats: summary.stats,
        wall,
        bypass_written,
    })
}
