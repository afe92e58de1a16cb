//! The deploy files only reference metrics the daemon really exports: every `antisway_*` name in
//! the Grafana dashboard, the alert rules and docs/operations.md must be a family (or a
//! histogram's `_bucket`/`_sum`/`_count` series) of the daemon's metrics as it builds them.

use std::collections::BTreeSet;
use std::time::Duration;

use antisway::daemon::publish::daemon_metrics;

/// The simulator's own exposition (`antisway sim --metrics`), from a bound simulator.
fn sim_exposition() -> String {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let settings = antisway::settings::SimSettings {
            bind: "127.0.0.1:0".into(),
            ..Default::default()
        };
        let server = antisway::sim::SimServer::from_settings(&settings)
            .await
            .unwrap();
        antisway::sim::metrics::SimMetrics::new(server.handle())
            .unwrap()
            .encode()
    })
}

fn exported_series() -> BTreeSet<String> {
    let m = daemon_metrics(Duration::from_millis(10)).unwrap();
    // The daemon registers the recorder's and the model check's series beside these.
    antisway::telemetry::commissioning::CommissioningMetrics::register(m.registry()).unwrap();
    let mut names = BTreeSet::new();
    for line in (m.encode() + &sim_exposition()).lines() {
        if let Some(rest) = line.strip_prefix("# TYPE ") {
            let mut it = rest.split(' ');
            let name = it.next().unwrap().to_owned();
            names.insert(name.clone());
            if it.next() == Some("histogram") {
                for suffix in ["_bucket", "_sum", "_count"] {
                    names.insert(format!("{name}{suffix}"));
                }
            }
        }
    }
    names
}

