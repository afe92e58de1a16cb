//! Graceful shutdown: on SIGTERM/SIGINT (and every other terminating signal) write the bypass registers (ACTIVE cleared, command =
//! operator demand) so the PLC takes over at once, instead of waiting for its heartbeat
//! watchdog to expire.

use std::time::Duration;

use super::core::CycleCore;
use super::link::{LinkError, PlcLink};
use super::recorder_writer::{DumpReason, FlightRecorder};

/// What a catchable signal means to the daemon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalAction {
    /// Stop like SIGTERM: the bypass registers are written, then the process exits 0.
    Stop,
    /// Logged and otherwise ignored (the daemon keeps running).
    Ignore,
    /// Write the flight recorder's ring to a file (the daemon keeps running).
    DumpRecorder,
}

/// Where the recorder is found once the daemon has built it (SIGUSR1 arrives any time).
pub type RecorderSlot = std::sync::Arc<std::sync::OnceLock<Option<FlightRecorder>>>;

/// The meaning of every catchable signal whose default action would end the process
/// (docs/daemon.md, "Signals"):
/// - SIGTERM, SIGINT, SIGQUIT and every other terminating signal (SIGALRM, SIGVTALRM,
///   SIGPROF, SIGXCPU, SIGXFSZ, SIGPWR, SIGSTKFLT, SIGIO, the real-time signals): stop like
///   SIGTERM, bypass written first;
/// - SIGHUP: ignored with a log line (the settings are read at start only; restart the
///   service to apply new ones), so a hang-up never stops the crane's anti-sway silently;
/// - SIGUSR1: write the flight recorder's ring to `recorder.dir` (docs/commissioning.md);
/// - SIGUSR2: ignored with a log line (reserved).
///
/// SIGPIPE is ignored by the Rust runtime; SIGKILL and SIGSTOP cannot be caught; SIGSEGV,
/// SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGTRAP and SIGSYS are faults of the process itself (the
/// PLC's heartbeat watchdog covers them).
pub fn signal_table() -> Vec<(i32, &'static str, SignalAction)> {
    use SignalAction::{Ignore, Stop};
    let mut t = vec![
        (libc::SIGTERM, "SIGTERM", Stop),
        (libc::SIGINT, "SIGINT", Stop),
        (libc::SIGQUIT, "SIGQUIT", Stop),
        (libc::SIGHUP, "SIGHUP", Ignore),
        (libc::SIGUSR1, "SIGUSR1", SignalAction::DumpRecorder),
        (libc::SIGUSR2, "SIGUSR2", Ignore),
        (libc::SIGALRM, "SIGALRM", Stop),
        (libc::SIGVTALRM, "SIGVTALRM", Stop),
        (libc::SIGPROF, "SIGPROF", Stop),
        (libc::SIGXCPU, "SIGXCPU", Stop),
        (libc::SIGXFSZ, "SIGXFSZ", Stop),
        (libc::SIGIO, "SIGIO", Stop),
    ];
    #[cfg(any(target_os = "linux", target_os = "android"))]
    {
        t.push((libc::SIGPWR, "SIGPWR", Stop));
        t.push((libc::SIGSTKFLT, "SIGSTKFLT", Stop));
        for n in libc::SIGRTMIN()..=libc::SIGRTMAX() {
            t.push((n, "a real-time signal", Stop));
        }
    }
    t
}

/// Installs the handlers of [`signal_table`] NOW (call it inside the runtime, before the
/// daemon starts, so no signal finds the default action) and returns a future that
/// resolves on the first signal whose action is [`SignalAction::Stop`]. A handler that
/// cannot be installed is logged; if none can, the future never resolves (the daemon then
/// stops only by SIGKILL).
pub fn signal() -> impl std::future::Future<Output = ()> + Send + 'static {
    signal_with(RecorderSlot::default())
}

/// [`signal`], with SIGUSR1 dumping the recorder found in `recorder` (once set).
pub fn signal_with(
    recorder: RecorderSlot,
) -> impl std::future::Future<Output = ()> + Send + 'static {
    use tokio::signal::unix::{signal, SignalKind};
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<(i32, &'static str, SignalAction)>();
    let mut installed = 0;
    for (n, name, action) in signal_table() {
        match signal(SignalKind::from_raw(n)) {
            Ok(mut s) => {
                installed += 1;
                let tx = tx.clone();
                tokio::spawn(async move {
                    while s.recv().await.is_some() {
                        if tx.send((n, name, action)).is_err() {
                            break;
                        }
                    }
                });
            }
            Err(e) => tracing::warn!(signal = n, error = %e, "cannot install a handler for {name}"),
        }
    }
    drop(tx);
    if installed == 0 {
        tracing::error!("cannot install any signal handler");
    }
    async move {
        while let Some((n, name, action)) = rx.recv().await {
            match action {
                SignalAction::Stop => {
                    tracing::info!(signal = n, "{name} received: stopping (bypass first)");
                    return;
                }
                SignalAction::Ignore if n == libc::SIGHUP => tracing::info!(
                    signal = n,
                    "SIGHUP received: ignored (settings are read at start only; restart the service to apply new ones)"
                ),
                SignalAction::Ignore => {
                    tracing::info!(signal = n, "{name} received: ignored (reserved)")
                }
                SignalAction::DumpRecorder => match recorder.get() {
                    Some(Some(r)) => {
                        tracing::info!(signal = n, "{name} received: writing the flight recording");
                        r.request(DumpReason::Requested);
                    }
                    _ => tracing::info!(
                        signal = n,
                        "{name} received: no flight recorder running (recorder.seconds = 0, or not started yet)"
                    ),
                },
            }
        }
        std::future::pending::<()>().await;
    }
}

/// Writes the bypass registers once (bounded by `limit`). Returns the write's result for the
/// log; the caller exits 0 either way (if the PLC is unreachable its own heartbeat watchdog
/// takes over).
pub async fn write_bypass<L: PlcLink>(
    link: &mut L,
    core: &mut CycleCore,
    now: f64,
    limit: Duration,
) -> Result<(), LinkError> {
    let out = core.shutdown_outputs(now);
    match tokio::time::timeout(limit, link.write(&out)).await {
        Ok(r) => r,
        Err(_) => Err(LinkError::new(
            super::link::LinkErrorKind::Timeout,
            format!(
                "bypass write not acknowledged within {} ms",
                limit.as_millis()
            ),
        )),
    }
}
