//! The telemetry HTTP accept loop with bounded resources: a connection cap (lowered so that
//! half of the file-descriptor limit stays free for the PLC link), a header-read timeout
//! (slowloris), one request per connection (no idle keep-alive), a lifetime bound per
//! connection, accept errors survived with a back-off, and a shutdown that does not wait
//! for clients: open connections get a short grace, then they are dropped.
//!
//! The monitoring endpoints answer whatever other clients do. A connection is IDLE until
//! its first byte arrives (seen with a peek, at accept or as soon as its task runs),
//! SPEAKING until its request header is complete, BUSY once its request is handled. At
//! the cap (or at the per-peer cap, for that peer's connections) the oldest IDLE connection
//! is closed to make room for the new one, else the oldest SPEAKING one; a BUSY one is
//! never closed for another. So idle sockets, however many and however fast they come
//! back, cannot keep a `/healthz` or `/metrics` request out: its request arrives with the
//! connection, which is therefore never the one closed, and it is answered in well under
//! a millisecond. Only when every slot is busy (a flood of complete requests) is a new
//! connection refused.

use std::collections::VecDeque;
use std::future::Future;
use std::net::IpAddr;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;

use axum::Router;
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::task::{AbortHandle, JoinSet};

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
    /// Most connections open at once from one peer address (before the overall cap).
    pub max_connections_per_peer: usize,
}

impl Default for HttpLimits {
    fn default() -> Self {
        Self {
            max_connections: 256,
            header_timeout: Duration::from_secs(2),
            max_connections_per_peer: 128,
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

/// A connection's state, shared by the accept loop and the connection's task.
const IDLE: u8 = 0;
const BUSY: u8 = 1;
const DONE: u8 = 2;
const SPEAKING: u8 = 3;

/// Whether bytes are waiting on the socket (a non-blocking peek; nothing is consumed).
fn has_data(stream: &tokio::net::TcpStream) -> bool {
    let mut byte = [std::mem::MaybeUninit::<u8>::uninit(); 1];
    matches!(socket2::SockRef::from(stream).peek(&mut byte), Ok(n) if n > 0)
}

/// The connection task's mark: `DONE` when it ends, however it ends (also when aborted).
struct DoneOnDrop(Arc<AtomicU8>);

impl Drop for DoneOnDrop {
    fn drop(&mut self) {
        self.0.store(DONE, Ordering::Relaxed);
    }
}

/// The app as the connection's service: the first request marks the connection busy.
#[derive(Clone)]
struct Marked<S> {
    inner: S,
    state: Arc<AtomicU8>,
}

impl<S, R> tower_service::Service<R> for Marked<S>
where
    S: tower_service::Service<R>,
{
    type Response = S::Response;
    type Error = S::Error;
    type Future = S::Future;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), Self::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, req: R) -> Self::Future {
        self.state.store(BUSY, Ordering::Relaxed);
        self.inner.call(req)
    }
}

/// One open connection, as the accept loop sees it.
struct Slot {
    peer: IpAddr,
    state: Arc<AtomicU8>,
    abort: AbortHandle,
}

/// The open connections, oldest first.
#[derive(Default)]
struct Slots(VecDeque<Slot>);

impl Slots {
    fn prune(&mut self) {
        self.0.retain(|s| s.state.load(Ordering::Relaxed) != DONE);
    }

    fn open_from(&self, peer: IpAddr) -> usize {
        self.0.iter().filter(|s| s.peer == peer).count()
    }