/// Every `antisway_[a-z0-9_]+` token in `text`.
fn referenced(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    while let Some(pos) = text[i..].find("antisway_") {
        let start = i + pos;
        let preceded_by_ident =
            start > 0 && (bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_');
        let mut end = start + "antisway_".len();
        while end < bytes.len()
            && (bytes[end].is_ascii_lowercase()
                || bytes[end].is_ascii_digit()
                || bytes[end] == b'_')
        {
            end += 1;
        }
        let name = text[start..end].trim_end_matches('_');
        // `antisway_` alone is the prefix being talked about, not a metric.
        if !preceded_by_ident && name != "antisway" {
            out.insert(name.to_owned());
        }
        i = end;
    }
    out
}

fn check(file: &str, allow: &[&str]) {
    let path = format!("{}/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let exported = exported_series();
    let refs = referenced(&text);
    assert!(!refs.is_empty(), "{file} references no antisway_ metric");
    let unknown: Vec<_> = refs
        .iter()
        .filter(|r| !exported.contains(*r) && !allow.contains(&r.as_str()))
        .collect();
    assert!(
        unknown.is_empty(),
        "{file} references metrics the daemon does not export: {unknown:?}\nexported: {exported:?}"
    );
}

#[test]
fn dashboard_uses_exported_metrics() {
    check("deploy/compose/grafana/dashboards/antisway.json", &[]);
}

#[test]
fn alerts_use_exported_metrics() {
    check("deploy/compose/prometheus/alerts.yml", &[]);
}

#[test]
fn operations_doc_names_exported_metrics() {
    check("docs/operations.md", &[]);
}

#[test]
fn operations_doc_lists_every_exported_family() {
    let path = format!("{}/docs/operations.md", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).unwrap();
    let m = daemon_metrics(Duration::from_millis(10)).unwrap();
    // The recorder's and the model check's families are the daemon's too.
    antisway::telemetry::commissioning::CommissioningMetrics::register(m.registry()).unwrap();
    // The reference table's rows: "| `name` | type | ...".
    let rows: BTreeSet<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .collect();
    let mut exported = BTreeSet::new();
    for line in m.encode().lines() {
        if let Some(rest) = line.strip_prefix("# TYPE ") {
            let name = rest.split(' ').next().unwrap();
            exported.insert(name.to_string());
            assert!(
                rows.contains(name),
                "docs/operations.md's metrics reference has no row for {name}"
            );
        }
    }
    // And no row for a family the daemon does not export (`process_*` included: the
    // daemon exports those itself).
    for row in rows
        .iter()
        .filter(|r| r.starts_with("antisway_") || r.starts_with("process_"))
    {
        assert!(
            exported.contains(*row) || row.starts_with("antisway_sim_"),
            "docs/operations.md documents {row}, which the daemon does not export"
        );
    }
    let mut seen = BTreeSet::new();
    for l in text.lines().filter_map(|l| l.strip_prefix("| `antisway_")) {
        let name = l.split('`').next().unwrap();
        assert!(
            seen.insert(name.to_string()),
            "antisway_{name} has two rows"
        );
    }
}

#[test]
fn the_scanner_finds_names() {
    let r = referenced(
        "rate(antisway_cycles_total[1m]) / x_antisway_no {antisway_mode{mode=\"a\"}} the `antisway_` prefix",
    );
    assert_eq!(
        r.into_iter().collect::<Vec<_>>(),
        ["antisway_cycles_total", "antisway_mode"]
    );
}

fn dashboard() -> serde_json::Value {
    let path = format!(
        "{}/deploy/compose/grafana/dashboards/antisway.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn panel<'a>(d: &'a serde_json::Value, title: &str) -> &'a serde_json::Value {
    d["panels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["title"] == title)
        .unwrap_or_else(|| panic!("no panel {title:?}"))
}

fn exprs(d: &serde_json::Value) -> Vec<String> {
    d["panels"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| p["targets"].as_array().unwrap().iter())
        .map(|t| t["expr"].as_str().unwrap().to_owned())
        .collect()
}

/// The Mode tile reads at a glance: OFF grey, SHADOW blue, ACTIVE green, FAULT red (it
/// showed FAULT on green before), and its query gives 0/1/2/3 for the four modes.
#[test]
fn dashboard_mode_tile_maps_each_mode_to_its_colour() {
    let d = dashboard();
    let p = panel(&d, "Mode");
    let m = &p["fieldConfig"]["defaults"]["mappings"][0]["options"];
    for (v, text, colour) in [
        ("0", "OFF", "gray"),
        ("1", "SHADOW", "blue"),
        ("2", "ACTIVE", "green"),
        ("3", "FAULT", "red"),
    ] {
        assert_eq!(m[v]["text"], text, "{p}");
        assert_eq!(m[v]["color"], colour, "{p}");
    }
    assert_eq!(p["options"]["colorMode"], "background");
    assert_eq!(p["options"]["textMode"], "value");
}

#[test]
#[cfg_attr(
    missing_promtool,
    ignore = "promtool is not installed (.ci/run installs it)"
)]
fn dashboard_mode_query_gives_the_mapped_value_in_prometheus() {
    if !crate::common::tool_available("promtool") {
        return;
    }
    let d = dashboard();
    let expr = panel(&d, "Mode")["targets"][0]["expr"]
        .as_str()
        .unwrap()
        .replace("$crane", ".*")
        .replace("$job", "antisway");
    let dir = std::env::temp_dir().join(format!("antisway-dash-mode-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("rules.yml"),
        format!(
            "groups:\n  - name: d\n    rules:\n      - record: dashboard:mode\n        expr: {}\n",
            serde_json::to_string(&expr).unwrap()
        ),
    )
    .unwrap();
    // One crane per mode, each a state set with exactly one 1.
    let mut series = String::new();
    let mut expected = String::new();
    for (i, mode) in ["off", "shadow", "active", "fault"].iter().enumerate() {
        for other in ["off", "shadow", "active", "fault"] {
            let v = if other == *mode { 1 } else { 0 };
            series.push_str(&format!(
                "      - series: 'antisway_mode{{job=\"antisway\",crane=\"c{i}\",mode=\"{other}\"}}'\n        values: '{v}x5'\n"
            ));
        }
        expected.push_str(&format!(
            "          - labels: 'dashboard:mode{{crane=\"c{i}\"}}'\n            value: {i}\n"
        ));
    }
    std::fs::write(
        dir.join("test.yml"),
        format!(
            "rule_files: [rules.yml]\nevaluation_interval: 5s\ntests:\n  - interval: 5s\n    input_series:\n{series}    promql_expr_test:\n      - expr: dashboard:mode\n        eval_time: 10s\n        exp_samples:\n{expected}"
        ),
    )
    .unwrap();
    let out = std::process::Command::new("promtool")
        .args(["test", "rules", "test.yml"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn dashboard_units_crane_variable_and_operator_panels() {
    let d = dashboard();
    let text = d.to_string();
    assert!(
        !text.contains("\"unit\":\"rad\""),
        "Grafana's unit is radian"
    );
    assert_eq!(
        panel(&d, "Sway angle")["fieldConfig"]["defaults"]["unit"],
        "radian"
    );
    assert_eq!(
        panel(&d, "Payload offset (L_e x sway angle)")["fieldConfig"]["defaults"]["unit"],
        "lengthmm"
    );
    let vars = d["templating"]["list"].as_array().unwrap();
    assert!(vars.iter().any(|v| v["name"] == "crane"), "{vars:?}");
    let all = exprs(&d);
    for e in &all {
        assert!(
            e.contains("crane=~\"$crane\""),
            "{e} ignores the crane variable"
        );
        assert!(
            e.contains("job=~\"$job\"") || e.contains("job=~\"${job}-sim\""),
            "{e} ignores the job variable (a site's job need not be called antisway)"
        );
        assert!(!e.contains("job=\""), "{e} hard-codes a job");
    }
    for needed in [
        "antisway_payload_offset_meters",
        "antisway_trolley_position_meters",
        "antisway_trolley_velocity_meters_per_second",
        "antisway_status_bit",
        "antisway_build_info",
        "process_start_time_seconds",
        "up{job=~\"$job\"",
        "antisway_sway_period_measured_seconds",
        "antisway_sway_period_model_seconds",
        "antisway_model_period_error_ratio",
        "antisway_recorder_writable",
        "antisway_recorder_write_errors_total",
        "antisway_coasting_cycles_total",
        "antisway_command_limited_total",
        "authority_exceeded",
        "antisway_inconsistent_inputs_total",
    ] {
        assert!(
            all.iter().any(|e| e.contains(needed)),
            "no panel shows {needed}"
        );
    }
    let bits = panel(&d, "Status bits")["targets"][0]["expr"]
        .as_str()
        .unwrap()
        .to_owned();
    for b in [
        "command_limited",
        "sensorless",
        "sway_sensor_rejected",
        "coasting",
        "inconsistent",
    ] {
        assert!(bits.contains(b), "{bits}");
    }
    // One line per crane and bit: "All" cranes must not merge into one.
    assert!(bits.starts_with("max by (crane, bit) "), "{bits}");
}

/// The dashboard imports into any Grafana: no datasource uid of the demo stack, every
/// panel, query and variable on the `datasource` variable, an `__inputs` entry for the
/// import dialog, and `job` and `crane` variables.
#[test]
fn dashboard_has_no_hard_coded_datasource() {
    let d = dashboard();
    let text = std::fs::read_to_string(format!(
        "{}/deploy/compose/grafana/dashboards/antisway.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let provisioned = std::fs::read_to_string(format!(
        "{}/deploy/compose/grafana/provisioning/datasources/prometheus.yml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let uid = provisioned
        .lines()
        .find_map(|l| l.trim().strip_prefix("uid: "))
        .unwrap();
    assert!(
        !text.contains(uid),
        "the dashboard names the demo's datasource uid {uid}"
    );
    fn walk(v: &serde_json::Value, out: &mut Vec<serde_json::Value>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    if k == "datasource" {
                        out.push(x.clone());
                    }
                    walk(x, out);
                }
            }
            serde_json::Value::Array(a) => a.iter().for_each(|x| walk(x, out)),
            _ => {}
        }
    }
    let mut sources = Vec::new();
    walk(&d["panels"], &mut sources);
    walk(&d["templating"], &mut sources);
    assert!(sources.len() > 40, "{}", sources.len());
    for s in &sources {
        assert_eq!(s["uid"], "${datasource}", "{s}");
    }
    let vars = d["templating"]["list"].as_array().unwrap();
    let names: Vec<&str> = vars.iter().filter_map(|v| v["name"].as_str()).collect();
    assert_eq!(names, ["datasource", "job", "crane"]);
    assert_eq!(vars[0]["type"], "datasource");
    assert_eq!(vars[0]["query"], "prometheus");
    let inputs = d["__inputs"].as_array().unwrap();
    assert!(
        inputs
            .iter()
            .any(|i| i["type"] == "datasource" && i["pluginId"] == "prometheus"),
        "{inputs:?}"
    );
}

/// `promtool test rules` covers every alert of alerts.yml both firing and not firing.
#[test]
fn every_alert_is_tested_firing_and_not_firing() {
    let dir = format!("{}/deploy/compose/prometheus", env!("CARGO_MANIFEST_DIR"));
    let rules = std::fs::read_to_string(format!("{dir}/alerts.yml")).unwrap();
    let tests = std::fs::read_to_string(format!("{dir}/alerts_test.yml")).unwrap();
    let alerts: Vec<&str> = rules
        .lines()
        .filter_map(|l| l.trim().strip_prefix("- alert: "))
        .collect();
    assert!(alerts.len() >= 10, "{alerts:?}");
    let lines: Vec<&str> = tests.lines().map(str::trim).collect();
    let mut fires = BTreeSet::new();
    let mut quiet = BTreeSet::new();
    for (i, l) in lines.iter().enumerate() {
        if let Some(name) = l.strip_prefix("alertname: ") {
            match lines.get(i + 1) {
                Some(&"exp_alerts: []") => quiet.insert(name),
                Some(&"exp_alerts:") => fires.insert(name),
                other => panic!("alertname {name} not followed by exp_alerts: {other:?}"),
            };
        }
    }
    for a in alerts {
        assert!(fires.contains(a), "{a}: no promtool case where it fires");
        assert!(
            quiet.contains(a),
            "{a}: no promtool case where it stays quiet"
        );
    }
}
