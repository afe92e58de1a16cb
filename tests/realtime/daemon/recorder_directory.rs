//! The flight recorder in a directory it shares with other people's files, on a full disk,
//! and in a directory that is missing or cannot exist: the real daemon (`antisway run`),
//! real signals (SIGUSR1), a real tmpfs.
//!
//! - 20 foreign CSVs (some named like the files of earlier versions) and symlink traps named
//!   like the next dumps, pointing out of the directory: all untouched after 50 dumps;
//! - a 4 MB tmpfs filled up: never more than `recorder.max_files` dumps, no partial or
//!   zero-byte file left, the failures counted and `antisway_recorder_writable` 0;
//! - a missing directory is created at start; one under a regular file gives the WARN and
//!   `antisway_recorder_writable 0` at start.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::common::{free_port, metric, wait_until, Daemon};

/// A port nothing listens on: the daemon runs without a PLC (FAULT plc_unreachable), which
/// is all the recorder needs (every cycle is recorded).
fn no_plc() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], free_port()))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "antisway-recfiles-{name}-{}-{}",
        std::process::id(),
        free_port()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn usr1(d: &Daemon) {
    let ok = Command::new("kill")
        .args(["-USR1", &d.child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -USR1 failed");
}

/// The recorder's own regular files in `dir` (its name pattern, `antisway-<digit>`).
fn own_dumps(dir: &Path) -> Vec<(String, u64)> {
    let mut v: Vec<(String, u64)> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let m = std::fs::symlink_metadata(e.path()).ok()?;
            let ours = name.starts_with("antisway-")
                && name.as_bytes().get(9).is_some_and(u8::is_ascii_digit)
                && name.ends_with(".csv");
            (ours && m.file_type().is_file()).then_some((name, m.len()))
        })
        .collect();
    v.sort();
    v
}

/// Every entry of `dir` that is not one of the recorder's own regular files: name -> what
/// it is (symlink target, or file content).
fn foreign(dir: &Path) -> BTreeMap<String, String> {
    let own: Vec<String> = own_dumps(dir).into_iter().map(|(n, _)| n).collect();
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| !own.contains(&e.file_name().to_string_lossy().into_owned()))
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let m = std::fs::symlink_metadata(e.path()).unwrap();
            let what = if m.file_type().is_symlink() {
                format!("-> {}", std::fs::read_link(e.path()).unwrap().display())
            } else {
                std::fs::read_to_string(e.path()).unwrap()
            };
            (name, what)
        })
        .collect()
}

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

