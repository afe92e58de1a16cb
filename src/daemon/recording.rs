//! The daemon's flight recorder: the cycle pushes one [`Record`] per cycle into a ring
//! (never waiting: `try_lock`, a record lost to contention is counted), and a writer thread
//! turns the ring into CSV files — on a FAULT episode's start, on request (SIGUSR1), and
//! continuously into rotating files. File I/O never happens on the cycle's thread.

use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::calibrate::online::FreeSwayMonitor;
use crate::calibrate::SegmentRules;
use crate::plc::ControlWord;
use crate::recorder::{csv, Record, Ring};
use crate::settings::{RecorderSettings, Settings};
use crate::telemetry::commissioning::CommissioningMetrics;
use crate::telemetry::live::LiveBoard;

use super::core::CycleReport;
use super::supervisor::Transition;

/// The record of one cycle at `now` [s since the daemon started].
pub fn record_of(now: f64, report: &CycleReport) -> Record {
    let mut r = Record {
        time: now,
        mode: report.mode,
        status: report.outputs.status_word.0,
        command: report.outputs.acceleration_command,
        ..Record::default()
    };
    if let Some(i) = &report.inputs {
        r.trolley_position = i.trolley_position;
        r.trolley_velocity = i.trolley_velocity;
        r.cable_length = i.cable_length;
        r.mass = i.mass;
        r.sway_measured = i.sway_angle.unwrap_or(f64::NAN);
        r.operator_acceleration = i.operator_acceleration;
        r.target_position = i.target_position.unwrap_or(f64::NAN);
        r.hoist_target = i.hoist_target.unwrap_or(f64::NAN);
        let mut w = 0;
        if i.enable {
            w |= ControlWord::ENABLE;
        }
        if i.shadow {
            w |= ControlWord::SHADOW;
        }
        if i.positioning {
            w |= ControlWord::POSITIONING;
        }
        r.control_word = w;
    }
    if let Some(c) = &report.controller {
        r.sway_used = c.sway_angle;
        r.frequency_hz = c.frequency_hz;
        r.model_mass = c.filtered_mass;
    }
    r
}

/// Why a file is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DumpReason {
    /// A FAULT episode started (the label of its reason).
    Fault(&'static str),
    /// An operator asked (SIGUSR1).
    Requested,
}

impl DumpReason {
    fn tag(self) -> String {
        match self {
            DumpReason::Fault(label) => format!("fault-{label}"),
            DumpReason::Requested => "requested".into(),
        }
    }
}

enum Command {
    Dump(DumpReason),
    Stop,
}

/// Counters of the recorder (exported as metrics by the publisher).
#[derive(Debug, Default)]
pub struct RecorderCounters {
    /// Records lost because the writer held the ring at that instant.
    pub dropped: AtomicU64,
    /// Files written (dumps and continuous files).
    pub files: AtomicU64,
    /// Failed writes (directory missing and not creatable, disk full, ...).
    pub errors: AtomicU64,
    /// Dump requests lost because the writer was busy with four others.
    pub requests_dropped: AtomicU64,
}

struct Shared {
    ring: Mutex<Ring>,
    counters: RecorderCounters,
}

/// The cycle's handle: cheap to clone, never blocks.
#[derive(Clone)]
pub struct FlightRecorder {
    shared: Arc<Shared>,
    tx: SyncSender<Command>,
    /// Crane seconds per clock second (`cycle.time_scale`): records carry crane time.
    time_scale: f64,
}

impl std::fmt::Debug for FlightRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FlightRecorder").finish_non_exhaustive()
    }
}

/// The writer thread; joining it flushes the continuous file.
pub struct RecorderThread {
    handle: Option<std::thread::JoinHandle<()>>,
    tx: SyncSender<Command>,
}