    /// Closes the oldest idle connection (of `peer`, if given), else the oldest one still
    /// sending its header; false: every one is busy.
    fn evict_oldest_idle(&mut self, peer: Option<IpAddr>) -> bool {
        let oldest_in = |state: u8| {
            self.0.iter().position(|s| {
                peer.is_none_or(|p| p == s.peer) && s.state.load(Ordering::Relaxed) == state
            })
        };
        let found = oldest_in(IDLE).or_else(|| oldest_in(SPEAKING));
        match found.and_then(|i| self.0.remove(i)) {
            Some(slot) => {
                slot.abort.abort();
                true
            }
            None => false,
        }
    }
}

/// What the accept loop did with connections over a cap (logged at most every 10 s).
#[derive(Debug, Default)]
struct Overflow {
    evicted: u64,
    refused: u64,
    logged_at: Option<tokio::time::Instant>,
}

impl Overflow {
    fn note(&mut self, evicted: bool, cap: usize, per_peer: usize) {
        if evicted {
            self.evicted += 1;
        } else {
            self.refused += 1;
        }
        let now = tokio::time::Instant::now();
        if self
            .logged_at
            .is_none_or(|t| now.duration_since(t) >= Duration::from_secs(10))
        {
            tracing::warn!(
                max_connections = cap,
                max_connections_per_peer = per_peer,
                evicted_idle = self.evicted,
                refused_busy = self.refused,
                "telemetry HTTP connection cap reached: the oldest idle connections are closed for new ones (counts since start)"
            );
            self.logged_at = Some(now);
        }
    }
}

/// Serves `app` on `listener` until `shutdown` resolves. Never returns an error: accept
/// failures are logged (rate-limited) and retried after [`ACCEPT_BACKOFF`].
pub async fn run<F>(listener: TcpListener, app: Router, limits: HttpLimits, shutdown: F)
where
    F: Future<Output = ()> + Send + 'static,
{
    let cap = limits.effective_connections(open_file_limit());
    let per_peer = limits.max_connections_per_peer.clamp(1, cap);
    let lifetime = limits.connection_lifetime();
    let mut conns = JoinSet::new();
    let mut slots = Slots::default();
    let mut overflow = Overflow::default();
    let mut accept_errors: u64 = 0;
    tokio::pin!(shutdown);
    tracing::debug!(
        max_connections = cap,
        max_connections_per_peer = per_peer,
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
        let (stream, peer) = match accepted {
            Ok(a) => a,
            Err(e) => {
                accept_errors += 1;
                if accept_errors.is_power_of_two() {
                    tracing::warn!(error = %e, errors = accept_errors, "telemetry HTTP accept failed; backing off");
                }
                tokio::time::sleep(ACCEPT_BACKOFF).await;
                continue;
            }
        };
        let peer = peer.ip();
        slots.prune();
        let full = if slots.open_from(peer) >= per_peer {
            Some(Some(peer))
        } else if slots.0.len() >= cap {
            Some(None)
        } else {
            None
        };
        if let Some(scope) = full {
            let evicted = slots.evict_oldest_idle(scope);
            overflow.note(evicted, cap, per_peer);
            if !evicted {
                // Every slot is busy with a request: close the new one (reset or EOF).
                drop(stream);
                continue;
            }
        }
        let _ = stream.set_nodelay(true);
        let state = Arc::new(AtomicU8::new(if has_data(&stream) {
            SPEAKING
        } else {
            IDLE
        }));
        let service = TowerToHyperService::new(Marked {
            inner: app.clone(),
            state: state.clone(),
        });
        let header_timeout = limits.header_timeout;
        let done = DoneOnDrop(state.clone());
        let marks = state.clone();
        let abort = conns.spawn(async move {
            let _done = done;
            // The first byte makes the connection SPEAKING (no longer the first to go); a
            // connection that sends nothing within the header timeout is closed.
            let mut byte = [0u8; 1];
            match tokio::time::timeout(header_timeout, stream.peek(&mut byte)).await {
                Ok(Ok(n)) if n > 0 => {
                    let _ = marks.compare_exchange(
                        IDLE,
                        SPEAKING,
                        Ordering::Relaxed,
                        Ordering::Relaxed,
                    );
                }
                _ => return,
            }
            let conn = http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(header_timeout)
                .keep_alive(false)
                .serve_connection(TokioIo::new(stream), service);
            let _ = tokio::time::timeout(lifetime, conn).await;
        });
        slots.0.push_back(Slot { peer, state, abort });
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
            max_connections_per_peer: 4096,
        };
        assert_eq!(l.effective_connections(Some(1024)), 480);
        assert_eq!(l.effective_connections(Some(64)), 1);
        assert_eq!(l.effective_connections(None), 4096);
        let l = HttpLimits::default();
        assert_eq!(l.effective_connections(Some(1024)), 256);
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
