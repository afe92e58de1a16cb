//! The alerting that ships: every rule of alerts.yml has a `runbook_url` whose anchor is a
//! section of docs/runbook.md (which the .deb installs at that path), and the shipped
//! Alertmanager routing pages once per cause. The inhibition is checked with Debian's
//! `prometheus-alertmanager` on loopback: alerts are posted through its API as Prometheus
//! would send them, and what it holds back and what reaches the webhook are read back.
//! (Firing and quiet are promtool's: deploy/compose/prometheus/alerts_test.yml. The whole
//! chain from a killed PLC to one page is tests/solo/deploy/prometheus_end_to_end.rs.)

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::common::{free_port, http_get, repo_path, tool_available, wait_until};

const RUNBOOK_PREFIX: &str = "file:///usr/share/doc/antisway/runbook.md#";

/// GitHub's heading anchor for the headings this runbook uses (letters, digits, spaces).
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            'a'..='z' | '0'..='9' | '-' | '_' => Some(c),
            ' ' => Some('-'),
            _ => None,
        })
        .collect()
}

#[test]
fn every_alert_has_a_runbook_url_to_a_section_the_package_ships() {
    let rules = std::fs::read_to_string(repo_path("deploy/compose/prometheus/alerts.yml")).unwrap();
    let runbook = std::fs::read_to_string(repo_path("docs/runbook.md")).unwrap();
    let anchors: BTreeSet<String> = runbook
        .lines()
        .filter_map(|l| l.strip_prefix("## "))
        .map(slug)
        .collect();
    let blocks: Vec<&str> = rules.split("- alert: ").skip(1).collect();
    assert!(blocks.len() >= 14, "{} rules", blocks.len());
    for block in blocks {
        let name = block.lines().next().unwrap().trim();
        let url = block
            .lines()
            .find_map(|l| l.trim().strip_prefix("runbook_url: "))
            .unwrap_or_else(|| panic!("{name}: no runbook_url"))
            .trim_matches('"');
        let anchor = url
            .strip_prefix(RUNBOOK_PREFIX)
            .unwrap_or_else(|| panic!("{name}: runbook_url {url} is not {RUNBOOK_PREFIX}..."));
        assert_eq!(anchor, slug(name), "{name}: anchor");
        assert!(
            anchors.contains(anchor),
            "{name}: docs/runbook.md has no section #{anchor} ({anchors:?})"
        );
    }
    let manifest = std::fs::read_to_string(repo_path("Cargo.toml")).unwrap();
    assert!(
        manifest.contains(r#"["docs/runbook.md", "usr/share/doc/antisway/runbook.md", "644"]"#),
        "the .deb must install docs/runbook.md where runbook_url points"
    );
}

/// A child killed on drop.
struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The webhook: (crane, alertname, status) of every alert of every notification.
#[derive(Clone, Default)]
struct Hook {
    seen: Arc<Mutex<Vec<(String, String, String)>>>,
}

impl Hook {
    fn serve(listener: TcpListener) -> Self {
        let hook = Hook::default();
        let h = hook.clone();
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                let Ok(stream) = stream else { break };
                let mut reader = BufReader::new(stream);
                let mut len = 0usize;
                let mut line = String::new();
                loop {
                    line.clear();
                    if reader.read_line(&mut line).unwrap_or(0) == 0 {
                        break;
                    }
                    let l = line.trim_end();
                    if l.is_empty() {
                        break;
                    }
                    if let Some((k, v)) = l.split_once(':') {
                        if k.eq_ignore_ascii_case("content-length") {
                            len = v.trim().parse().unwrap_or(0);
                        }
                    }
                }
                let mut body = vec![0u8; len];
                if reader.read_exact(&mut body).is_ok() {
                    if let Ok(v) = serde_json::from_slice::<serde_json::Value>(&body) {
                        let mut seen = h.seen.lock().unwrap();
                        for a in v["alerts"].as_array().into_iter().flatten() {
                            seen.push((
                                a["labels"]["crane"].as_str().unwrap_or("").to_string(),
                                a["labels"]["alertname"].as_str().unwrap_or("").to_string(),
                                a["status"].as_str().unwrap_or("").to_string(),
                            ));
                        }
                    }
                }
                let mut s = reader.into_inner();
                let _ = s.write_all(
                    b"HTTP/1.1 200 OK\r\nContent-Length: 0\r\nConnection: close\r\n\r\n",
                );
            }
        });
        hook
    }

    /// Alert names paged (firing) per crane.
    fn paged(&self) -> BTreeMap<String, BTreeSet<String>> {
        let mut m: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (crane, name, status) in self.seen.lock().unwrap().iter() {
            if status == "firing" {
                m.entry(crane.clone()).or_default().insert(name.clone());
            }
        }
        m
    }
}