impl RecorderThread {
    /// Stops the writer after it has written what it holds.
    pub fn stop(mut self) {
        let _ = self.tx.send(Command::Stop);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl FlightRecorder {
    /// The recorder of `settings` (None when `recorder.seconds` is 0) and its writer thread,
    /// which also runs the online model check and updates `metrics`.
    pub fn start(
        settings: &Settings,
        metrics: Option<CommissioningMetrics>,
        live: Option<Arc<LiveBoard>>,
    ) -> io::Result<Option<(FlightRecorder, RecorderThread)>> {
        let rs = settings.recorder.clone();
        let period_s = settings.cycle.period_ms / 1000.0 * settings.cycle.time_scale;
        if rs.seconds <= 0.0 {
            return Ok(None);
        }
        let capacity = (rs.seconds / period_s).ceil().max(1.0) as usize;
        let shared = Arc::new(Shared {
            ring: Mutex::new(Ring::new(capacity)),
            counters: RecorderCounters::default(),
        });
        // A directory that cannot take files would lose every FAULT dump without a word
        // until the first one: find out now, say so once, and export it.
        let probed = probe_dir(Path::new(&rs.dir));
        if let Err(e) = &probed {
            tracing::warn!(
                error = %e,
                dir = %rs.dir,
                "flight recordings cannot be written: FAULT and SIGUSR1 dumps will be lost \
                 (give the daemon's user a writable recorder.dir; the systemd units' \
                 StateDirectory= and the image's volume are /var/lib/antisway)"
            );
        }
        if let Some(m) = &metrics {
            m.writable.set(if probed.is_ok() { 1.0 } else { 0.0 });
        }
        let (tx, rx) = mpsc::sync_channel(4);
        let comment = header_comment(settings);
        let writer = Writer {
            shared: shared.clone(),
            settings: rs,
            comment,
            buffer: Vec::with_capacity(capacity),
            fresh: Vec::new(),
            continuous: None,
            last_pushed: 0,
            monitor: FreeSwayMonitor::new(SegmentRules::default(), 0.005),
            metrics,
            live,
            period_s,
            reported: RecorderTotals::default(),
        };
        let handle = std::thread::Builder::new()
            .name("antisway-recorder".into())
            .spawn(move || writer.run(rx))?;
        Ok(Some((
            FlightRecorder {
                shared,
                tx: tx.clone(),
                time_scale: settings.cycle.time_scale,
            },
            RecorderThread {
                handle: Some(handle),
                tx,
            },
        )))
    }

    /// Records one cycle. Never waits: if the writer is copying the ring at this instant,
    /// the record is dropped and counted.
    pub fn push(&self, record: Record) {
        match self.shared.ring.try_lock() {
            Ok(mut ring) => ring.push(record),
            Err(_) => {
                self.shared.counters.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Records the cycle of `report` (`now`: clock seconds since the daemon started) and
    /// asks for a dump when it starts a FAULT episode.
    pub fn cycle(&self, now: f64, report: &CycleReport) {
        self.push(record_of(now * self.time_scale, report));
        if let Some(Transition::Faulted {
            reason,
            previous: None,
        }) = report.transition
        {
            self.request(DumpReason::Fault(reason.label()));
        }
    }

    /// Asks the writer for a file of the ring (non-blocking; counted when the writer is
    /// already four requests behind).
    pub fn request(&self, reason: DumpReason) {
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) =
            self.tx.try_send(Command::Dump(reason))
        {
            self.shared
                .counters
                .requests_dropped
                .fetch_add(1, Ordering::Relaxed);
        }
    }

    pub fn counters(&self) -> &RecorderCounters {
        &self.shared.counters
    }

    /// Records held and the ring's capacity.
    pub fn fill(&self) -> (usize, usize) {
        match self.shared.ring.lock() {
            Ok(r) => (r.len(), r.capacity()),
            Err(_) => (0, 0),
        }
    }
}

fn header_comment(settings: &Settings) -> String {
    let c = &settings.crane;
    let offset = settings
        .plc
        .map
        .spec(crate::plc::Signal::CableLength)
        .map_or(0.0, |s| s.offset);
    format!(
        "antisway {} flight recorder\ncrane: d = {}, w = {}, r = {}, k = {}, gyration_radius = {}, g = {}\n\
plc.map.cable_length.offset = {offset}\ncycle.period_ms = {}, cycle.time_scale = {}",
        env!("CARGO_PKG_VERSION"),
        c.d,
        c.w,
        c.r,
        c.k,
        c.gyration_radius,
        c.g,
        settings.cycle.period_ms,
        settings.cycle.time_scale
    )
}

struct Continuous {
    file: BufWriter<fs::File>,
    bytes: u64,
}

/// Counter values already added to the prometheus counters.
#[derive(Default)]
struct RecorderTotals {
    dropped: u64,
    files: u64,
    errors: u64,
}

struct Writer {
    shared: Arc<Shared>,
    settings: RecorderSettings,
    comment: String,
    /// A whole-ring copy for dumps.
    buffer: Vec<Record>,
    /// The records pushed since the last poll (continuous file, model check).
    fresh: Vec<Record>,
    continuous: Option<Continuous>,
    last_pushed: u64,
    monitor: FreeSwayMonitor,
    metrics: Option<CommissioningMetrics>,
    live: Option<Arc<LiveBoard>>,
    period_s: f64,
    reported: RecorderTotals,
}

/// Whether `dir` takes files: created if missing, then a probe file is created (never
/// through an existing name), written and removed, as a dump and its pruning would do.
pub fn probe_dir(dir: &Path) -> io::Result<()> {
    fs::create_dir_all(dir)?;
    let probe = dir.join(format!(".write-probe-{}", std::process::id()));
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)?;
    let written = f.write_all(b"probe\n").and_then(|()| f.flush());
    drop(f);
    let removed = fs::remove_file(&probe);
    written.and(removed)
}

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

impl Writer {
    fn run(mut self, rx: mpsc::Receiver<Command>) {
        loop {
            match rx.recv_timeout(Duration::from_millis(500)) {
                Ok(Command::Dump(reason)) => {
                    if let Err(e) = self.dump(reason) {
                        self.failed(&e, "recording dump");
                    }
                }
                Ok(Command::Stop) | Err(RecvTimeoutError::Disconnected) => {
                    if let Err(e) = self.poll() {
                        self.failed(&e, "continuous recording");
                    }
                    self.publish();
                    if let Some(c) = self.continuous.as_mut() {
                        let _ = c.file.flush();
                    }
                    return;
                }
                Err(RecvTimeoutError::Timeout) => {}
            }
            if let Err(e) = self.poll() {
                self.failed(&e, "continuous recording");
            }
            self.publish();
        }
    }

    /// Takes the records pushed since the last poll: model check, continuous file.
    fn poll(&mut self) -> io::Result<()> {
        self.fresh.clear();
        let held = match self.shared.ring.lock() {
            Ok(ring) => {
                self.last_pushed = ring.copy_newer(self.last_pushed, &mut self.fresh);
                ring.len()
            }
            Err(_) => 0,
        };
        if let Some(m) = &self.metrics {
            m.seconds_held.set(held as f64 * self.period_s);
        }
        if let Some(l) = &self.live {
            l.recorder(
                held as f64 * self.period_s,
                self.shared.counters.files.load(Ordering::Relaxed),
            );
        }
        for r in &self.fresh {
            if let Some(c) = self.monitor.push(r) {
                tracing::info!(
                    measured_s = c.measured_period,
                    model_s = c.model_period,
                    error_percent = c.error_ratio * 100.0,
                    cable_length_m = c.cable_length,
                    mass_kg = c.mass,
                    "free sway timed against the model"
                );
                if let Some(m) = &self.metrics {
                    m.model_check(c.measured_period, c.model_period, c.error_ratio);
                }
                if let Some(l) = &self.live {
                    l.model_check(c.measured_period, c.model_period);
                }
            }
        }
        self.write_continuous()
    }

    /// Adds the counters' growth to the prometheus counters.
    fn publish(&mut self) {
        let Some(m) = &self.metrics else { return };
        let c = &self.shared.counters;
        let now = RecorderTotals {
            dropped: c.dropped.load(Ordering::Relaxed),
            files: c.files.load(Ordering::Relaxed),
            errors: c.errors.load(Ordering::Relaxed),
        };
        m.records_dropped
            .inc_by(now.dropped.saturating_sub(self.reported.dropped));
        m.files
            .inc_by(now.files.saturating_sub(self.reported.files));
        m.write_errors
            .inc_by(now.errors.saturating_sub(self.reported.errors));
        self.reported = now;
    }

    /// `antisway_recorder_writable` after a file was written (1) or not (0).
    fn writable(&self, ok: bool) {
        if let Some(m) = &self.metrics {
            m.writable.set(if ok { 1.0 } else { 0.0 });
        }
    }

    fn failed(&self, e: &io::Error, what: &str) {
        self.writable(false);
        let n = self.shared.counters.errors.fetch_add(1, Ordering::Relaxed);
        // One line for the first failure and then one per hundred: a full disk must not
        // flood the journal.
        if n % 100 == 0 {
            tracing::warn!(error = %e, dir = %self.settings.dir, failures = n + 1, "{what} not written");
        }
    }

    fn snapshot(&mut self) {
        match self.shared.ring.lock() {
            Ok(ring) => ring.copy_into(&mut self.buffer),
            Err(_) => self.buffer.clear(),
        }
    }

    fn dump(&mut self, reason: DumpReason) -> io::Result<PathBuf> {
        self.snapshot();
        let dir = Path::new(&self.settings.dir);
        fs::create_dir_all(dir)?;
        let path = dir.join(format!("{:.3}-{}.csv", unix_now(), reason.tag()));
        let mut out = BufWriter::new(fs::File::create(&path)?);
        let span = match (self.buffer.first(), self.buffer.last()) {
            (Some(a), Some(b)) => b.time - a.time,
            _ => 0.0,
        };
        let comment = format!(
            "{}\nreason: {}\nrecords: {}, {span:.1} s",
            self.comment,
            reason.tag(),
            self.buffer.len()
        );
        csv::write_records(&mut out, &comment, self.buffer.iter())?;
        out.flush()?;
        drop(out);
        self.shared.counters.files.fetch_add(1, Ordering::Relaxed);
        self.writable(true);
        self.prune_dumps()?;
        tracing::info!(file = %path.display(), records = self.buffer.len(), seconds = span, "flight recording written");
        Ok(path)
    }

    fn write_continuous(&mut self) -> io::Result<()> {
        if !self.settings.continuous || self.fresh.is_empty() {
            return Ok(());
        }
        let max_bytes = (self.settings.file_max_mb * 1e6) as u64;
        if self
            .continuous
            .as_ref()
            .is_some_and(|c| c.bytes >= max_bytes)
        {
            if let Some(mut c) = self.continuous.take() {
                c.file.flush()?;
            }
        }
        if self.continuous.is_none() {
            self.prune()?;
            let dir = Path::new(&self.settings.dir);
            fs::create_dir_all(dir)?;
            let path = dir.join(format!("continuous-{:.3}.csv", unix_now()));
            let mut file = BufWriter::new(fs::File::create(&path)?);
            csv::write_records(&mut file, &self.comment, std::iter::empty())?;
            self.shared.counters.files.fetch_add(1, Ordering::Relaxed);
            self.writable(true);
            tracing::info!(file = %path.display(), "continuous recording started");
            self.continuous = Some(Continuous { file, bytes: 0 });
        }
        if let Some(c) = self.continuous.as_mut() {
            let mut counting = CountingWriter {
                inner: &mut c.file,
                bytes: 0,
            };
            for r in &self.fresh {
                csv::write_record(&mut counting, r)?;
            }
            c.bytes += counting.bytes;
            c.file.flush()?;
        }
        Ok(())
    }

    /// Deletes the oldest continuous files beyond `max_files - 1` (one is about to start).
    fn prune(&self) -> io::Result<()> {
        self.prune_matching(|n| n.starts_with("continuous-"), 1)
    }

    /// Deletes the oldest dumps (FAULT, requested) beyond `max_files`: a flapping link must
    /// not fill the disk with one file per episode.
    fn prune_dumps(&self) -> io::Result<()> {
        self.prune_matching(|n| !n.starts_with("continuous-"), 0)
    }

    fn prune_matching(&self, keep_if: impl Fn(&str) -> bool, room: usize) -> io::Result<()> {
        let dir = Path::new(&self.settings.dir);
        let mut files: Vec<PathBuf> = fs::read_dir(dir)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.ends_with(".csv") && keep_if(n))
            })
            .collect();
        // Names start with the unix time with a fixed number of decimals (or the fixed
        // `continuous-` prefix): lexical = time order for the next three centuries.
        files.sort();
        let keep = (self.settings.max_files as usize).saturating_sub(room);
        let excess = files.len().saturating_sub(keep);
        for p in files.iter().take(excess) {
            fs::remove_file(p)?;
        }
        Ok(())
    }
}

