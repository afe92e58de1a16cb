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
use crate::recorder::names::{self, FileKind, FileOrder};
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
        let period_s = settings.cycle.crane_period_s();
        if rs.seconds <= 0.0 {
            if let Some(m) = &metrics {
                m.writable.set(f64::NAN); // nothing to write: nothing to say
            }
            return Ok(None);
        }
        let capacity = (rs.seconds / period_s).ceil().max(1.0) as usize;
        let shared = Arc::new(Shared {
            ring: Mutex::new(Ring::new(capacity)),
            counters: RecorderCounters::default(),
        });
        // The directory is created and its writability checked now, not at the first
        // FAULT: an unwritable directory is a WARN, `antisway_recorder_writable` 0 and one
        // write error at start (the daemon runs on; the dumps that fail are counted).
        let writable = match check_dir(Path::new(&rs.dir)) {
            Ok(()) => true,
            Err(e) => {
                tracing::warn!(
                    dir = %rs.dir,
                    error = %e,
                    "recorder.dir is not writable: FAULT and SIGUSR1 dumps will be lost until it \
                     is (give the daemon's user a writable recorder.dir; the systemd units' \
                     StateDirectory= and the image's volume are /var/lib/antisway)"
                );
                shared.counters.errors.fetch_add(1, Ordering::Relaxed);
                false
            }
        };
        if let Some(m) = &metrics {
            m.writable.set(if writable { 1.0 } else { 0.0 });
        }
        let (tx, rx) = mpsc::sync_channel(4);
        let comment = header_comment(settings);
        let worker = RecordingWorker {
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
            .spawn(move || worker.run(rx))?;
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
    path: PathBuf,
}

/// Counter values already added to the prometheus counters.
#[derive(Default)]
struct RecorderTotals {
    dropped: u64,
    files: u64,
    errors: u64,
}

/// What the writer thread ([`RecorderThread`]) runs: it takes the ring's records, writes
/// the dump and continuous CSV files, runs the online model check and publishes the
/// counters, never on the cycle's thread.
struct RecordingWorker {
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

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

impl RecordingWorker {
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

    fn failed(&self, e: &io::Error, what: &str) {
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
        let dir = PathBuf::from(&self.settings.dir);
        let dir = dir.as_path();
        let written = self.write_dump(dir, reason);
        // A failed dump counts toward `max_files` like a written one: its partial file is
        // already gone, and the kind is pruned either way.
        let pruned = prune_kind(dir, FileKind::Dump, self.settings.max_files as usize, 0);
        self.set_writable(written.is_ok());
        let path = written?;
        pruned?;
        Ok(path)
    }

    fn write_dump(&mut self, dir: &Path, reason: DumpReason) -> io::Result<PathBuf> {
        fs::create_dir_all(dir)?;
        let tag = reason.tag();
        let now = unix_now();
        let (path, file) = create_own(dir, |n| names::dump_name(now, &tag, n))?;
        let span = match (self.buffer.first(), self.buffer.last()) {
            (Some(a), Some(b)) => b.time - a.time,
            _ => 0.0,
        };
        let comment = format!(
            "{}\nreason: {tag}\nrecords: {}, {span:.1} s",
            self.comment,
            self.buffer.len()
        );
        let mut out = BufWriter::new(file);
        let result =
            csv::write_records(&mut out, &comment, self.buffer.iter()).and_then(|()| out.flush());
        drop(out);
        if let Err(e) = result {
            // Never leave a partial (or zero-byte) file behind: it is ours, remove it.
            let _ = fs::remove_file(&path);
            return Err(e);
        }
        self.shared.counters.files.fetch_add(1, Ordering::Relaxed);
        tracing::info!(file = %path.display(), records = self.buffer.len(), seconds = span, "flight recording written");
        Ok(path)
    }

    fn set_writable(&self, ok: bool) {
        if let Some(m) = &self.metrics {
            m.writable.set(if ok { 1.0 } else { 0.0 });
        }
    }

    fn write_continuous(&mut self) -> io::Result<()> {
        if !self.settings.continuous || self.fresh.is_empty() {
            return Ok(());
        }
        let result = self.append_continuous();
        if result.is_err() {
            // Start a fresh file at the next poll (a file that failed a write may end in
            // half a line); an empty one is removed.
            if let Some(c) = self.continuous.take() {
                let Continuous { file, bytes, path } = c;
                drop(file);
                if bytes == 0 {
                    let _ = fs::remove_file(&path);
                }
            }
        }
        self.set_writable(result.is_ok());
        result
    }

