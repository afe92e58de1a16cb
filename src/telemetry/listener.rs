//! The telemetry HTTP accept loop with bounded resources: a connection cap (lowered so that
//! half of the file-descriptor limit stays free for the PLC link), a header-read timeout
//! (slowloris), one request per connection (no idle keep-alive), a lifetime bound per
//! connection, accept errors survived with a back-off, and a shutdown that does not wait
//! for clients: open connections get a short grace, then they are dropped.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;
use tokio::task::JoinSet;

/// How many file descriptors are kept free for the PLC link, logs and the process itself.
pub const FD_RESERVE: usize = 64;

/// How long open connections may finish after shutdown before they are dropped.
pub const SHUTDOWN_GRACE: Duration = Duration::from_millis(200);

/// Pause after a failed `accept()` (e.g. "too many open files") before the next one.
pub const ACCEPT_BACKOFF: Duration = Duration::from_millis(50);

/// The resource bounds of the telemetry server (`[telemetry]` settings).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HttpLimits {
    /// Most connections open at once (before the file-descriptor cap).
    pub max_connections: usize,
    /// Whole request header within this time, else the connection is closed.
    pub header_timeout: Duration,
}

impl Default for HttpLimits {
    fn default() -> Self {
        Self {
            max_connections: 32,
            header_timeout: Duration::from_secs(2),
        }
    }
}

impl HttpLimits {
    /// The connection cap for a process allowed `nofile` open files: at most the setting,
    /// and at most half of what is left after [`FD_RESERVE`], at least 1.
    pub fn effective_connections(&self, nofile: Option<usize>) -> usize {
        let by_fd = nofile.map_or(usize::MAX, |n| (n.saturating_sub(FD_RESERVE) / 2).max(1));
        self.max_connections.clamp(1, by_fd.max(1))
    }

    /// The longest a connection may live: header, handler and response together.
    pub fn connection_lifetime(&self) -> Duration {
        self.header_timeout.saturating_mul(2) + Duration::from_secs(5)
    }
}

/// The soft `RLIMIT_NOFILE` of this process, from `/proc/self/limits` (Linux); `None`
/// elsewhere or when unlimited.
pub fn open_file_limit() -> Option<usize> {
    let text = std::fs::read_to_string("/proc/self/limits").ok()?;
    parse_open_file_limit(&text)
}

fn parse_open_file_limit(text: &str) -> Option<usize> {
    let line = text.lines().find(|l| l.starts_with("Max open files"))?;
    line.trim_start_matches("Max open files")
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Serves `app` on `listener` until `shutdown` resolves. Never returns an error: accept
/// failures are logged (rate-limited) and retried after [`ACCEPT_BACKOFF`].
pub async fn run<F>(listener: TcpListener, app: Router, limits: HttpLimits, shutdown: F)
where
    F: Future<Output = ()> + Send + 'static,
{
    let cap = limits.effective_connections(open_file_limit());
    let permits = Arc::new(Semaphore::new(cap));
    let lifetime = limits.connection_lifetime();
    let service = TowerToHyperService::new(app);
    let mut conns = JoinSet::new();
    let mut refused: u64 = 0;
    let mut refused_logged_at: Option<tokio::time::Instant> = None;
    let mut accept_errors: u64 = 0;
    tokio::pin!(shutdown);
    tracing::debug!(
        max_connections = cap,
        header_timeout_ms = limits.header_timeout.as_millis() as u64,
        "telemetry HTTP limits"
    );
    loop {
        // Reap finished connections so the set does not grow.
        while conns.try_join_next().is_some() {}
        let accepted = tokio::select! {
            biased;
            () = &mut shutdown => break,
            a = listener.accept() => a,
        };
        let stream = match accepted {
            Ok((stream, _peer)) => stream,
            Err(e) => {
                accept_errors += 1;
                if accept_errors.is_power_of_two() {
                    tracing::warn!(error = %e, errors = accept_errors, "telemetry HTTP accept failed; backing off");
                }
                tokio::time::sleep(ACCEPT_BACKOFF).await;
                continue;
            }
        };
        let Ok(permit) = permits.clone().try_acquire_owned() else {
            // Over the cap: close at once (the client sees a reset or EOF).
            refused += 1;
            let now = tokio::time::Instant::now();
            if refused_logged_at.is_none_or(|t| now.duration_since(t) >= Duration::from_secs(10)) {
                tracing::warn!(
                    max_connections = cap,
                    refused,
                    "telemetry HTTP connection cap reached; refusing connections"
                );
                refused_logged_at = Some(now);
            }
            drop(stream);
            continue;
        };
        let _ = stream.set_nodelay(true);
        let service = service.clone();
        let header_timeout = limits.header_timeout;
        conns.spawn(async move {
            let conn = http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(header_timeout)
                .keep_alive(false)
                .serve_connection(TokioIo::new(stream), service);
            let _ = tokio::time::timeout(lifetime, conn).await;
            drop(permit);
        });
    }
    drop(listener);
    // Open requests get a short grace; then they are dropped (the daemon must exit within
    // a second of SIGTERM whatever a client does).
    let drain = async { while conns.join_next().await.is_some() {} };
    if tokio::time::timeout(SHUTDOWN_GRACE, drain).await.is_err() {
        tracing::debug!(
            open = conns.len(),
            "telemetry HTTP connections dropped at shutdown"
        );
        conns.abort_all();
        while conns.join_next().await.is_some() {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cap_leaves_half_the_descriptors_free() {
        let l = HttpLimits {
            max_connections: 4096,
            header_timeout: Duration::from_secs(1),
        };
        assert_eq!(l.effective_connections(Some(1024)), 480);
        assert_eq!(l.effective_connections(Some(64)), 1);
        assert_eq!(l.effective_connections(None), 4096);
        let l = HttpLimits::default();
        assert_eq!(l.effective_connections(Some(1024)), 32);
    }

    #[test]
    fn parses_the_open_file_limit() {
        let text = "Limit                     Soft Limit           Hard Limit           Units     \n\
                    Max processes             63704                63704                processes \n\
                    Max open files            1024                 524288               files     \n";
        assert_eq!(parse_open_file_limit(text), Some(1024));
        assert_eq!(
            parse_open_file_limit("Max open files unlimited unlimited files"),
            None
        );
        assert_eq!(parse_open_file_limit(""), None);
    }
}
