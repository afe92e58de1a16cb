//! Metrics of the flight recorder and of the online model check (docs/commissioning.md).
//! Registered in the daemon's registry beside the cycle metrics; updated from the
//! recorder's writer thread, never from the control cycle.

use prometheus::{Gauge, IntCounter, IntGauge, Registry};

use super::MetricsError;

/// Consecutive model checks off by more than this fraction raise
/// `antisway_model_period_off_consecutive` (the alert fires at 10).
pub const MODEL_TOLERANCE: f64 = 0.02;

/// See the module docs.
#[derive(Clone)]
pub struct CommissioningMetrics {
    pub period_measured: Gauge,
    pub period_model: Gauge,
    pub error_ratio: Gauge,
    pub checks: IntCounter,
    pub off_consecutive: IntGauge,
    pub records_dropped: IntCounter,
    pub files: IntCounter,
    pub write_errors: IntCounter,
    pub seconds_held: Gauge,
    /// 1 while the recording directory takes files, 0 once a probe or a write failed
    /// there, NaN before the first probe (recorder off).
    pub writable: Gauge,
}

impl std::fmt::Debug for CommissioningMetrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CommissioningMetrics")
            .finish_non_exhaustive()
    }
}

impl CommissioningMetrics {
    /// Registers every series in `registry`. Counters start at 0; the model-check gauges
    /// and `antisway_recorder_writable` are NaN until there is something to say (a
    /// plausible 0 would read as a measurement).
    pub fn register(registry: &Registry) -> Result<Self, MetricsError> {
        let gauge = |n: &str, h: &str| -> Result<Gauge, MetricsError> {
            let g = Gauge::new(n, h)?;
            registry.register(Box::new(g.clone()))?;
            Ok(g)
        };
        let counter = |n: &str, h: &str| -> Result<IntCounter, MetricsError> {
            let c = IntCounter::new(n, h)?;
            registry.register(Box::new(c.clone()))?;
            Ok(c)
        };
        let off = IntGauge::new(
            "antisway_model_period_off_consecutive",
            "Consecutive free-sway checks whose model period was off by more than 2 %.",
        )?;
        registry.register(Box::new(off.clone()))?;
        let metrics = Self {
            period_measured: gauge(
                "antisway_sway_period_measured_seconds",
                "Free-sway period measured after the last move (sway sensor).",
            )?,
            period_model: gauge(
                "antisway_sway_period_model_seconds",
                "Period of the model in use over the same free sway.",
            )?,
            error_ratio: gauge(
                "antisway_model_period_error_ratio",
                "(model - measured) / measured period of the last free-sway check.",
            )?,
            checks: counter(
                "antisway_model_period_checks_total",
                "Free sways timed against the model.",
            )?,
            off_consecutive: off,
            records_dropped: counter(
                "antisway_recorder_records_dropped_total",
                "Cycles the flight recorder could not record (its writer held the ring).",
            )?,
            files: counter(
                "antisway_recorder_files_total",
                "Recording files written (FAULT and requested dumps, continuous files).",
            )?,
            write_errors: counter(
                "antisway_recorder_write_errors_total",
                "Recording files that could not be written (the directory check at start included).",
            )?,
            seconds_held: gauge(
                "antisway_recorder_seconds_held",
                "Crane time the flight recorder's ring holds now.",
            )?,
            writable: gauge(
                "antisway_recorder_writable",
                "1 if the recording directory takes files, 0 if the start-up probe or the last write failed there (NaN: not probed, recorder off).",
            )?,
        };
        for g in [
            &metrics.period_measured,
            &metrics.period_model,
            &metrics.error_ratio,
            &metrics.writable,
        ] {
            g.set(f64::NAN);
        }
        Ok(metrics)
    }

    /// Publishes one model check.
    pub fn model_check(&self, measured: f64, model: f64, error_ratio: f64) {
        self.period_measured.set(measured);
        self.period_model.set(model);
        self.error_ratio.set(error_ratio);
        self.checks.inc();
        if error_ratio.abs() > MODEL_TOLERANCE {
            self.off_consecutive.inc();
        } else {
            self.off_consecutive.set(0);
        }
    }
}
