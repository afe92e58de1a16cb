//! `antisway calibrate` on hostile input, through the real binary: `/dev/zero` (an endless
//! line) is refused with exit 2 within 2 s in bounded memory; impossible values (a 1e298
//! rad sway) are dropped by the daemon's plausibility rules and counted in the report,
//! never fitted; an unwritable `--out` is exit 2.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::common::{antisway, tool_available};
use antisway::recorder::{write_records, Record};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "antisway-calin-{name}-{}-{}",
        std::process::id(),
        crate::common::free_port()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `Maximum resident set size (kbytes): N` of `/usr/bin/time -v` output.
fn max_rss_kb(stderr: &str) -> Option<u64> {
    stderr
        .lines()
        .find(|l| l.contains("Maximum resident set size"))?
        .rsplit(':')
        .next()?
        .trim()
        .parse()
        .ok()
}

#[test]
#[cfg_attr(
    missing_gnu_time,
    ignore = "/usr/bin/time (GNU time) is not installed (.ci/run installs it)"
)]
fn dev_zero_exits_2_within_2_s_in_bounded_memory() {
    if !tool_available("/usr/bin/time") {
        return;
    }
    let dir = scratch("zero");
    let t0 = Instant::now();
    let out = std::process::Command::new("/usr/bin/time")
        .arg("-v")
        .arg(env!("CARGO_BIN_EXE_antisway"))
        .args(["calibrate", "/dev/zero", "--out"])
        .arg(dir.join("cal.toml"))
        .current_dir(std::env::temp_dir())
        .output()
        .unwrap();
    let took = t0.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    // `time -v` exits with the command's code.
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("/dev/zero:1: a line longer than 4096 bytes"),
        "{stderr}"
    );
    let rss = max_rss_kb(&stderr).expect("no RSS in the time -v output");
    eprintln!(
        "antisway calibrate /dev/zero: exit 2 after {:.3} s, max RSS {} kB",
        took.as_secs_f64(),
        rss
    );
    // The bounds: 2 s (the run takes milliseconds; the margin is for a loaded CI
    // machine) and 100 MB.
    assert!(took <= Duration::from_secs(2), "{took:?}");
    assert!(rss <= 100 * 1024, "{rss} kB");
    assert!(!dir.join("cal.toml").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// Free sway at rest (trolley still, no command) for `seconds` at 100 Hz with `sway` rad.
fn free_rows(seconds: f64, sway: f64) -> Vec<Record> {
    (0..(seconds * 100.0) as usize)
        .map(|i| Record {
            time: i as f64 * 0.01,
            mode: antisway::control::Mode::Shadow,
            trolley_position: 10.0,
            trolley_velocity: 0.0,
            cable_length: 25.0,
            mass: 30_000.0,
            sway_measured: sway,
            sway_used: 0.0,
            operator_acceleration: 0.0,
            command: 0.0,
            frequency_hz: 0.1,
            model_mass: 30_000.0,
            ..Record::default()
        })
        .collect()
}

#[test]
fn impossible_sway_values_are_dropped_and_counted_never_fitted() {
    let dir = scratch("sway");
    let path = dir.join("recording.csv");
    // 30 s of "free sway" at 1e298 rad, then 5 s of a plausible but motionless sensor.
    let mut rows = free_rows(30.0, 1e298);
    rows.extend(free_rows(5.0, 0.0).into_iter().map(|r| Record {
        time: r.time + 30.0,
        ..r
    }));
    let mut text = Vec::new();
    write_records(&mut text, "hostile", rows.iter()).unwrap();
    std::fs::write(&path, text).unwrap();
    let out_file = dir.join("cal.toml");
    let out = antisway()
        .arg("calibrate")
        .arg(&path)
        .arg("--out")
        .arg(&out_file)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stdout}\n{stderr}");
    assert!(
        stdout.contains(
            "recording.csv: 500 rows kept, 3000 dropped outside the daemon's plausibility rules (3000 sway_angle)"
        ),
        "{stdout}"
    );
    assert!(
        !out_file.exists(),
        "a calibration was written from impossible values"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_unwritable_out_exits_2() {
    let dir = scratch("out");
    let path = dir.join("recording.csv");
    let mut text = Vec::new();
    write_records(&mut text, "short", free_rows(1.0, 0.01).iter()).unwrap();
    std::fs::write(&path, text).unwrap();
    let file = dir.join("a-regular-file");
    std::fs::write(&file, "").unwrap();
    for out_path in [file.join("cal.toml"), dir.clone()] {
        let out = antisway()
            .arg("calibrate")
            .arg(&path)
            .arg("--out")
            .arg(&out_path)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains(&format!("cannot write --out {}", out_path.display())),
            "{stderr}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
