//! The cycle thread's own log subscriber: the same format and filter as the process's
//! (`telemetry.log_format`, `RUST_LOG` / `telemetry.log_level`), but each formatted line goes
//! into the bounded log queue ([`EventSender`]) for the publisher to write, so a slow stderr
//! (a full pipe, a busy journal) never stalls a cycle. A full queue drops the line and counts
//! it.

use std::io;

use tracing_subscriber::fmt::MakeWriter;

use crate::settings::TelemetrySettings;
use crate::telemetry::logging;

use super::publish::{CycleEvent, EventSender};

/// Writes each formatted line into the queue.
#[derive(Debug, Clone)]
pub struct QueueWriter(EventSender);

impl io::Write for QueueWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.send(CycleEvent::Line(buf.to_vec()));
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl<'a> MakeWriter<'a> for QueueWriter {
    type Writer = QueueWriter;
    fn make_writer(&'a self) -> Self::Writer {
        self.clone()
    }
}

/// Installs the queue subscriber as the calling thread's default, if the process logs at
/// all (a global subscriber is set); the guard keeps it in force.
pub fn install(
    telemetry: &TelemetrySettings,
    events: &EventSender,
) -> Option<tracing::subscriber::DefaultGuard> {
    if !tracing::dispatcher::has_been_set() {
        return None;
    }
    let rust_log = std::env::var("RUST_LOG").ok();
    let filter = logging::resolve_filter(rust_log.as_deref(), Some(&telemetry.log_level)).ok()?;
    let sub = logging::subscriber(telemetry.log_format, filter, QueueWriter(events.clone()));
    Some(tracing::subscriber::set_default(sub))
}
