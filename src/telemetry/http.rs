//! The telemetry HTTP server: `/metrics`, `/healthz`, `/readyz`.
//!
//! It runs on its own tokio tasks and only reads shared state ([`Metrics`] and [`Readiness`]),
//! so a slow or hostile scraper can never delay the control cycle. Bind to loopback by
//! default: the endpoints carry no secrets but are not meant for the plant network unless an
//! operator chooses so.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use thiserror::Error;
use tokio::task::JoinHandle;

pub use super::listener::HttpLimits;
use super::live::LiveBoard;
use super::metrics::{Metrics, CONTENT_TYPE};
use crate::control::io::Mode;

/// Default bind address of the telemetry server: loopback only.
pub const DEFAULT_BIND: &str = "127.0.0.1:9187";

/// The telemetry server could not start or stopped with an error.
#[derive(Debug, Error)]
pub enum HttpError {
    /// Binding the listen socket failed (address in use, not local, no permission).
    #[error("cannot listen for telemetry HTTP on {addr}: {source} (change the telemetry bind address or free the port)")]
    Bind {
        /// The address we tried.
        addr: SocketAddr,
        /// The OS error.
        source: std::io::Error,
    },
    /// The server loop failed after it started.
    #[error("telemetry HTTP server failed: {0}")]
    Serve(std::io::Error),
    /// The server task panicked or was cancelled.
    #[error("telemetry HTTP server task ended abnormally: {0}")]
    Task(#[from] tokio::task::JoinError),
}

/// Liveness/readiness state shared between the control loop (writer) and `/readyz` (reader).
///
/// All fields are atomics: the loop's per-cycle [`Readiness::cycle_completed`] is one clock read
/// and one relaxed store.
#[derive(Debug)]
pub struct Readiness {
    epoch: Instant,
    stale_after: Duration,
    plc_connected: AtomicBool,
    /// Nanoseconds since `epoch` of the last completed cycle, plus one; 0 = never.
    last_cycle: AtomicU64,
    mode: AtomicU8,
}

/// The answer of `/readyz`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadyState {
    /// PLC connected, cycling recently, not in FAULT.
    Ready(Mode),
    /// The Modbus TCP connection to the PLC is down.
    PlcDisconnected,
    /// No control cycle has completed yet.
    NoCycleYet,
    /// The last completed cycle is older than the stale bound.
    Stalled(Duration),
    /// Connected and cycling, but the controller is in FAULT (bypass).
    Fault,
}

impl ReadyState {
    /// True for [`ReadyState::Ready`].
    pub fn is_ready(&self) -> bool {
        matches!(self, ReadyState::Ready(_))
    }
}

impl std::fmt::Display for ReadyState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadyState::Ready(m) => write!(f, "ready: mode {}", m.as_str()),
            ReadyState::PlcDisconnected => write!(f, "not ready: PLC not connected (mode fault)"),
            ReadyState::NoCycleYet => write!(f, "not ready: no control cycle completed yet"),
            ReadyState::Stalled(age) => write!(
                f,
                "not ready: control loop stalled, last cycle {} ms ago",
                age.as_millis()
            ),
            ReadyState::Fault => {
                write!(f, "not ready: mode fault (bypass), see logs for the reason")
            }
        }
    }
}

fn mode_to_u8(mode: Mode) -> u8 {
    match mode {
        Mode::Off => 0,
        Mode::Shadow => 1,
        Mode::Active => 2,
        Mode::Fault => 3,
    }
}

fn mode_from_u8(v: u8) -> Mode {
    match v {
        1 => Mode::Shadow,
        2 => Mode::Active,
        3 => Mode::Fault,
        _ => Mode::Off,
    }
}

impl Readiness {
    /// New state: PLC disconnected, no cycle yet, mode off. `/readyz` reports "stalled" when
    /// the last cycle is older than `stale_after` (a few cycle periods, e.g. the input
    /// staleness bound).
    pub fn new(stale_after: Duration) -> Self {
        Self {
            epoch: Instant::now(),
            stale_after,
            plc_connected: AtomicBool::new(false),
            last_cycle: AtomicU64::new(0),
            mode: AtomicU8::new(mode_to_u8(Mode::Off)),
        }
    }

    /// Record whether the PLC connection is up.
    pub fn set_plc_connected(&self, connected: bool) {
        self.plc_connected.store(connected, Ordering::Relaxed);
    }

    /// Record the current mode.
    pub fn set_mode(&self, mode: Mode) {
        self.mode.store(mode_to_u8(mode), Ordering::Relaxed);
    }