fn post_json(addr: SocketAddr, path: &str, body: &str) -> u16 {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(1)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(
        s,
        "POST {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut resp = String::new();
    let _ = s.read_to_string(&mut resp);
    resp.split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0)
}

/// GET `path` as JSON (the body may come chunked).
fn get_json(addr: SocketAddr, path: &str) -> Option<serde_json::Value> {
    let (code, body) = http_get(addr, path)?;
    if code != 200 {
        return None;
    }
    serde_json::from_str(&body).ok().or_else(|| {
        // Transfer-Encoding: chunked: "<hex size>\r\n<data>\r\n" ... "0\r\n\r\n".
        let mut rest = body.as_str();
        let mut joined = String::new();
        while let Some((size, tail)) = rest.split_once("\r\n") {
            let n = usize::from_str_radix(size.trim(), 16).ok()?;
            if n == 0 {
                break;
            }
            joined.push_str(tail.get(..n)?);
            rest = tail.get(n + 2..)?;
        }
        serde_json::from_str(&joined).ok()
    })
}

/// What Prometheus would send for `alertname` on `crane` (labels as alerts.yml gives them).
fn alert(alertname: &str, crane: &str, severity: &str) -> serde_json::Value {
    serde_json::json!({
        "labels": {
            "alertname": alertname,
            "job": "antisway",
            "crane": crane,
            "instance": format!("{crane}:9187"),
            "severity": severity,
        },
        "annotations": {"summary": format!("{alertname} on {crane}")},
    })
}

