//! End to end with the real monitoring stack, on loopback: `antisway sim` (with its
//! own metrics endpoint) and `antisway run`, Debian's `prometheus` with the shipped scrape
//! config and alert rules (targets rewritten to loopback, 1 s scrape and evaluation), and
//! Debian's `prometheus-alertmanager` with the shipped routing, its webhook pointed at a
//! receiver this test serves.
//!
//! Asserted through the HTTP APIs: `up` is 1 for both targets; the sway-frequency series
//! equals what `antisway freq` prints for the simulated crane (5 significant digits); a
//! killed simulator puts `AntiswayPlcDisconnected` on the webhook, with the `crane` label,
//! within the rule's `for` plus two evaluation intervals (plus the one scrape that sees it),
//! and that is its only page: `AntiswayFault`, firing in Prometheus as well, is held back
//! by the shipped inhibit rule;
//! every expression of the Grafana dashboard returns data; a restarted simulator resolves
//! the alert.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::common::{
    antisway, free_port, http_get, repo_path, tool_available, wait_until, Daemon, Sim,
};

/// Scrape and rule evaluation interval of the rewritten Prometheus config [s].
const INTERVAL_S: u64 = 1;

fn loopback(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}

/// A child killed on drop.
struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The webhook receiver: every POST body, with the time it arrived.
#[derive(Clone, Default)]
struct Hook {
    bodies: Arc<Mutex<Vec<(Instant, serde_json::Value)>>>,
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
                    if let Ok(v) = serde_json::from_slice(&body) {
                        h.bodies.lock().unwrap().push((Instant::now(), v));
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

    /// When the first notification with `alertname` in `status` for `crane` arrived.
    fn first(&self, alertname: &str, status: &str, crane: &str) -> Option<Instant> {
        self.bodies.lock().unwrap().iter().find_map(|(t, v)| {
            let hit = v["alerts"].as_array()?.iter().any(|a| {
                a["labels"]["alertname"] == alertname
                    && a["labels"]["crane"] == crane
                    && a["status"] == status
            });
            hit.then_some(*t)
        })
    }
}

impl Hook {
    /// Alert names notified firing for `crane`, in order, each once.
    fn firing(&self, crane: &str) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for (_, v) in self.bodies.lock().unwrap().iter() {
            for a in v["alerts"].as_array().into_iter().flatten() {
                if a["labels"]["crane"] == crane && a["status"] == "firing" {
                    let name = a["labels"]["alertname"].as_str().unwrap_or("").to_string();
                    if !out.contains(&name) {
                        out.push(name);
                    }
                }
            }
        }
        out
    }
}

/// Every (panel title, PromQL) of the dashboard, rows' nested panels included.
fn dashboard_exprs(d: &serde_json::Value) -> Vec<(String, String)> {
    fn walk(panels: &serde_json::Value, out: &mut Vec<(String, String)>) {
        for p in panels.as_array().into_iter().flatten() {
            let title = p["title"].as_str().unwrap_or("").to_string();
            for t in p["targets"].as_array().into_iter().flatten() {
                if let Some(e) = t["expr"].as_str() {
                    out.push((title.clone(), e.to_string()));
                }
            }
            walk(&p["panels"], out);
        }
    }
    let mut out = Vec::new();
    walk(&d["panels"], &mut out);
    out
}

/// A dashboard expression as Grafana sends it with this stack's variables: job
/// `antisway`, crane `sim-1`, Grafana's interval macros at this scrape interval.
fn substitute(expr: &str) -> String {
    expr.replace("$__rate_interval", "1m")
        .replace("$__interval", "5s")
        .replace("$__range", "5m")
        .replace("${job}", "antisway")
        .replace("$job", "antisway")
        .replace("${crane:regex}", "sim-1")
        .replace("${crane}", "sim-1")
        .replace("$crane", "sim-1")
}