    /// Record that a control cycle completed now.
    pub fn cycle_completed(&self) {
        self.cycle_completed_at(Instant::now());
    }

    /// Record that a control cycle completed at `at` (the loop usually has the instant).
    pub fn cycle_completed_at(&self, at: Instant) {
        let ns = u64::try_from(at.saturating_duration_since(self.epoch).as_nanos())
            .unwrap_or(u64::MAX - 1);
        self.last_cycle
            .store(ns.saturating_add(1), Ordering::Relaxed);
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        mode_from_u8(self.mode.load(Ordering::Relaxed))
    }

    /// Readiness now.
    pub fn readiness(&self) -> ReadyState {
        self.readiness_at(Instant::now())
    }

    /// Readiness as seen at `now`.
    pub fn readiness_at(&self, now: Instant) -> ReadyState {
        if !self.plc_connected.load(Ordering::Relaxed) {
            return ReadyState::PlcDisconnected;
        }
        let last = self.last_cycle.load(Ordering::Relaxed);
        if last == 0 {
            return ReadyState::NoCycleYet;
        }
        let last_at = self.epoch + Duration::from_nanos(last - 1);
        let age = now.saturating_duration_since(last_at);
        if age > self.stale_after {
            return ReadyState::Stalled(age);
        }
        match self.mode() {
            Mode::Fault => ReadyState::Fault,
            m => ReadyState::Ready(m),
        }
    }
}

/// One rendering of the exposition and when it started.
type Rendering = (Instant, Arc<String>);

#[derive(Clone)]
struct AppState {
    metrics: Arc<Metrics>,
    readiness: Arc<Readiness>,
    /// The last rendering and when it started: one rendering at a time, shared by every
    /// scrape that was waiting for it.
    rendered: Arc<tokio::sync::Mutex<Option<Rendering>>>,
}

/// Renders the exposition, at most one rendering at a time: a scrape that arrives while
/// another renders waits (without a thread) and takes a rendering that started after it
/// arrived, so N concurrent scrapers cost one blocking thread, not N, and nobody gets data
/// older than their own request.
async fn render(s: &AppState) -> Result<Arc<String>, tokio::task::JoinError> {
    let arrived = Instant::now();
    let mut slot = s.rendered.lock().await;
    if let Some((started, body)) = slot.as_ref() {
        if *started >= arrived {
            return Ok(body.clone());
        }
    }
    let started = Instant::now();
    // Encoding takes a few hundred microseconds (`cargo bench --bench telemetry`): on the
    // blocking pool (one thread at most, see above) so it never occupies an async worker.
    let metrics = s.metrics.clone();
    let body = Arc::new(tokio::task::spawn_blocking(move || metrics.encode()).await?);
    *slot = Some((started, body.clone()));
    Ok(body)
}

async fn metrics_handler(State(s): State<AppState>) -> Response {
    match render(&s).await {
        Ok(body) => (
            [
                (header::CONTENT_TYPE, CONTENT_TYPE),
                (header::CACHE_CONTROL, "no-store"),
            ],
            String::clone(&body),
        )
            .into_response(),
        Err(e) => {
            tracing::error!(error = %e, "metrics encoding task failed");
            (
                StatusCode::INTERNAL_SERVER_ERROR,
                format!("metrics encoding failed: {e}\n"),
            )
                .into_response()
        }
    }
}