#[test]
fn foreign_files_and_symlink_traps_survive_50_dumps() {
    let base = scratch("foreign");
    let dir = base.join("recordings");
    std::fs::create_dir_all(&dir).unwrap();
    // Other people's CSVs, among them the names earlier versions wrote (no prefix), which
    // the old pruning deleted.
    let mut names: Vec<String> = vec![
        "CALIBRATION-INPUT.csv".into(),
        "continuous-1766000000.000.csv".into(),
        "1766000000.000-requested.csv".into(),
        "antisway-notes.csv".into(),
    ];
    names.extend((0..16).map(|i| format!("move-{i:02}.csv")));
    for (i, n) in names.iter().enumerate() {
        std::fs::write(dir.join(n), format!("foreign file {i}\na,b\n1,2\n")).unwrap();
    }
    // Symlink traps named like every dump the next 8 s could write, pointing at a file
    // outside the directory (the old recorder opened such a name and overwrote the target).
    let victim = base.join("victim.txt");
    std::fs::write(&victim, "outside the recorder's directory\n").unwrap();
    let start_ms = (unix_now() * 1000.0) as u64;
    for ms in start_ms..start_ms + 8000 {
        let name = format!("antisway-{}.{:03}-requested.csv", ms / 1000, ms % 1000);
        std::os::unix::fs::symlink(&victim, dir.join(name)).unwrap();
    }
    let before = foreign(&dir);
    assert_eq!(before.len(), 20 + 8000);

    let max_files = 10;
    let mut d = Daemon::start(
        no_plc(),
        &[
            ("ANTISWAY__RECORDER__DIR", dir.to_str().unwrap()),
            ("ANTISWAY__RECORDER__MAX_FILES", &max_files.to_string()),
        ],
    );
    // The recorder starts (and checks its directory) just after the HTTP server.
    let files_total = |d: &Daemon| metric(&d.metrics(), "antisway_recorder_files_total");
    let initial = wait_until(Duration::from_secs(5), || {
        files_total(&d).is_some() && metric(&d.metrics(), "antisway_recorder_writable") == Some(1.0)
    })
    .and_then(|_| files_total(&d))
    .unwrap_or(0.0);
    // 50 requested dumps, each waited for (the writer takes at most 4 requests queued).
    for i in 0..50 {
        usr1(&d);
        let want = initial + f64::from(i) + 1.0;
        let ok = wait_until(Duration::from_secs(5), || {
            files_total(&d).is_some_and(|n| n >= want)
        });
        assert!(
            ok.is_some(),
            "dump {i} never written: {:?}\n{}",
            files_total(&d),
            d.log_text()
        );
    }
    let m = d.metrics();
    assert_eq!(d.terminate(), Some(0));
    let after = foreign(&dir);
    assert_eq!(after, before, "a foreign file or a trap was touched");
    assert_eq!(
        std::fs::read_to_string(&victim).unwrap(),
        "outside the recorder's directory\n"
    );
    let dumps = own_dumps(&dir);
    assert_eq!(dumps.len(), max_files, "{dumps:?}");
    // Some of them had to step aside from a trap onto a `.N` name.
    let stepped = dumps.iter().filter(|(n, _)| n.ends_with(".1.csv")).count();
    eprintln!(
        "50 dumps: {} kept, {} of them on a `.1` name beside a trap; 20 foreign CSVs and 8000 traps untouched",
        dumps.len(),
        stepped
    );
    assert!(dumps.iter().all(|(_, len)| *len > 0), "{dumps:?}");
    assert_eq!(
        metric(&m, "antisway_recorder_write_errors_total"),
        Some(0.0),
        "{m}"
    );
    std::fs::remove_dir_all(&base).ok();
}

/// Mounts a 4 MB tmpfs at `dir`. Whether it worked; under `CI=1` a failure fails the test.
fn mount_tmpfs(dir: &Path) -> bool {
    let out = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=4m", "tmpfs"])
        .arg(dir)
        .output();
    let ok = out.as_ref().is_ok_and(|o| o.status.success());
    if !ok {
        let why = match &out {
            Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
            Err(e) => e.to_string(),
        };
        assert!(
            std::env::var_os("CI").is_none(),
            "cannot mount a tmpfs (needs root), and CI must run this test: {why}"
        );
        eprintln!("SKIPPED: cannot mount a tmpfs (only allowed outside CI): {why}");
    }
    ok
}

struct Unmount(PathBuf);

