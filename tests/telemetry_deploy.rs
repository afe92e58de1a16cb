//! The deploy files only reference metrics the daemon really exports: every `antisway_*` name in
//! the Grafana dashboard, the alert rules and docs/operations.md must be a family (or a
//! histogram's `_bucket`/`_sum`/`_count` series) of the daemon's metrics as it builds them.

use std::collections::BTreeSet;
use std::time::Duration;

use antisway::daemon::publish::daemon_metrics;

fn exported_series() -> BTreeSet<String> {
    let m = daemon_metrics(Duration::from_millis(10)).unwrap();
    let mut names = BTreeSet::new();
    for line in m.encode().lines() {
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
    for line in m.encode().lines() {
        if let Some(rest) = line.strip_prefix("# TYPE ") {
            let name = rest.split(' ').next().unwrap();
            assert!(
                text.contains(&format!("`{name}`")),
                "docs/operations.md does not document {name}"
            );
        }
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
