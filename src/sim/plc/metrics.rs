//! The simulated PLC's own Prometheus metrics (`antisway sim --metrics ADDR`): scan time,
//! connected clients, requests, and the plant's counters. Read from a [`SimHandle`] at
//! scrape time; nothing is updated on the Modbus path.

use prometheus::{Encoder, Gauge, IntCounter, IntGauge, Registry, TextEncoder};

use super::server::SimHandle;

/// Content type of [`SimMetrics::encode`].
pub const CONTENT_TYPE: &str = prometheus::TEXT_FORMAT;

/// The metric handles; [`SimMetrics::encode`] refreshes them from the handle.
pub struct SimMetrics {
    registry: Registry,
    handle: SimHandle,
    connected: IntGauge,
    scan: Gauge,
    crane_time: Gauge,
    connections: IntCounter,
    requests: IntCounter,
    exceptions: IntCounter,
    scans: IntCounter,
    watchdog_trips: IntCounter,
    handovers: IntCounter,
    slipped: IntCounter,
}

impl std::fmt::Debug for SimMetrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimMetrics").finish_non_exhaustive()
    }
}

fn reg<C: prometheus::core::Collector + Clone + 'static>(
    r: &Registry,
    c: C,
) -> Result<C, prometheus::Error> {
    r.register(Box::new(c.clone()))?;
    Ok(c)
}

/// Raise a counter to `total` (never down: the sources only grow).
fn raise(c: &IntCounter, total: u64) {
    let now = c.get();
    if total > now {
        c.inc_by(total - now);
    }
}

impl SimMetrics {
    pub fn new(handle: SimHandle) -> Result<Self, prometheus::Error> {
        let r = Registry::new();
        let counter = |name: &str, help: &str| reg(&r, IntCounter::new(name, help)?);
        Ok(Self {
            connected: reg(
                &r,
                IntGauge::new(
                    "antisway_sim_connected_clients",
                    "Modbus TCP clients connected now.",
                )?,
            )?,
            scan: reg(
                &r,
                Gauge::new(
                    "antisway_sim_scan_duration_seconds",
                    "Wall time of the last PLC scan (register refresh).",
                )?,
            )?,
            crane_time: reg(
                &r,
                Gauge::new(
                    "antisway_sim_crane_time_seconds",
                    "Simulated crane time since start.",
                )?,
            )?,
            connections: counter(
                "antisway_sim_connections_total",
                "Modbus TCP connections accepted.",
            )?,
            requests: counter(
                "antisway_sim_requests_total",
                "Modbus requests answered (normal responses and exceptions).",
            )?,
            exceptions: counter(
                "antisway_sim_exceptions_total",
                "Modbus requests answered with an exception.",
            )?,
            scans: counter("antisway_sim_scans_total", "PLC scans run.")?,
            watchdog_trips: counter(
                "antisway_sim_watchdog_trips_total",
                "Daemon heartbeat watchdog trips (drive handed back to the operator).",
            )?,
            handovers: counter(
                "antisway_sim_handovers_total",
                "Drive source changes between operator and daemon.",
            )?,
            slipped: counter(
                "antisway_sim_slipped_steps_total",
                "Physics steps dropped because the host could not keep up.",
            )?,
            registry: r,
            handle,
        })
    }

    /// Refresh from the running simulator and render the text exposition.
    pub fn encode(&self) -> String {
        let stats = self.handle.stats();
        let snap = self.handle.snapshot();
        self.connected
            .set(i64::try_from(stats.connected).unwrap_or(i64::MAX));
        self.scan.set(stats.last_scan_ns as f64 * 1e-9);
        self.crane_time.set(snap.time);
        raise(&self.connections, stats.connections);
        raise(&self.requests, stats.requests);
        raise(&self.exceptions, stats.exceptions);
        raise(&self.scans, snap.scans);
        raise(&self.watchdog_trips, snap.watchdog_trips);
        raise(&self.handovers, snap.handovers);
        raise(&self.slipped, snap.slipped_steps);
        let mut buf = Vec::new();
        // The text encoder only fails on a writer error; a Vec does not fail.
        let _ = TextEncoder::new().encode(&self.registry.gather(), &mut buf);
        String::from_utf8_lossy(&buf).into_owned()
    }
}
