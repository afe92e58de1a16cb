//! One place turns `cycle.period_ms` into seconds: `CycleSettings::wall_period_s` (what the
//! ticker waits), `wall_period` (as a `Duration`) and `crane_period_s` (the controller's
//! dt, x `time_scale`). A `period_ms / 1000` written anywhere else is a cycle period that
//! may be the wrong one of the two; this finds such lines in the code and its tests.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Whether `line` converts a cycle `period_ms` to seconds (or to a rate) by hand:
/// `period_ms / 1000`, `period_ms * 1e-3`, `1000.0 / x.period_ms`, ... A path setting's
/// `profile_period_ms` is not the cycle's.
fn converts_by_hand(line: &str) -> bool {
    let code = line.split("//").next().unwrap_or("");
    code.match_indices("period_ms").any(|(at, _)| {
        let before = &code[..at];
        if before.ends_with('_') {
            return false;
        }
        let after = code[at + "period_ms".len()..].trim_start();
        let divided = ["/ 1000", "/ 1_000", "/ 1e3", "* 1e-3", "* 0.001"]
            .iter()
            .any(|p| after.starts_with(p));
        let operand =
            before.trim_end_matches(|c: char| c.is_alphanumeric() || c == '_' || c == '.');
        let inverted = ["1000.0 / ", "1000. / ", "1e3 / ", "1_000.0 / "]
            .iter()
            .any(|p| operand.ends_with(p));
        divided || inverted
    })
}

#[test]
fn the_cycle_period_is_converted_only_by_its_accessors() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let accessors = root.join("src/settings/sections.rs");
    let mut files = Vec::new();
    for dir in ["src", "tests", "benches", "examples"] {
        rust_files(&root.join(dir), &mut files);
    }
    let this = root.join(file!().trim_start_matches("./"));
    let mut hits = Vec::new();
    for f in files.iter().filter(|f| **f != accessors && **f != this) {
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            if converts_by_hand(line) {
                hits.push(format!("{}:{}: {}", f.display(), n + 1, line.trim()));
            }
        }
    }
    assert!(
        hits.is_empty(),
        "use CycleSettings::wall_period_s / crane_period_s:\n{}",
        hits.join("\n")
    );
}

#[test]
fn the_check_sees_a_conversion_by_hand() {
    assert!(converts_by_hand("let dt = s.cycle.period_ms / 1000.0;"));
    assert!(converts_by_hand("let hz = 1000.0 / s.cycle.period_ms;"));
    assert!(converts_by_hand(
        "let dt = settings.cycle.period_ms * 1e-3 * k;"
    ));
    assert!(!converts_by_hand("let due = p.profile_period_ms / 1000.0;"));
    assert!(!converts_by_hand(
        "s.cycle.period_ms = (CRANE_CYCLE * 1000.0 / speed).clamp(2.0, 40.0);"
    ));
    assert!(!converts_by_hand("// period_ms / 1000 in a comment"));
}
