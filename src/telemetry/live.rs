//! `GET /live`: a self-contained page for a laptop at the crane (no CDN, no build step:
//! plain canvas and inline script), polling `GET /live.json` four times a second.
//!
//! The control side writes a [`LiveBoard`] each cycle (relaxed atomic stores: no lock, no
//! allocation); the handler reads it. Read-only: nothing here changes the daemon.
//!
//! The daemon also keeps the last [`HISTORY_S`] seconds ([`LiveHistory`], sampled from the
//! board every [`HISTORY_EVERY`] by a task of the HTTP runtime, never by the cycle) and
//! serves them at `GET /live/history.json`, so the page starts full. Every answer carries
//! the process's `boot_id` (random at start) and its `uptime_s`: when either says the
//! daemon restarted, the page drops what it holds and loads the new daemon's history.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU16, AtomicU64, AtomicU8, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use crate::control::io::Mode;

/// The page (served as is).
pub const PAGE: &str = include_str!("live.html");

/// Names of the status-word bits, for the page (README "PLC contract").
pub const STATUS_BITS: [&str; 16] = [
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
    "path active",
    "path refused",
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
    /// Trolley speed [m/s].
    pub trolley_velocity: f64,
    /// Payload mass [kg] as the controller uses it.
    pub mass: f64,
    pub cable_length: f64,
    /// Path mode's state (`daemon::path_mode::PathState::name`).
    pub path_state: &'static str,
    /// Path mode's refusal reason, if any.
    pub path_reason: Option<&'static str>,
    /// The hoist speed command written [m/s].
    pub hoist_speed_command: f64,
    /// The clearance monitor's margin [m] (NaN without a running move).
    pub path_margin: f64,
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
    trolley_velocity: F64,
    mass: F64,
    cable_length: F64,
    measured_period: F64,
    model_period: F64,
    recorder_seconds: F64,
    recorder_files: AtomicU64,
    path: Mutex<(&'static str, Option<&'static str>)>,
    hoist_speed_command: F64,
    path_margin: F64,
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
        self.trolley_velocity.set(s.trolley_velocity);
        self.mass.set(s.mass);
        self.cable_length.set(s.cable_length);
        self.hoist_speed_command.set(s.hoist_speed_command);
        self.path_margin.set(s.path_margin);
        if let Ok(mut p) = self.path.lock() {
            *p = (s.path_state, s.path_reason);
        }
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
        let (path_state, path_reason) = self.path.lock().map_or(("off", None), |p| *p);
        LiveView {
            boot_id: boot_id(),
            uptime_s: uptime().as_secs_f64(),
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
            trolley_speed: finite(self.trolley_velocity.get()),
            mass_t: finite(self.mass.get() / 1000.0),
            cable_length: finite(self.cable_length.get()),
            recorder_seconds: finite(self.recorder_seconds.get()),
            recorder_files: self.recorder_files.load(Ordering::Relaxed),
            path_state: if path_state.is_empty() {
                "off"
            } else {
                path_state
            },
            path_reason,
            hoist_speed_command: finite(self.hoist_speed_command.get()),
            path_margin: finite(self.path_margin.get()),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
struct LiveView {
    /// This daemon process (random at start; another value = the daemon restarted).
    boot_id: &'static str,
    /// Seconds since this process started (wall clock).
    uptime_s: f64,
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
    trolley_speed: Option<f64>,
    mass_t: Option<f64>,
    cable_length: Option<f64>,
    recorder_seconds: Option<f64>,
    recorder_files: u64,
    /// Path mode: off, waiting, planning, running, stopping, done, held.
    path_state: &'static str,
    /// Why path mode is refused (status bit 15), if it is.
    path_reason: Option<&'static str>,
    hoist_speed_command: Option<f64>,
    /// The clearance monitor's margin [m] during a path move.
    path_margin: Option<f64>,
}

/// This process's boot id: 16 hex digits drawn once at start.
pub fn boot_id() -> &'static str {
    static ID: OnceLock<String> = OnceLock::new();
    ID.get_or_init(|| format!("{:016x}", rand::random::<u64>()))
}

fn started() -> Instant {
    static AT: OnceLock<Instant> = OnceLock::new();
    *AT.get_or_init(Instant::now)
}

/// Time since the process started (since the first call of anything here; the server
/// calls it at start).
pub fn uptime() -> Duration {
    started().elapsed()
}

/// How much history the daemon keeps for the page [s].
pub const HISTORY_S: f64 = 60.0;

/// How often the history samples the board.
pub const HISTORY_EVERY: Duration = Duration::from_millis(100);

/// One point of the history (the page's plots).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HistoryPoint {
    /// Crane time [s].
    pub t: f64,
    pub mode: &'static str,
    pub sway_mm: Option<f64>,
    pub command: Option<f64>,
    pub operator_demand: Option<f64>,
    pub frequency_hz: Option<f64>,
    pub measured_frequency_hz: Option<f64>,
    pub trolley_position: Option<f64>,
    pub trolley_speed: Option<f64>,
    pub mass_t: Option<f64>,
}

