//! Why the metrics registry could not be built (its own file: `metrics` and `process` both
//! return it, and neither imports the other for it).

use std::time::Duration;

use thiserror::Error;

/// Building the registry failed (a bad cycle period, or a programming error in a name).
#[derive(Debug, Error)]
pub enum MetricsError {
    /// The cycle period must be finite and > 0: the histogram buckets are derived from it.
    #[error("cycle period must be > 0 to size the cycle-duration histogram buckets (got {0:?})")]
    InvalidCyclePeriod(Duration),
    /// The prometheus crate rejected a metric definition or label value.
    #[error("prometheus metric definition rejected: {0}")]
    Prometheus(#[from] prometheus::Error),
}
