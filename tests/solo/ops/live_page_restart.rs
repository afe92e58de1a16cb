//! `/live` after a daemon restart, in a real browser (Debian's chromium, headless): the page
//! loads the daemon's history, the daemon is stopped and a new one started on the same
//! port, and the page must plot the NEW daemon's data within 2 s of the new daemon
//! answering (the page polls every 250 ms: 2 s is eight polls).
//!
//! The page names the boot id of the data it plots, how many points it plotted and how
//! many restarts it saw in its title; the test reads the title from chromium's own
//! DevTools HTTP endpoint (`/json/list`), so nothing in the page is there for the test.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{antisway, free_port, http_get, tool_available, wait_until, TestPlc};

/// A child process killed on drop.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn daemon(plc: SocketAddr, http: SocketAddr, dir: &std::path::Path, n: u32) -> Killed {
    let log = std::fs::File::create(dir.join(format!("daemon-{n}.log"))).unwrap();
    let child = antisway()
        .arg("run")
        .env("ANTISWAY__RECORDER__DIR", dir.join("recordings"))
        .env("ANTISWAY__PLC__ADDRESS", plc.to_string())
        .env("ANTISWAY__TELEMETRY__BIND", http.to_string())
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap();
    Killed(child)
}

fn boot_id(http: SocketAddr) -> Option<String> {
    let (code, body) = http_get(http, "/live.json")?;
    let v: serde_json::Value = serde_json::from_str(&body).ok()?;
    (code == 200).then(|| v["boot_id"].as_str().map(str::to_owned))?
}

/// GET from chromium's DevTools HTTP endpoint, which keeps the connection open: the body
/// is read by its Content-Length.
fn devtools_get(addr: SocketAddr, path: &str) -> Option<String> {
    use std::io::{BufRead, BufReader, Read, Write};
    let mut s = std::net::TcpStream::connect_timeout(&addr, Duration::from_millis(200)).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(2))).ok()?;
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
    )
    .ok()?;
    let mut r = BufReader::new(s);
    let mut len = None;
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).ok()? == 0 {
            return None;
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':') {
            if k.eq_ignore_ascii_case("content-length") {
                len = v.trim().parse::<usize>().ok();
            }
        }
    }
    let mut body = vec![0u8; len?];
    r.read_exact(&mut body).ok()?;
    String::from_utf8(body).ok()
}

/// The page's title, from chromium's DevTools target list.
fn title(devtools: SocketAddr) -> Option<String> {
    let body = devtools_get(devtools, "/json/list")?;
    let v: serde_json::Value = serde_json::from_str(&body).ok()?;
    v.as_array()?
        .iter()
        .find(|t| t["type"] == "page" && t["url"].as_str().is_some_and(|u| u.ends_with("/live")))
        .and_then(|t| t["title"].as_str().map(str::to_owned))
}

/// Points plotted for `boot`, per the title ("... | boot B | N points, M plotted | ...").
fn plotted_for(title: &str, boot: &str) -> Option<u64> {
    if !title.contains(&format!("| boot {boot} |")) {
        return None;
    }
    let (_, rest) = title.split_once(" points, ")?;
    rest.split_whitespace().next()?.parse().ok()
}

#[test]
fn after_a_daemon_restart_the_live_page_plots_new_data_within_2_s() {
    // Needs the machine to itself: alone in this binary (main.rs).
    let _alone = crate::alone();
    let browser = ["chromium", "chromium-browser"].into_iter().find(|b| {
        Command::new("sh")
            .args(["-c", &format!("command -v {b}")])
            .output()
            .is_ok_and(|o| o.status.success())
    });
    let Some(browser) = browser else {
        let _ = tool_available("chromium");
        return;
    };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("live-restart");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let plc = TestPlc::start(free_port());
    let http = SocketAddr::from(([127, 0, 0, 1], free_port()));
    let mut first = daemon(plc.addr, http, &dir, 1);
    let boot1 = wait_until(Duration::from_secs(10), || boot_id(http).is_some())
        .and_then(|_| boot_id(http))
        .expect("the first daemon's /live.json");
    // A few seconds of history before the browser comes.
    std::thread::sleep(Duration::from_secs(2));

    let devtools = SocketAddr::from(([127, 0, 0, 1], free_port()));
    let _browser = Killed(
        Command::new(browser)
            .args([
                "--headless=new",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--disable-extensions",
                "--window-size=1280,1200",
            ])
            .arg(format!("--remote-debugging-port={}", devtools.port()))
            .arg(format!("--user-data-dir={}", dir.join("profile").display()))
            .arg(format!("http://{http}/live"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    // The page starts full: the daemon's history (about 2 s of it, ten points a second)
    // is plotted at once.
    let mut seen = String::new();
    let full = wait_until(Duration::from_secs(20), || {
        seen = title(devtools).unwrap_or_default();
        plotted_for(&seen, &boot1).is_some_and(|n| n >= 10)
    });
    assert!(
        full.is_some(),
        "the page never plotted the first daemon: {seen:?}"
    );

    // Stop the daemon, start another on the same port.
    let _ = Command::new("kill").arg(first.0.id().to_string()).status();
    let _ = first.0.wait();
    let _second = daemon(plc.addr, http, &dir, 2);
    let mut boot2 = None;
    wait_until(Duration::from_secs(10), || {
        boot2 = boot_id(http);
        boot2.is_some()
    });
    let up = Instant::now();
    let boot2 = boot2.expect("the second daemon's /live.json");
    assert_ne!(boot1, boot2, "a new process has a new boot id");
    let plotted = wait_until(Duration::from_secs(10), || {
        seen = title(devtools).unwrap_or_default();
        plotted_for(&seen, &boot2).is_some_and(|n| n >= 2)
    });
    let took = up.elapsed();
    eprintln!("new daemon plotted {took:?} after it answered; title {seen:?}");
    assert!(
        plotted.is_some(),
        "the page never plotted the new daemon: {seen:?}"
    );
    assert!(took <= Duration::from_secs(2), "took {took:?}: {seen:?}");
    assert!(seen.contains("restarts 1"), "{seen:?}");
}