struct CountingWriter<'a, W: Write> {
    inner: &'a mut W,
    bytes: u64,
}

impl<W: Write> Write for CountingWriter<'_, W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dumps_are_written_in_time_order_and_capped_at_max_files() {
        let dir = std::env::temp_dir().join(format!("antisway-rec-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let mut s = Settings::default();
        s.recorder.dir = dir.to_string_lossy().into_owned();
        s.recorder.seconds = 1.0;
        s.recorder.max_files = 2;
        let (rec, thread) = FlightRecorder::start(&s, None, None).unwrap().unwrap();
        for i in 0..250 {
            rec.push(Record {
                time: f64::from(i) * 0.01,
                ..Record::default()
            });
        }
        assert_eq!(rec.fill(), (100, 100), "1 s at 100 Hz");
        for _ in 0..4 {
            rec.request(DumpReason::Fault("stale_input"));
            std::thread::sleep(Duration::from_millis(20));
        }
        thread.stop();
        let files: Vec<_> = fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).collect();
        assert_eq!(files.len(), 2, "{files:?}");
        let records = csv::read_records(&files[0].path()).unwrap();
        assert_eq!(records.len(), 100);
        assert!((records[0].time - 1.5).abs() < 1e-9 && (records[99].time - 2.49).abs() < 1e-9);
        assert_eq!(rec.counters().files.load(Ordering::Relaxed), 4);
        fs::remove_dir_all(&dir).ok();
    }
}
