//! Where the flight recorder writes in the shipped deployments. The systemd units give the
//! daemon one writable directory, `StateDirectory=` (/var/lib/antisway, or
//! /var/lib/antisway/%i for the per-crane template), and the shipped settings put
//! `recorder.dir` inside it. Here that layout is laid out under a temp dir the way systemd
//! does it at start (owned by the daemon's user, `StateDirectoryMode=`), and the daemon is
//! run as a non-root user with the shipped settings file and `recorder.dir` mapped there:
//! SIGUSR1 writes its dump. The same run with a directory the user cannot write warns at
//! start, exports `antisway_recorder_writable 0` and counts the lost dump.
//!
//! As root (CI) the daemon is started through `setpriv` as nobody (uid 65534); as any other
//! user it already is non-root.

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use crate::common::{free_port, http_get, metric, repo_path, tool_available, wait_until, TestPlc};

/// The unprivileged user the daemon runs as when the test runs as root.
const NOBODY: u32 = 65534;

fn unit_value(unit: &str, key: &str) -> String {
    let text = std::fs::read_to_string(repo_path(&format!("deploy/systemd/{unit}"))).unwrap();
    let values: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix(&format!("{key}=")))
        .collect();
    assert_eq!(
        values.len(),
        1,
        "{unit}: one {key}= expected, found {values:?}"
    );
    values[0].trim().to_string()
}

/// `recorder.dir` of the shipped settings file.
fn shipped_recorder_dir() -> String {
    let text = std::fs::read_to_string(repo_path("config/default.toml")).unwrap();
    let doc: toml::Table = text.parse().unwrap();
    doc["recorder"]["dir"].as_str().unwrap().to_string()
}

fn is_root() -> bool {
    std::fs::metadata("/proc/self").unwrap().uid() == 0
}

/// The state directory systemd would create for `state` (a `StateDirectory=` value) under
/// `root`, owned by the daemon's user when `writable`, else by root (or read-only).
fn lay_out_state_dir(root: &Path, state: &str, mode: u32, writable: bool) -> PathBuf {
    let dir = root.join("var/lib").join(state);
    std::fs::create_dir_all(&dir).unwrap();
    // systemd creates the parents of a nested StateDirectory root-owned 0755.
    let mut p = root.to_path_buf();
    for part in Path::new("var/lib").join(state).components() {
        p.push(part);
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    if writable {
        if is_root() {
            std::os::unix::fs::chown(&dir, Some(NOBODY), Some(NOBODY)).unwrap();
        }
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(mode)).unwrap();
    } else if !is_root() {
        // Not root: the owner is the test's own user, so take the write bit away instead.
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o555)).unwrap();
    }
    dir
}

/// `recorder.dir` as the daemon sees it on a real host, mapped under `root`.
fn mapped(root: &Path, dir: &str) -> PathBuf {
    let rel = dir
        .strip_prefix('/')
        .unwrap_or_else(|| panic!("recorder.dir {dir:?} is not absolute"));
    root.join(rel)
}

struct Run {
    child: Child,
    http: std::net::SocketAddr,
    log: PathBuf,
}

impl Run {
    fn start(plc: std::net::SocketAddr, recordings: &Path, log: PathBuf) -> Self {
        let http = std::net::SocketAddr::from(([127, 0, 0, 1], free_port()));
        let bin = env!("CARGO_BIN_EXE_antisway");
        let mut c = if is_root() {
            let mut c = Command::new("setpriv");
            c.args([
                &format!("--reuid={NOBODY}"),
                &format!("--regid={NOBODY}"),
                "--clear-groups",
                "--",
                bin,
            ]);
            c
        } else {
            Command::new(bin)
        };
        c.current_dir("/")
            .env_remove("RUST_LOG")
            .arg("run")
            .arg("--config")
            .arg(repo_path("config/default.toml"))
            .env("ANTISWAY__RECORDER__DIR", recordings)
            .env("ANTISWAY__PLC__ADDRESS", plc.to_string())
            .env("ANTISWAY__TELEMETRY__BIND", http.to_string())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap());
        let child = c.spawn().unwrap();
        let run = Self { child, http, log };
        assert!(
            wait_until(Duration::from_secs(10), || http_get(run.http, "/healthz")
                .is_some())
            .is_some(),
            "daemon HTTP never came up; log:\n{}",
            run.log_text()
        );
        run
    }

    fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    fn metric(&self, series: &str) -> Option<f64> {
        http_get(self.http, "/metrics").and_then(|(_, body)| metric(&body, series))
    }

    fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([&format!("-{sig}"), &self.child.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill -{sig}");
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn csv_files(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "csv"))
                .collect()
        })
        .unwrap_or_default()
}

