//! The layering of docs/architecture.md, checked on the source text: the pure layers
//! (`model`, `control`, `sim/plant`) use no runtime, no sockets and no clocks, and `plc`
//! knows nothing above it (no controller, no daemon, no simulator, no settings tree).
//! A line that only talks about a word (a comment) does not count.

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    for entry in entries {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Every code line of the `.rs` files below `src/<rel>` that contains one of `words`.
fn offending(rel: &str, words: &[&str]) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(rel);
    let mut files = Vec::new();
    sources(&root, &mut files);
    assert!(!files.is_empty(), "no sources below {}", root.display());
    let mut hits = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for w in words {
                if code.contains(w) {
                    hits.push(format!("{}:{}: {w}: {}", f.display(), n + 1, line.trim()));
                }
            }
        }
    }
    hits
}

/// Runtime, network and clock words a pure layer must not use.
const IMPURE: [&str; 9] = [
    "tokio",
    "std::net",
    "socket2",
    "Instant",
    "SystemTime",
    "thread::sleep",
    "std::time",
    "axum",
    "tokio_modbus",
];

#[test]
fn model_control_and_the_plant_are_pure() {
    for layer in ["model", "control", "sim/plant", "calibrate", "recorder"] {
        let hits = offending(layer, &IMPURE);
        assert!(
            hits.is_empty(),
            "{layer} must stay pure:\n{}",
            hits.join("\n")
        );
    }
}

#[test]
fn plc_knows_nothing_above_it() {
    let hits = offending(
        "plc",
        &[
            "crate::control",
            "crate::daemon",
            "crate::sim",
            "crate::settings",
            "crate::telemetry",
        ],
    );
    assert!(
        hits.is_empty(),
        "plc imports an upper layer:\n{}",
        hits.join("\n")
    );
}

/// The checker itself finds what it looks for (the session, which is allowed to, uses
/// tokio), so an empty result above means something.
#[test]
fn the_check_sees_real_imports() {
    let hits = offending("plc", &["tokio"]);
    assert!(hits.iter().any(|h| h.contains("session.rs")), "{hits:?}");
}