async fn healthz_handler() -> Response {
    (
        [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
        "ok\n",
    )
        .into_response()
}

async fn readyz_handler(State(s): State<AppState>) -> Response {
    let r = s.readiness.readiness();
    let code = if r.is_ready() {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    (
        code,
        [
            (header::CONTENT_TYPE, "text/plain; charset=utf-8"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        format!("{r}\n"),
    )
        .into_response()
}

/// A running telemetry server.
#[derive(Debug)]
pub struct HttpServer {
    local_addr: SocketAddr,
    task: JoinHandle<Result<(), HttpError>>,
}

impl HttpServer {
    /// The address actually bound (useful with port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Wait until the server stops (after the shutdown future resolves; open requests get a
    /// short grace, then are dropped).
    pub async fn wait(self) -> Result<(), HttpError> {
        self.task.await?
    }
}

/// Bind `bind` and serve `/metrics`, `/healthz` and `/readyz` until `shutdown` resolves,
/// with the default [`HttpLimits`]. See [`serve_with`].
pub async fn serve<F>(
    bind: SocketAddr,
    metrics: Arc<Metrics>,
    readiness: Arc<Readiness>,
    shutdown: F,
) -> Result<HttpServer, HttpError>
where
    F: Future<Output = ()> + Send + 'static,
{
    serve_with(bind, metrics, readiness, HttpLimits::default(), shutdown).await
}

/// Bind `bind` and serve `/metrics`, `/healthz` and `/readyz` until `shutdown` resolves,
/// within `limits` (connection cap, header timeout; see [`super::listener`]). After
/// `shutdown` open connections get [`super::listener::SHUTDOWN_GRACE`], then are dropped.
///
/// Returns once the socket is bound, so a bad bind address fails here, before the daemon
/// reports ready. Must be called inside a tokio runtime.
pub async fn serve_with<F>(
    bind: SocketAddr,
    metrics: Arc<Metrics>,
    readiness: Arc<Readiness>,
    limits: HttpLimits,
    shutdown: F,
) -> Result<HttpServer, HttpError>
where
    F: Future<Output = ()> + Send + 'static,
{
    serve_with_live(bind, metrics, readiness, limits, Arc::default(), shutdown).await
}

/// [`serve_with`] and the `/live` page fed from `live`.
pub async fn serve_with_live<F>(
    bind: SocketAddr,
    metrics: Arc<Metrics>,
    readiness: Arc<Readiness>,
    limits: HttpLimits,
    live: Arc<LiveBoard>,
    shutdown: F,
) -> Result<HttpServer, HttpError>
where
    F: Future<Output = ()> + Send + 'static,
{
    let listener = tokio::net::TcpListener::bind(bind)
        .await
        .map_err(|source| HttpError::Bind { addr: bind, source })?;
    let local_addr = listener
        .local_addr()
        .map_err(|source| HttpError::Bind { addr: bind, source })?;
    let live_state = Arc::new(super::live::LiveState::new(live));
    let app = Router::new()
        .route("/metrics", get(metrics_handler))
        .route("/healthz", get(healthz_handler))
        .route("/readyz", get(readyz_handler))
        .with_state(AppState {
            metrics,
            readiness,
            rendered: Arc::new(tokio::sync::Mutex::new(None)),
        })
        .merge({
            let state = live_state.clone();
            Router::new()
                .route("/live", get(super::live::page))
                .route("/live.json", get(super::live::json))
                .route("/live/history.json", get(super::live::history))
                .with_state(state)
        });
    let task = tokio::spawn(async move {
        // The /live history, sampled for as long as the server runs.
        let history = tokio::spawn(super::live::keep_history(live_state));
        super::listener::run(listener, app, limits, shutdown).await;
        history.abort();
        Ok(())
    });
    tracing::info!(%local_addr, "telemetry HTTP listening (/metrics /healthz /readyz /live)");
    Ok(HttpServer { local_addr, task })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readiness_sequence() {
        let h = Readiness::new(Duration::from_millis(50));
        let t0 = Instant::now();
        assert_eq!(h.readiness_at(t0), ReadyState::PlcDisconnected);
        h.set_plc_connected(true);
        assert_eq!(h.readiness_at(t0), ReadyState::NoCycleYet);
        h.set_mode(Mode::Active);
        h.cycle_completed_at(t0);
        assert_eq!(
            h.readiness_at(t0 + Duration::from_millis(20)),
            ReadyState::Ready(Mode::Active)
        );
        let later = t0 + Duration::from_millis(80);
        match h.readiness_at(later) {
            ReadyState::Stalled(age) => assert!(age >= Duration::from_millis(79), "{age:?}"),
            other => panic!("expected stalled, got {other:?}"),
        }
        h.cycle_completed_at(later);
        h.set_mode(Mode::Fault);
        assert_eq!(h.readiness_at(later), ReadyState::Fault);
        h.set_mode(Mode::Shadow);
        assert_eq!(h.readiness_at(later), ReadyState::Ready(Mode::Shadow));
        h.set_plc_connected(false);
        assert_eq!(h.readiness_at(later), ReadyState::PlcDisconnected);
    }

    #[test]
    fn mode_roundtrips_through_the_atomic() {
        let h = Readiness::new(Duration::from_secs(1));
        for m in Mode::ALL {
            h.set_mode(m);
            assert_eq!(h.mode(), m);
        }
    }

    #[test]
    fn readiness_text_names_the_reason() {
        assert_eq!(
            ReadyState::Ready(Mode::Active).to_string(),
            "ready: mode active"
        );
        assert!(ReadyState::PlcDisconnected
            .to_string()
            .contains("PLC not connected"));
        assert!(ReadyState::Stalled(Duration::from_millis(1500))
            .to_string()
            .contains("1500 ms"));
    }
}