fn temp_root(tag: &str) -> PathBuf {
    let root = std::env::temp_dir().join(format!("antisway-state-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o755)).unwrap();
    root
}

/// The shipped layout: the units' StateDirectory holds the shipped recorder.dir, for the
/// single-crane unit and (with the dir its header tells each crane to set) the template.
#[test]
fn the_shipped_recorder_dir_is_inside_each_units_state_directory() {
    let dir = shipped_recorder_dir();
    let state = unit_value("antisway.service", "StateDirectory");
    assert_eq!(state, "antisway");
    assert!(
        dir.starts_with(&format!("/var/lib/{state}/")),
        "recorder.dir {dir:?} is outside /var/lib/{state}: the unit would not let it write"
    );
    let template_state = unit_value("antisway@.service", "StateDirectory");
    assert_eq!(template_state, "antisway/%i");
    let template = std::fs::read_to_string(repo_path("deploy/systemd/antisway@.service")).unwrap();
    let documented = template
        .lines()
        .find_map(|l| l.strip_prefix("#   [recorder]  dir = \""))
        .and_then(|l| l.split('"').next())
        .expect("the template's header names the per-crane recorder.dir");
    assert!(
        documented.starts_with(&format!(
            "/var/lib/{}/",
            template_state.replace("%i", "sts01")
        )),
        "{documented}"
    );
    for unit in ["antisway.service", "antisway@.service"] {
        assert_eq!(unit_value(unit, "StateDirectoryMode"), "0750", "{unit}");
        assert_eq!(unit_value(unit, "User"), "antisway", "{unit}");
    }
}

/// The must-show: non-root, the unit's directory settings, SIGUSR1 -> a dump on disk.
#[test]
fn a_non_root_daemon_writes_its_sigusr1_dump_into_the_units_state_directory() {
    if is_root() && !tool_available("setpriv") {
        return;
    }
    let root = temp_root("ok");
    let state = unit_value("antisway.service", "StateDirectory");
    let mode =
        u32::from_str_radix(&unit_value("antisway.service", "StateDirectoryMode"), 8).unwrap();
    let state_dir = lay_out_state_dir(&root, &state, mode, true);
    let recordings = mapped(&root, &shipped_recorder_dir());
    assert!(recordings.starts_with(&state_dir));
    let plc = TestPlc::start(free_port());
    let run = Run::start(plc.addr, &recordings, root.join("daemon.log"));
    assert!(
        wait_until(Duration::from_secs(5), || run
            .metric("antisway_recorder_writable")
            == Some(1.0))
        .is_some(),
        "antisway_recorder_writable never 1; log:\n{}",
        run.log_text()
    );
    assert!(
        !run.log_text().contains("recorder.dir is not writable"),
        "{}",
        run.log_text()
    );
    // Let the ring fill a little, then ask for the dump.
    std::thread::sleep(Duration::from_millis(500));
    run.signal("USR1");
    // The dump's file exists from its first byte: wait until the recorder counts it
    // written (after its last byte was flushed), then look at it.
    assert!(
        wait_until(Duration::from_secs(5), || run
            .metric("antisway_recorder_files_total")
            == Some(1.0))
        .is_some(),
        "no dump in {}; log:\n{}",
        recordings.display(),
        run.log_text()
    );
    let files = csv_files(&recordings);
    assert_eq!(files.len(), 1, "{files:?}");
    let meta = std::fs::metadata(&files[0]).unwrap();
    if is_root() {
        assert_eq!(meta.uid(), NOBODY, "written by the daemon's user");
    }
    assert!(meta.len() > 1000, "{} bytes", meta.len());
    let text = std::fs::read_to_string(&files[0]).unwrap();
    assert!(text.contains("reason: requested"), "{text:.300}");
    assert!(wait_until(Duration::from_secs(3), || run
        .metric("antisway_recorder_files_total")
        == Some(1.0))
    .is_some());
    assert_eq!(
        run.metric("antisway_recorder_write_errors_total"),
        Some(0.0)
    );
    drop(run);
    let _ = std::fs::remove_dir_all(&root);
}

/// The other side: a directory the daemon's user cannot write is named at start, exported
/// as 0 and the lost dump counted, so it cannot go unnoticed until a FAULT.
#[test]
fn an_unwritable_recorder_dir_is_warned_at_start_and_exported() {
    if is_root() && !tool_available("setpriv") {
        return;
    }
    let root = temp_root("ro");
    let state_dir = lay_out_state_dir(&root, "antisway", 0o750, false);
    let recordings = state_dir.join("recordings");
    let plc = TestPlc::start(free_port());
    let run = Run::start(plc.addr, &recordings, root.join("daemon.log"));
    assert!(
        wait_until(Duration::from_secs(5), || run
            .metric("antisway_recorder_writable")
            == Some(0.0))
        .is_some(),
        "antisway_recorder_writable never 0; log:\n{}",
        run.log_text()
    );
    let log = run.log_text();
    assert!(
        log.contains("recorder.dir is not writable") && log.contains("Permission denied"),
        "{log}"
    );
    run.signal("USR1");
    assert!(
        wait_until(Duration::from_secs(5), || run
            .metric("antisway_recorder_write_errors_total")
            .is_some_and(|n| n >= 1.0))
        .is_some(),
        "log:\n{}",
        run.log_text()
    );
    assert!(csv_files(&recordings).is_empty());
    assert_eq!(run.metric("antisway_recorder_writable"), Some(0.0));
    drop(run);
    let _ = std::fs::set_permissions(&state_dir, std::fs::Permissions::from_mode(0o755));
    let _ = std::fs::remove_dir_all(&root);
}