fn encode_query(q: &str) -> String {
    q.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => {
                (b as char).to_string()
            }
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// An instant query: every (labels, value) of the result vector.
fn query(prom: SocketAddr, q: &str) -> Vec<(serde_json::Value, f64)> {
    let Some((200, body)) = http_get(prom, &format!("/api/v1/query?query={}", encode_query(q)))
    else {
        return Vec::new();
    };
    let v: serde_json::Value = serde_json::from_str(&body).unwrap_or_default();
    v["data"]["result"]
        .as_array()
        .map(|r| {
            r.iter()
                .filter_map(|s| {
                    let val = s["value"][1].as_str()?.parse().ok()?;
                    Some((s["metric"].clone(), val))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// `for:` of an alert in the shipped rules, in seconds.
fn rule_for_seconds(rules: &str, alert: &str) -> u64 {
    let block = rules
        .split("- alert: ")
        .find(|b| b.starts_with(alert))
        .unwrap_or_else(|| panic!("no {alert} in alerts.yml"));
    let f = block
        .lines()
        .find_map(|l| l.trim().strip_prefix("for: "))
        .unwrap_or_else(|| panic!("{alert} has no for:"));
    f.trim_end_matches('s').parse().unwrap()
}

/// A scenario at one operating point: 50 t at 25 m, an exact load cell, no move.
fn write_scenario(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("steady.toml");
    std::fs::write(
        &p,
        "name = \"steady_50t_25m\"\ndescription = \"50 t at 25 m, at rest\"\nseed = 1\n\
         [payload]\nmass = 50000.0\n[hoist]\ninitial_length = 25.0\n\
         [load_cell]\nnoise = 0.0\n[[operator.steps]]\nwait = 100000.0\n",
    )
    .unwrap();
    p
}

/// What `antisway freq` prints for 25 m / 50 t, in the frequency model the daemon uses by
/// default (Eq. 47 on the stretched ropes).
fn freq_cli() -> f64 {
    let out = antisway()
        .args([
            "freq", "--length", "25", "--mass", "50000", "--format", "json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v[0]["eq47_stretched_hz"].as_f64().unwrap()
}

fn sig5(x: f64) -> String {
    format!("{x:.4e}")
}

#[test]
#[cfg_attr(
    any(missing_prometheus, missing_alertmanager),
    ignore = "prometheus or prometheus-alertmanager is not installed (.ci/run installs it)"
)]
fn prometheus_and_alertmanager_see_the_crane_end_to_end() {
    // Needs the machine to itself: alone in this binary (main.rs).
    let _alone = crate::alone();
    if !tool_available("prometheus") || !tool_available("prometheus-alertmanager") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("antisway-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();

    // The crane: simulator (Modbus + its metrics) and daemon.
    let scenario = write_scenario(&dir);
    let sim_metrics = loopback(free_port());
    let mut sim = Sim::start(
        free_port(),
        &[
            "--metrics",
            &sim_metrics.to_string(),
            "--scenario",
            &scenario.display().to_string(),
            "--demand",
            "0",
            "--control-word",
            "1",
        ],
        &[],
    );
    let daemon = Daemon::start(sim.addr, &[]);

    // The webhook receiver.
    let hook_listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let hook_addr = hook_listener.local_addr().unwrap();
    let hook = Hook::serve(hook_listener);

    // Alertmanager with the shipped routing, webhook to us, short waits.
    let am = loopback(free_port());
    let am_cfg = std::fs::read_to_string(repo_path("deploy/compose/alertmanager/alertmanager.yml"))
        .unwrap()
        .replace("http://webhook:9099/", &format!("http://{hook_addr}/"))
        .replace("group_wait: 10s", "group_wait: 0s")
        .replace("group_interval: 1m", "group_interval: 1s");
    assert!(am_cfg.contains(&hook_addr.to_string()) && am_cfg.contains("group_wait: 0s"));
    std::fs::write(dir.join("alertmanager.yml"), am_cfg).unwrap();
    let am_log = std::fs::File::create(dir.join("alertmanager.log")).unwrap();
    let _am = Proc(
        Command::new("prometheus-alertmanager")
            .arg(format!(
                "--config.file={}",
                dir.join("alertmanager.yml").display()
            ))
            .arg(format!("--storage.path={}", dir.join("am-data").display()))
            .arg(format!("--web.listen-address={am}"))
            .arg("--cluster.listen-address=")
            .stdout(Stdio::null())
            .stderr(am_log)
            .spawn()
            .unwrap(),
    );

    // Prometheus with the shipped scrape config and rules, targets on loopback.
    let rules = std::fs::read_to_string(repo_path("deploy/compose/prometheus/alerts.yml")).unwrap();
    std::fs::write(dir.join("alerts.yml"), &rules).unwrap();
    let prom = loopback(free_port());
    let prom_cfg = std::fs::read_to_string(repo_path("deploy/compose/prometheus/prometheus.yml"))
        .unwrap()
        .replace("antisway:9187", &daemon.http.to_string())
        .replace("antisway-sim:9188", &sim_metrics.to_string())
        .replace("alertmanager:9093", &am.to_string())
        .replace(
            "evaluation_interval: 5s",
            &format!("evaluation_interval: {INTERVAL_S}s"),
        )
        .replace(
            "scrape_interval: 1s",
            &format!("scrape_interval: {INTERVAL_S}s"),
        )
        .replace(
            "- alerts.yml",
            &format!("- {}", dir.join("alerts.yml").display()),
        );
    for gone in [
        "antisway:9187",
        "antisway-sim:9188",
        "alertmanager:9093",
        "interval: 5s",
    ] {
        assert!(!prom_cfg.contains(gone), "{gone} left in\n{prom_cfg}");
    }
    std::fs::write(dir.join("prometheus.yml"), &prom_cfg).unwrap();
    let prom_log = std::fs::File::create(dir.join("prometheus.log")).unwrap();
    let _prom = Proc(
        Command::new("prometheus")
            .arg(format!(
                "--config.file={}",
                dir.join("prometheus.yml").display()
            ))
            .arg(format!(
                "--storage.tsdb.path={}",
                dir.join("prom-data").display()
            ))
            .arg(format!("--web.listen-address={prom}"))
            .stdout(Stdio::null())
            .stderr(prom_log)
            .spawn()
            .unwrap(),
    );
    let logs = || {
        format!(
            "prometheus:\n{}\nalertmanager:\n{}\ndaemon:\n{}",
            std::fs::read_to_string(dir.join("prometheus.log")).unwrap_or_default(),
            std::fs::read_to_string(dir.join("alertmanager.log")).unwrap_or_default(),
            daemon.log_text()
        )
    };

    // Both targets up.
    let both_up = wait_until(Duration::from_secs(60), || {
        let up = query(prom, "up");
        ["antisway", "antisway-sim"].iter().all(|job| {
            up.iter()
                .any(|(m, v)| m["job"] == *job && m["crane"] == "sim-1" && *v == 1.0)
        })
    });
    assert!(
        both_up.is_some(),
        "up != 1: {:?}\n{}",
        query(prom, "up"),
        logs()
    );

    // The frequency Prometheus holds is the one `antisway freq` prints.
    let expected = freq_cli();
    let mut seen = f64::NAN;
    let same = wait_until(Duration::from_secs(30), || {
        if let Some((_, v)) = query(prom, "antisway_sway_frequency_hertz{crane=\"sim-1\"}").first()
        {
            seen = *v;
        }
        sig5(seen) == sig5(expected)
    });
    assert!(
        same.is_some(),
        "Prometheus {seen} Hz vs antisway freq {expected} Hz (5 significant digits)"
    );
    eprintln!("sway frequency: Prometheus {seen} Hz, antisway freq {expected} Hz");

    // Kill the PLC: AntiswayPlcDisconnected reaches the webhook with the crane label in
    // time, and it is the only page: AntiswayFault fires in Prometheus too, but the shipped
    // inhibit rule holds it back in Alertmanager.
    let for_s = rule_for_seconds(&rules, "AntiswayPlcDisconnected");
    let fault_for_s = rule_for_seconds(&rules, "AntiswayFault");
    assert!(
        for_s < fault_for_s,
        "the disconnect must fire before the FAULT it explains"
    );
    let killed = Instant::now();
    sim.kill();
    let budget = Duration::from_secs(for_s + 2 * INTERVAL_S + INTERVAL_S);
    let fired = wait_until(budget + Duration::from_secs(20), || {
        hook.first("AntiswayPlcDisconnected", "firing", "sim-1")
            .is_some()
    });
    assert!(
        fired.is_some(),
        "no AntiswayPlcDisconnected on the webhook\n{}",
        logs()
    );
    let took = hook
        .first("AntiswayPlcDisconnected", "firing", "sim-1")
        .map(|t| t.duration_since(killed))
        .unwrap();
    eprintln!(
        "AntiswayPlcDisconnected on the webhook {:.1} s after the kill (for {for_s} s, budget {:.0} s)",
        took.as_secs_f64(),
        budget.as_secs_f64()
    );
    assert!(
        took <= budget,
        "AntiswayPlcDisconnected took {took:?}, more than for ({for_s} s) + 2 evaluations + 1 scrape"
    );
    // AntiswayFault is firing in Prometheus (so the inhibition is what keeps it off the
    // webhook), then a few more group intervals pass.
    let fault_firing = wait_until(Duration::from_secs(fault_for_s + 20), || {
        query(
            prom,
            "ALERTS{alertname=\"AntiswayFault\",alertstate=\"firing\"}",
        )
        .iter()
        .any(|(m, _)| m["crane"] == "sim-1")
    });
    assert!(
        fault_firing.is_some(),
        "AntiswayFault never fired in Prometheus\n{}",
        logs()
    );
    std::thread::sleep(Duration::from_secs(3 * INTERVAL_S + 2));
    assert!(
        hook.first("AntiswayFault", "firing", "sim-1").is_none(),
        "a PLC drop paged AntiswayFault too: {:?}",
        hook.firing("sim-1")
    );
    assert_eq!(
        hook.firing("sim-1"),
        vec!["AntiswayPlcDisconnected".to_string()],
        "one page for a PLC drop"
    );

    // The dashboard: every panel expression returns data from this Prometheus (with the
    // crane's PLC gone, so the fault and link panels have something to show).
    let dashboard: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo_path("deploy/compose/grafana/dashboards/antisway.json"))
            .unwrap(),
    )
    .unwrap();
    let exprs = dashboard_exprs(&dashboard);
    assert!(exprs.len() >= 30, "{} dashboard expressions", exprs.len());
    let mut empty = Vec::new();
    for (title, expr) in &exprs {
        let q = substitute(expr);
        if query(prom, &q).is_empty() {
            empty.push(format!("{title}: {q}"));
        }
    }
    assert!(
        empty.is_empty(),
        "{} of {} dashboard expressions return no data:\n{}",
        empty.len(),
        exprs.len(),
        empty.join("\n")
    );
    eprintln!(
        "dashboard: {} expressions, every one returns data",
        exprs.len()
    );

    // Restart it: the alert resolves.
    sim.restart();
    let resolved = wait_until(Duration::from_secs(60), || {
        hook.first("AntiswayPlcDisconnected", "resolved", "sim-1")
            .is_some()
    });
    assert!(
        resolved.is_some(),
        "AntiswayPlcDisconnected never resolved\n{}",
        logs()
    );
    drop(daemon);
    let _ = std::fs::remove_dir_all(&dir);
}