#[test]
#[cfg_attr(
    missing_alertmanager,
    ignore = "prometheus-alertmanager is not installed (.ci/run installs it)"
)]
fn a_plc_drop_pages_once_and_a_down_daemon_holds_back_the_rest() {
    if !tool_available("prometheus-alertmanager") {
        return;
    }
    let dir = std::env::temp_dir().join(format!(
        "antisway-am-{}-{}",
        std::process::id(),
        free_port()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let hook_listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let hook_addr = hook_listener.local_addr().unwrap();
    let hook = Hook::serve(hook_listener);
    // The shipped routing and inhibit rules, the webhook pointed here, short waits so the
    // test does not sit through group_wait (the inhibit rules are untouched).
    let shipped =
        std::fs::read_to_string(repo_path("deploy/compose/alertmanager/alertmanager.yml")).unwrap();
    let cfg = shipped
        .replace("http://webhook:9099/", &format!("http://{hook_addr}/"))
        .replace("group_wait: 10s", "group_wait: 1s")
        .replace("group_interval: 1m", "group_interval: 1s");
    assert!(cfg.contains(&hook_addr.to_string()) && cfg.contains("group_wait: 1s"));
    assert_eq!(
        cfg.split("inhibit_rules:").nth(1),
        shipped.split("inhibit_rules:").nth(1),
        "the inhibit rules are tested as shipped"
    );
    std::fs::write(dir.join("alertmanager.yml"), cfg).unwrap();
    let am = SocketAddr::from(([127, 0, 0, 1], free_port()));
    let _am = Proc(
        Command::new("prometheus-alertmanager")
            .arg(format!(
                "--config.file={}",
                dir.join("alertmanager.yml").display()
            ))
            .arg(format!("--storage.path={}", dir.join("data").display()))
            .arg(format!("--web.listen-address={am}"))
            .arg("--cluster.listen-address=")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.join("alertmanager.log")).unwrap())
            .spawn()
            .unwrap(),
    );
    let log = || std::fs::read_to_string(dir.join("alertmanager.log")).unwrap_or_default();
    assert!(
        wait_until(Duration::from_secs(20), || http_get(am, "/-/ready")
            .is_some_and(|(c, _)| c == 200))
        .is_some(),
        "alertmanager never ready:\n{}",
        log()
    );
    // sts01: its PLC dropped (disconnected, FAULT, and the episodes counted).
    // sts02: a FAULT with the PLC connected (a sensor): pages.
    // sts03: the daemon cannot be scraped; what its last scrapes said is held back.
    let alerts = serde_json::json!([
        alert("AntiswayPlcDisconnected", "sts01", "critical"),
        alert("AntiswayFault", "sts01", "warning"),
        alert("AntiswayFaultsFrequent", "sts01", "warning"),
        alert("AntiswayFault", "sts02", "warning"),
        alert("AntiswayDown", "sts03", "critical"),
        alert("AntiswayNotCycling", "sts03", "critical"),
        alert("AntiswayFault", "sts03", "warning"),
        alert("AntiswayRecorderNotWriting", "sts03", "warning"),
    ]);
    assert_eq!(
        post_json(am, "/api/v2/alerts", &alerts.to_string()),
        200,
        "{}",
        log()
    );

    let expected: BTreeMap<(&str, &str), &str> = [
        (("sts01", "AntiswayPlcDisconnected"), "active"),
        (("sts01", "AntiswayFault"), "suppressed"),
        (("sts01", "AntiswayFaultsFrequent"), "suppressed"),
        (("sts02", "AntiswayFault"), "active"),
        (("sts03", "AntiswayDown"), "active"),
        (("sts03", "AntiswayNotCycling"), "suppressed"),
        (("sts03", "AntiswayFault"), "suppressed"),
        (("sts03", "AntiswayRecorderNotWriting"), "suppressed"),
    ]
    .into_iter()
    .collect();
    let mut states = BTreeMap::new();
    let settled = wait_until(Duration::from_secs(10), || {
        let Some(v) = get_json(am, "/api/v2/alerts") else {
            return false;
        };
        states = v
            .as_array()
            .into_iter()
            .flatten()
            .map(|a| {
                (
                    (
                        a["labels"]["crane"].as_str().unwrap_or("").to_string(),
                        a["labels"]["alertname"].as_str().unwrap_or("").to_string(),
                    ),
                    a["status"]["state"].as_str().unwrap_or("").to_string(),
                )
            })
            .collect::<BTreeMap<_, _>>();
        states.len() == expected.len()
            && expected.iter().all(|((c, n), s)| {
                states
                    .get(&(c.to_string(), n.to_string()))
                    .map(String::as_str)
                    == Some(*s)
            })
    });
    assert!(settled.is_some(), "alert states {states:#?}\n{}", log());

    // What was paged: one alert per crane, the cause.
    let want: BTreeMap<String, BTreeSet<String>> = [
        ("sts01", "AntiswayPlcDisconnected"),
        ("sts02", "AntiswayFault"),
        ("sts03", "AntiswayDown"),
    ]
    .into_iter()
    .map(|(c, n)| (c.to_string(), BTreeSet::from([n.to_string()])))
    .collect();
    assert!(
        wait_until(Duration::from_secs(10), || hook.paged() == want).is_some(),
        "paged {:?}\n{}",
        hook.paged(),
        log()
    );
    // Several group intervals later, still nothing else.
    std::thread::sleep(Duration::from_secs(3));
    assert_eq!(hook.paged(), want);
    let _ = std::fs::remove_dir_all(&dir);
}