    fn append_continuous(&mut self) -> io::Result<()> {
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
            let dir = Path::new(&self.settings.dir);
            // Created first (a missing directory is no error), then room for one more.
            fs::create_dir_all(dir)?;
            prune_kind(
                dir,
                FileKind::Continuous,
                self.settings.max_files as usize,
                1,
            )?;
            let now = unix_now();
            let (path, file) = create_own(dir, |n| names::continuous_name(now, n))?;
            let mut file = BufWriter::new(file);
            if let Err(e) = csv::write_records(&mut file, &self.comment, std::iter::empty())
                .and_then(|()| file.flush())
            {
                drop(file);
                let _ = fs::remove_file(&path);
                return Err(e);
            }
            self.shared.counters.files.fetch_add(1, Ordering::Relaxed);
            tracing::info!(file = %path.display(), "continuous recording started");
            self.continuous = Some(Continuous {
                file,
                bytes: 0,
                path,
            });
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
}

/// Creates `recorder.dir` if missing and proves it takes a file: a hidden probe (not of the
/// recorder's name patterns, so never pruned) created, written and removed.
pub fn check_dir(dir: &Path) -> io::Result<()> {
    fs::create_dir_all(dir)?;
    let probe = |n: u32| format!(".antisway-write-check-{}-{n}", std::process::id());
    let (path, mut file) = create_own(dir, probe)?;
    let written = file
        .write_all(b"antisway\n")
        .and_then(|()| file.sync_data());
    drop(file);
    let removed = fs::remove_file(&path);
    written?;
    removed
}

/// Most names tried for one file before giving up (`<n>` = 1.. after the plain name).
const NAME_ATTEMPTS: u32 = 16;

/// Creates a new file in `dir` under the first free name of `name(0)`, `name(1)`, ...: never
/// opens an existing file, and never follows a symlink (`create_new` is `O_CREAT | O_EXCL`,
/// which fails on any existing entry, a symlink included; `O_NOFOLLOW` besides).
fn create_own(dir: &Path, name: impl Fn(u32) -> String) -> io::Result<(PathBuf, fs::File)> {
    use std::os::unix::fs::OpenOptionsExt;
    for attempt in 0..NAME_ATTEMPTS {
        let path = dir.join(name(attempt));
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .custom_flags(libc::O_NOFOLLOW)
            .mode(0o644)
            .open(&path)
        {
            Ok(f) => return Ok((path, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::new(
        io::ErrorKind::AlreadyExists,
        format!(
            "{NAME_ATTEMPTS} names for one recording file were all taken in {}",
            dir.display()
        ),
    ))
}

/// The recorder's own files of `kind` in `dir`, oldest first: names of its patterns only
/// (`recorder::names`), regular files only (a symlink, a directory or a fifo under one of
/// those names is not the recorder's and is left alone; `symlink_metadata` does not follow).
pub fn own_files(dir: &Path, kind: FileKind) -> io::Result<Vec<PathBuf>> {
    let mut files: Vec<(FileOrder, PathBuf)> = Vec::new();
    for entry in fs::read_dir(dir)? {
        let Ok(entry) = entry else { continue };
        let name = entry.file_name();
        let Some((k, order)) = name.to_str().and_then(names::parse) else {
            continue;
        };
        if k != kind {
            continue;
        }
        let path = entry.path();
        if fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_file()) {
            files.push((order, path));
        }
    }
    files.sort();
    Ok(files.into_iter().map(|(_, p)| p).collect())
}

/// Deletes the oldest own files of `kind` beyond `max_files - room` (`room` = files about to
/// be started).
fn prune_kind(dir: &Path, kind: FileKind, max_files: usize, room: usize) -> io::Result<()> {
    let files = own_files(dir, kind)?;
    let keep = max_files.saturating_sub(room);
    let excess = files.len().saturating_sub(keep);
    for p in files.iter().take(excess) {
        match fs::remove_file(p) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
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
    /// A name that is taken (here by a symlink pointing out of the directory) is never
    /// opened: the next free name is used, and the symlink and its target stay as they were;
    /// pruning skips the symlink although it has one of the recorder's names.
    #[test]
    fn a_taken_name_is_never_opened_and_a_symlink_never_pruned() {
        let base = std::env::temp_dir().join(format!("antisway-rec-trap-{}", std::process::id()));
        let _ = fs::remove_dir_all(&base);
        let dir = base.join("recordings");
        fs::create_dir_all(&dir).unwrap();
        let victim = base.join("victim.txt");
        fs::write(&victim, "precious\n").unwrap();
        let trap = dir.join(names::dump_name(1000.0, "requested", 0));
        std::os::unix::fs::symlink(&victim, &trap).unwrap();
        let (path, mut f) = create_own(&dir, |n| names::dump_name(1000.0, "requested", n)).unwrap();
        f.write_all(b"x").unwrap();
        drop(f);
        assert_eq!(path, dir.join(names::dump_name(1000.0, "requested", 1)));
        assert_eq!(fs::read_to_string(&victim).unwrap(), "precious\n");
        // The trap has the oldest name of the kind; pruning to 0 removes only the real file.
        prune_kind(&dir, FileKind::Dump, 0, 0).unwrap();
        assert!(!path.exists());
        assert!(fs::symlink_metadata(&trap)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(fs::read_to_string(&victim).unwrap(), "precious\n");
        fs::remove_dir_all(&base).ok();
    }

    #[test]
    fn the_directory_check_creates_a_missing_one_and_refuses_a_path_under_a_file() {
        let base = std::env::temp_dir().join(format!("antisway-rec-check-{}", std::process::id()));
        let _ = fs::remove_dir_all(&base);
        let nested = base.join("a").join("b");
        check_dir(&nested).unwrap();
        assert!(nested.is_dir());
        assert_eq!(
            fs::read_dir(&nested).unwrap().count(),
            0,
            "the probe is removed"
        );
        let file = base.join("plain-file");
        fs::write(&file, "").unwrap();
        assert!(check_dir(&file.join("recordings")).is_err());
        fs::remove_dir_all(&base).ok();
    }
}
