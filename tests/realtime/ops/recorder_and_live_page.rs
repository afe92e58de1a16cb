//! The flight recorder and the live page against a real daemon and simulator on loopback
//! (crane time 10x faster than the wall clock):
//! - a FAULT (the PLC killed) writes a recording holding the minute before it;
//! - `/live` serves the self-contained page and `/live.json` the cycle's values;
//! - a real browser (Debian's chromium, headless) loads `/live` and the plot advances
//!   with no script error; a screenshot is written to the test's target dir.

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use antisway::control::Mode;
use antisway::plc::StatusWord;
use antisway::recorder::read_records;

use crate::common::{free_port, http_get, tool_available, wait_until, Daemon, Sim};

const SPEED: &str = "10";

fn recordings_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn fault_files(dir: &std::path::Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.to_string_lossy().contains("fault-"))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn a_fault_writes_the_minute_before_it_and_live_json_follows_the_cycle() {
    let dir = recordings_dir("recorder-fault");
    let mut sim = Sim::start(free_port(), &["--speed", SPEED], &[]);
    let dir_s = dir.to_string_lossy().to_string();
    let mut d = Daemon::start(
        sim.addr,
        &[
            ("ANTISWAY__CYCLE__TIME_SCALE", SPEED),
            ("ANTISWAY__RECORDER__DIR", &dir_s),
        ],
    );
    // 75 s of crane time ACTIVE (the built-in container cycle moves the trolley), and at
    // least 60 s of it in the recorder's ring: a loaded host runs fewer cycles per second
    // of wall time (571 instead of 750 in 7.5 s was seen on a debug build), so wait for the
    // ring (up to 30 s) rather than for a fixed time.
    std::thread::sleep(Duration::from_millis(7_500));
    let _ = wait_until(Duration::from_secs(30), || {
        http_get(d.http, "/live.json")
            .and_then(|(_, json)| serde_json::from_str::<serde_json::Value>(&json).ok())
            .and_then(|v| v["recorder_seconds"].as_f64())
            .is_some_and(|s| s > 60.0)
    });
    let (code, page) = http_get(d.http, "/live").unwrap();
    assert_eq!(code, 200);
    assert!(
        page.contains("<canvas") && !page.contains("http://") && !page.contains("https://"),
        "the page must be self-contained"
    );
    let (code, json) = http_get(d.http, "/live.json").unwrap();
    assert_eq!(code, 200, "{json}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["mode"], "active", "{json}");
    assert!(v["cycles"].as_u64().unwrap_or(0) > 100, "{json}");
    assert!(
        v["frequency_hz"]
            .as_f64()
            .is_some_and(|f| f > 0.05 && f < 0.3),
        "{json}"
    );
    assert!(
        v["recorder_seconds"].as_f64().is_some_and(|s| s > 60.0),
        "{json}"
    );
    // (A loaded host may already have had a short stale-input fault: each one is a file.)
    let before_kill = fault_files(&dir).len();

    sim.kill();
    let plc_files = || -> Vec<PathBuf> {
        fault_files(&dir)
            .into_iter()
            .filter(|p| p.to_string_lossy().contains("fault-plc_"))
            .collect()
    };
    let written = wait_until(Duration::from_secs(5), || !plc_files().is_empty());
    assert!(
        written.is_some(),
        "no recording after the fault; log:\n{}",
        d.log_text()
    );
    let files = plc_files();
    assert_eq!(files.len(), 1, "{files:?}");
    let mut records = Vec::new();
    wait_until(Duration::from_secs(2), || {
        records = read_records(&files[0]).unwrap_or_default();
        records.last().is_some_and(|r| r.mode == Mode::Fault)
    });
    let name = files[0].file_name().unwrap().to_string_lossy().to_string();
    assert!(name.contains("fault-plc_"), "{name}");
    let last = records.last().expect("records");
    assert_eq!(last.mode, Mode::Fault);
    let fault_at = last.time;
    let before: Vec<_> = records.iter().filter(|r| r.time < fault_at).collect();
    let span = fault_at - before.first().map_or(fault_at, |r| r.time);
    assert!(
        span >= 60.0,
        "the recording holds {span:.1} s before the fault"
    );
    let active = before.iter().filter(|r| r.mode == Mode::Active).count();
    assert!(
        active as f64 >= 0.5 * before.len() as f64,
        "{active}/{}",
        before.len()
    );
    // Every command is finite; every reading too, except on the cycles that had none: a
    // FAULT cycle (the kill's, or a short stale-input episode on a loaded host, see above)
    // and a cycle that coasted on the model through a missing reply (status bit 11;
    // tests/offline/daemon/contract_cycles.rs asserts the coast bound).
    assert!(before.iter().all(|r| r.command.is_finite()));
    let had_reading = |r: &&antisway::recorder::Record| {
        r.mode != Mode::Fault && r.status & StatusWord::COASTING == 0
    };
    assert!(before
        .iter()
        .filter(|r| had_reading(r))
        .all(|r| r.cable_length.is_finite()));
    eprintln!(
        "fault recording {name}: {} records, {span:.1} s before the fault",
        records.len()
    );
    // The writer thread logs the dump after the file is complete; the file can be read
    // (and was, above) before that line is in the log.
    wait_until(Duration::from_secs(5), || {
        d.log_text().matches("flight recording written").count() > before_kill
    });
    let log = d.log_text();
    let episodes = log
        .matches("-> fault")
        .count()
        .max(log.matches("mode active -> fault").count());
    let written = log.matches("flight recording written").count();
    assert_eq!(
        written,
        before_kill + 1,
        "one file per fault episode ({episodes} in the log):\n{log}"
    );
    assert_eq!(d.terminate(), Some(0));
}

#[test]
fn chromium_loads_the_live_page_and_the_plot_advances() {
    let browser = ["chromium", "chromium-browser"].into_iter().find(|b| {
        Command::new("sh")
            .args(["-c", &format!("command -v {b}")])
            .output()
            .is_ok_and(|o| o.status.success())
    });
    let Some(browser) = browser else {
        // The same rule as every tool: missing fails in CI, skips elsewhere.
        let _ = tool_available("chromium");
        return;
    };
    let dir = recordings_dir("live-page");
    let dir_s = dir.to_string_lossy().to_string();
    let sim = Sim::start(free_port(), &["--speed", SPEED], &[]);
    let d = Daemon::start(
        sim.addr,
        &[
            ("ANTISWAY__CYCLE__TIME_SCALE", SPEED),
            ("ANTISWAY__RECORDER__DIR", &dir_s),
        ],
    );
    std::thread::sleep(Duration::from_secs(2));
    let url = format!("http://{}/live", d.http);
    let profile = dir.join("profile");
    let run = |extra: &[&str]| {
        Command::new(browser)
            .args([
                "--headless=new",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--disable-extensions",
                "--enable-logging=stderr",
                "--v=0",
                "--window-size=1280,900",
                "--virtual-time-budget=6000",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .args(extra)
            .arg(&url)
            .output()
            .unwrap()
    };
    let out = run(&["--dump-dom"]);
    let dom = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    let samples: u32 = dom
        .split("data-samples=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    assert!(
        samples >= 5,
        "the plot did not advance ({samples} samples)\nDOM:\n{dom}\nstderr:\n{err}"
    );
    assert!(dom.contains(">ACTIVE<"), "mode not shown as ACTIVE:\n{dom}");
    assert!(dom.contains("live, cycle"), "{dom}");
    for bad in ["Uncaught", "ERROR:CONSOLE", "TypeError", "ReferenceError"] {
        assert!(!err.contains(bad), "browser console error ({bad}):\n{err}");
    }
    let shot = dir.join("live.png");
    let out = run(&[&format!("--screenshot={}", shot.display())]);
    assert!(
        shot.metadata().is_ok_and(|m| m.len() > 10_000),
        "no screenshot: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!(
        "live page: {samples} samples in the plot; screenshot {}",
        shot.display()
    );
}