impl Drop for Unmount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_keeps_at_most_max_files_and_no_partial_file() {
    let base = scratch("full");
    let dir = base.join("tmpfs");
    std::fs::create_dir_all(&dir).unwrap();
    if !mount_tmpfs(&dir) {
        return;
    }
    let _unmount = Unmount(dir.clone());
    // Someone else's file takes all but 60 kB: the first dumps fit (the ring grows by
    // about 13 kB per second at 100 Hz), then the disk is full.
    let filler = vec![0u8; 4 * 1024 * 1024 - 60 * 1024];
    std::fs::write(dir.join("someone-elses.bin"), &filler).unwrap();
    let max_files = 4usize;
    let mut d = Daemon::start(
        no_plc(),
        &[
            ("ANTISWAY__RECORDER__DIR", dir.to_str().unwrap()),
            ("ANTISWAY__RECORDER__MAX_FILES", &max_files.to_string()),
        ],
    );
    let mut most = 0;
    let mut zero_byte = 0;
    for _ in 0..200 {
        usr1(&d);
        std::thread::sleep(Duration::from_millis(25));
        let dumps = own_dumps(&dir);
        most = most.max(dumps.len());
        zero_byte += dumps.iter().filter(|(_, l)| *l == 0).count();
    }
    std::thread::sleep(Duration::from_millis(600)); // the writer publishes every 500 ms
    let m = d.metrics();
    assert_eq!(d.terminate(), Some(0));
    let dumps = own_dumps(&dir);
    let errors = metric(&m, "antisway_recorder_write_errors_total").unwrap_or(0.0);
    let written = metric(&m, "antisway_recorder_files_total").unwrap_or(0.0);
    eprintln!(
        "full 4 MB tmpfs, 200 x SIGUSR1, max_files = {max_files}: {} files at the end, at most {most} seen, {written} written, {errors} failed",
        dumps.len()
    );
    assert!(most <= max_files, "{most} files seen at once");
    assert!(dumps.len() <= max_files, "{dumps:?}");
    assert_eq!(zero_byte, 0, "a zero-byte dump was seen");
    assert!(dumps.iter().all(|(_, l)| *l > 0), "{dumps:?}");
    assert!(
        errors >= 1.0,
        "the disk filled up, yet no write error counted:\n{m}"
    );
    assert_eq!(metric(&m, "antisway_recorder_writable"), Some(0.0), "{m}");
    // Nothing but the filler and the recorder's own files.
    let others: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !own_dumps(&dir).iter().any(|(o, _)| o == n))
        .collect();
    assert_eq!(others, ["someone-elses.bin"]);
    drop(_unmount);
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn a_missing_directory_is_created_at_start() {
    let base = scratch("missing");
    let dir = base.join("not").join("there").join("yet");
    let mut d = Daemon::start(
        no_plc(),
        &[
            ("ANTISWAY__RECORDER__DIR", dir.to_str().unwrap()),
            ("ANTISWAY__RECORDER__CONTINUOUS", "true"),
        ],
    );
    // Created when the recorder starts, just after the HTTP server, before the first
    // control cycle (so before any file is due).
    let created = wait_until(Duration::from_secs(2), || dir.is_dir());
    assert!(created.is_some(), "{} not created at start", dir.display());
    // The gauge is NaN until the start-up check has run, then 1 (the directory is created
    // by that check, a moment before the gauge is set).
    assert!(
        wait_until(Duration::from_secs(2), || metric(
            &d.metrics(),
            "antisway_recorder_writable"
        ) == Some(1.0))
        .is_some(),
        "antisway_recorder_writable never 1"
    );
    // Continuous mode writes its first file there.
    let first = wait_until(Duration::from_secs(5), || {
        std::fs::read_dir(&dir).is_ok_and(|mut r| {
            r.any(|e| {
                e.is_ok_and(|e| {
                    e.file_name()
                        .to_string_lossy()
                        .starts_with("antisway-continuous-")
                })
            })
        })
    });
    assert!(first.is_some(), "no continuous file\n{}", d.log_text());
    assert_eq!(d.terminate(), Some(0));
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn an_unwritable_directory_is_a_warning_and_gauge_0_at_start() {
    let base = scratch("unwritable");
    // Root ignores permissions: a path under a regular file can never be a directory.
    let file = base.join("a-regular-file");
    std::fs::write(&file, "").unwrap();
    let dir = file.join("recordings");
    let mut d = Daemon::start(
        no_plc(),
        &[("ANTISWAY__RECORDER__DIR", dir.to_str().unwrap())],
    );
    // The gauge reads 1 until the recorder's start-up check (just after the HTTP server,
    // before the first control cycle) finds the directory unusable.
    let zero = wait_until(Duration::from_secs(2), || {
        metric(&d.metrics(), "antisway_recorder_writable") == Some(0.0)
    });
    assert!(zero.is_some(), "{}", d.metrics());
    let log = d.log_text_with("recorder.dir is not writable", Duration::from_secs(2));
    let line = log
        .lines()
        .find(|l| l.contains("recorder.dir is not writable"))
        .unwrap_or_else(|| panic!("no warning in\n{log}"));
    assert!(
        line.contains("WARN") && line.contains(dir.to_str().unwrap()),
        "{line}"
    );
    let counted = wait_until(Duration::from_secs(3), || {
        metric(&d.metrics(), "antisway_recorder_write_errors_total").is_some_and(|n| n >= 1.0)
    });
    assert!(counted.is_some(), "{}", d.metrics());
    assert!(
        d.child_alive(),
        "the daemon runs on without its recorder files"
    );
    assert_eq!(d.terminate(), Some(0));
    std::fs::remove_dir_all(&base).ok();
}
