//! Telemetry shell: Prometheus metrics, the `/metrics` `/healthz` `/readyz` HTTP server,
//! structured logs and systemd notifications.
//!
//! Nothing here is on the control path's critical decisions: the control loop pushes numbers
//! into [`metrics::Metrics`] and [`http::Readiness`] (atomics, no allocation, no locks per
//! cycle) and the HTTP server reads them on its own tasks.

pub mod commissioning;
pub mod http;
pub mod listener;
pub mod live;
pub mod logging;
pub mod metrics;
pub mod metrics_error;
mod process;
pub mod systemd;

pub use http::{
    serve, serve_with, serve_with_live, HttpError, HttpLimits, HttpServer, Readiness, ReadyState,
    DEFAULT_BIND,
};
pub use logging::{LogFormat, LoggingError};
pub use metrics::{CycleSample, Metrics, MetricsError, ModbusErrorKind, ModbusOp};
pub use systemd::{Notifier, SystemdError};
