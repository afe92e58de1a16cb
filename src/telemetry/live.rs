//! `GET /live`: a self-contained page for a laptop at the crane (no CDN, no build step:
//! plain canvas and inline script), polling `GET /live.json` four times a second.
//!
//! The control side writes a [`LiveBoard`] each cycle (relaxed atomic stores: no lock, no
//! allocation); the handler reads it. Read-only: nothing here changes the daemon.

use std::sync::atomic::{AtomicU16, AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;

use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use crate::control::io::Mode;

/// The page (served as is).
pub const PAGE: &str = include_str!("live.html");

/// Names of the status-word bits, for the page (README "PLC contract").
pub const STATUS_BITS: [&str; 14] = [
    "active",
    "shadow",
    "fault",
    "stale input",
    "invalid input",
    "no sway source",
    "command limited",
    "sensorless",
    "sway sensor rejected",
    "positioning",
    "target refused",
    "coasting",
    "mass held",
    "inconsistent",
];

#[derive(Debug, Default)]
struct F64(AtomicU64);

impl F64 {
    fn set(&self, v: f64) {
        self.0.store(v.to_bits(), Ordering::Relaxed);
    }
    fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
}

/// What one cycle published, for `/live.json`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LiveSample {
    /// Crane time [s].
    pub time: f64,
    pub mode: Mode,
    pub status_word: u16,
    /// Payload offset from below the trolley [m] (effective length x sway angle).
    pub sway_offset: f64,
    pub sway_angle: f64,
    pub command: f64,
    pub operator_demand: f64,
    pub frequency_hz: f64,
    pub trolley_position: f64,
    pub cable_length: f64,
}

/// Shared between the cycle (writer) and the HTTP handler (reader).
#[derive(Debug, Default)]
pub struct LiveBoard {
    cycles: AtomicU64,
    time: F64,
    mode: AtomicU8,
    status_word: AtomicU16,
    sway_offset: F64,
    sway_angle: F64,
    command: F64,
    operator_demand: F64,
    frequency_hz: F64,
    trolley_position: F64,
    cable_length: F64,
    measured_period: F64,
    model_period: F64,
    recorder_seconds: F64,
    recorder_files: AtomicU64,
}

fn mode_index(m: Mode) -> u8 {
    match m {
        Mode::Off => 0,
        Mode::Shadow => 1,
        Mode::Active => 2,
        Mode::Fault => 3,
    }
}

impl LiveBoard {
    /// One cycle's values.
    pub fn publish(&self, s: &LiveSample) {
        self.time.set(s.time);
        self.mode.store(mode_index(s.mode), Ordering::Relaxed);
        self.status_word.store(s.status_word, Ordering::Relaxed);
        self.sway_offset.set(s.sway_offset);
        self.sway_angle.set(s.sway_angle);
        self.command.set(s.command);
        self.operator_demand.set(s.operator_demand);
        self.frequency_hz.set(s.frequency_hz);
        self.trolley_position.set(s.trolley_position);
        self.cable_length.set(s.cable_length);
        self.cycles.fetch_add(1, Ordering::Relaxed);
    }

    /// The last online model check (free-sway period measured vs the model's).
    pub fn model_check(&self, measured_period: f64, model_period: f64) {
        self.measured_period.set(measured_period);
        self.model_period.set(model_period);
    }

    /// The flight recorder's state.
    pub fn recorder(&self, seconds_held: f64, files: u64) {
        self.recorder_seconds.set(seconds_held);
        self.recorder_files.store(files, Ordering::Relaxed);
    }

    fn view(&self) -> LiveView {
        let finite = |v: f64| v.is_finite().then_some(v);
        let word = self.status_word.load(Ordering::Relaxed);
        LiveView {
            cycles: self.cycles.load(Ordering::Relaxed),
            time: finite(self.time.get()),
            mode: Mode::ALL
                .get(usize::from(self.mode.load(Ordering::Relaxed)))
                .copied()
                .unwrap_or(Mode::Off)
                .as_str(),
            status_word: word,
            status_bits: STATUS_BITS
                .iter()
                .enumerate()
                .filter(|(i, _)| word & (1 << i) != 0)
                .map(|(_, n)| *n)
                .collect(),
            sway_mm: finite(self.sway_offset.get() * 1000.0),
            sway_angle_mrad: finite(self.sway_angle.get() * 1000.0),
            command: finite(self.command.get()),
            operator_demand: finite(self.operator_demand.get()),
            frequency_hz: finite(self.frequency_hz.get()),
            measured_frequency_hz: finite(1.0 / self.measured_period.get()).filter(|f| *f > 0.0),
            model_period_s: finite(self.model_period.get()).filter(|p| *p > 0.0),
            measured_period_s: finite(self.measured_period.get()).filter(|p| *p > 0.0),
            trolley_position: finite(self.trolley_position.get()),
            cable_length: finite(self.cable_length.get()),
            recorder_seconds: finite(self.recorder_seconds.get()),
            recorder_files: self.recorder_files.load(Ordering::Relaxed),
        }
    }
}

#[derive(Debug, Serialize)]
struct LiveView {
    cycles: u64,
    time: Option<f64>,
    mode: &'static str,
    status_word: u16,
    status_bits: Vec<&'static str>,
    sway_mm: Option<f64>,
    sway_angle_mrad: Option<f64>,
    command: Option<f64>,
    operator_demand: Option<f64>,
    frequency_hz: Option<f64>,
    measured_frequency_hz: Option<f64>,
    model_period_s: Option<f64>,
    measured_period_s: Option<f64>,
    trolley_position: Option<f64>,
    cable_length: Option<f64>,
    recorder_seconds: Option<f64>,
    recorder_files: u64,
}

/// `GET /live`.
pub async fn page() -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        PAGE,
    )
        .into_response()
}

/// `GET /live.json`.
pub async fn json(State(board): State<Arc<LiveBoard>>) -> Response {
    let body = serde_json::to_string(&board.view()).unwrap_or_else(|_| "{}".into());
    (
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body,
    )
        .into_response()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_names_the_bits_and_hides_non_finite_values() {
        let b = LiveBoard::default();
        b.publish(&LiveSample {
            time: 3.0,
            mode: Mode::Active,
            status_word: 0b1000_0001,
            sway_offset: 0.012,
            sway_angle: f64::NAN,
            ..LiveSample::default()
        });
        let v = b.view();
        assert_eq!(v.mode, "active");
        assert_eq!(v.status_bits, vec!["active", "sensorless"]);
        assert_eq!(v.sway_mm, Some(12.0));
        assert_eq!(v.sway_angle_mrad, None);
        assert_eq!(v.measured_period_s, None);
        let json = serde_json::to_string(&v).unwrap();
        assert!(json.contains("\"sway_mm\":12.0"), "{json}");
    }
}