/// The last [`HISTORY_S`] seconds of the board, for `GET /live/history.json`.
#[derive(Debug, Default)]
pub struct LiveHistory {
    points: Mutex<VecDeque<HistoryPoint>>,
    /// The board's cycle count at the last sample (no new cycle, no new point).
    last_cycles: AtomicU64,
}

impl LiveHistory {
    /// Takes one point from the board if a cycle ran since the last one; drops points
    /// older than [`HISTORY_S`] before the newest (and all of them if time went back).
    pub fn sample(&self, board: &LiveBoard) {
        let v = board.view();
        if v.cycles == self.last_cycles.swap(v.cycles, Ordering::Relaxed) {
            return;
        }
        let Some(t) = v.time else { return };
        let point = HistoryPoint {
            t,
            mode: v.mode,
            sway_mm: v.sway_mm,
            command: v.command,
            operator_demand: v.operator_demand,
            frequency_hz: v.frequency_hz,
            measured_frequency_hz: v.measured_frequency_hz,
            trolley_position: v.trolley_position,
            trolley_speed: v.trolley_speed,
            mass_t: v.mass_t,
        };
        let Ok(mut points) = self.points.lock() else {
            return;
        };
        if points.back().is_some_and(|p| p.t > t) {
            points.clear();
        }
        points.push_back(point);
        while points.front().is_some_and(|p| p.t < t - HISTORY_S) {
            points.pop_front();
        }
    }

    /// The points held, oldest first.
    pub fn points(&self) -> Vec<HistoryPoint> {
        self.points
            .lock()
            .map(|p| p.iter().copied().collect())
            .unwrap_or_default()
    }
}

/// The board and its history, as the `/live` routes see them.
#[derive(Debug, Default)]
pub struct LiveState {
    pub board: Arc<LiveBoard>,
    pub history: LiveHistory,
}

impl LiveState {
    pub fn new(board: Arc<LiveBoard>) -> Self {
        Self {
            board,
            history: LiveHistory::default(),
        }
    }
}

/// Samples `state`'s board into its history every [`HISTORY_EVERY`], for ever (spawn it
/// on the HTTP runtime; it ends with the runtime).
pub async fn keep_history(state: Arc<LiveState>) {
    let _ = started();
    let mut tick = tokio::time::interval(HISTORY_EVERY);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        tick.tick().await;
        state.history.sample(&state.board);
    }
}

#[derive(Debug, Serialize)]
struct HistoryView {
    boot_id: &'static str,
    uptime_s: f64,
    window_s: f64,
    points: Vec<HistoryPoint>,
}

/// `GET /live/history.json`: the last 60 s, oldest first.
pub async fn history(State(state): State<Arc<LiveState>>) -> Response {
    let view = HistoryView {
        boot_id: boot_id(),
        uptime_s: uptime().as_secs_f64(),
        window_s: HISTORY_S,
        points: state.history.points(),
    };
    let body = serde_json::to_string(&view).unwrap_or_else(|_| "{}".into());
    (
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body,
    )
        .into_response()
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
pub async fn json(State(state): State<Arc<LiveState>>) -> Response {
    let body = serde_json::to_string(&state.board.view()).unwrap_or_else(|_| "{}".into());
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
        assert!(
            json.contains(&format!("\"boot_id\":\"{}\"", boot_id())),
            "{json}"
        );
    }

    #[test]
    fn history_keeps_60_s_one_point_per_new_cycle_and_restarts_when_time_goes_back() {
        let b = LiveBoard::default();
        let h = LiveHistory::default();
        for i in 0..900 {
            b.publish(&LiveSample {
                time: f64::from(i) * 0.1,
                mass: 30_000.0,
                trolley_velocity: 1.5,
                ..LiveSample::default()
            });
            h.sample(&b);
            h.sample(&b); // no new cycle: no new point
        }
        let p = h.points();
        // 60 s at 10 a second, give or take the one on the edge (t = i x 0.1 in floats).
        assert!((600..=601).contains(&p.len()), "{}", p.len());
        let (first, last) = (p[0].t, p[p.len() - 1].t);
        assert!(last - first >= 59.9 - 1e-9, "{first} {last}");
        assert!(last - first <= 60.0 + 1e-9, "{first} {last}");
        assert_eq!(p[0].mass_t, Some(30.0));
        assert_eq!(p[0].trolley_speed, Some(1.5));
        b.publish(&LiveSample {
            time: 1.0,
            ..LiveSample::default()
        });
        h.sample(&b);
        assert_eq!(h.points().len(), 1);
    }
}
