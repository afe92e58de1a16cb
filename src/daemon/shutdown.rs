//! Graceful shutdown: on SIGTERM/SIGINT write the bypass registers (ACTIVE cleared, command =
//! operator demand) so the PLC takes over at once, instead of waiting for its heartbeat
//! watchdog to expire.

use std::time::Duration;

use super::core::CycleCore;
use super::link::{LinkError, PlcLink};

/// Resolves on the first SIGTERM or SIGINT (Ctrl-C). If the signal handlers cannot be
/// installed, resolves never (the daemon then stops only by SIGKILL; logged).
pub async fn signal() {
    use tokio::signal::unix::{signal, SignalKind};
    let term = signal(SignalKind::terminate());
    let int = signal(SignalKind::interrupt());
    match (term, int) {
        (Ok(mut term), Ok(mut int)) => {
            tokio::select! {
                _ = term.recv() => tracing::info!("SIGTERM received: stopping"),
                _ = int.recv() => tracing::info!("SIGINT received: stopping"),
            }
        }
        (Err(e), _) | (_, Err(e)) => {
            tracing::error!(error = %e, "cannot install SIGTERM/SIGINT handlers");
            std::future::pending::<()>().await;
        }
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
