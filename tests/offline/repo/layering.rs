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

// ---------------------------------------------------------------------------------------
// Import rules: every `crate::` path a layer's code names (in `use` items, grouped and
// nested ones included, and inline), resolved to the layer it points into, against the
// "may import" column of docs/architecture.md.
// ---------------------------------------------------------------------------------------

/// The code of a source file without its comments (line, block and doc comments) and
/// without the contents of string and char literals, so that neither can name a path.
fn code_only(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if c == '"' {
            // a string (raw strings of this crate hold no quotes that matter here)
            out.push('"');
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    i += 1;
                }
                i += 1;
            }
            out.push('"');
            i += 1;
        } else if c == '\'' && b.get(i + 2) == Some(&'\'') {
            out.push_str("' '");
            i += 3;
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// Expands one `use` tree (`a::{b, c::{d, e}}`, `a::b as c`, `a::*`) into its full paths.
fn expand_tree(prefix: &str, tree: &str, out: &mut Vec<String>) {
    let tree = tree.trim();
    if tree.is_empty() {
        return;
    }
    if let Some(open) = tree.find('{') {
        let head = tree[..open].trim().trim_end_matches("::");
        let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
        let base = join(prefix, head);
        let mut depth = 0;
        let mut start = 0;
        for (k, ch) in inner.char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand_tree(&base, &inner[start..k], out);
                    start = k + 1;
                }
                _ => {}
            }
        }
        expand_tree(&base, &inner[start..], out);
    } else {
        let path = tree.split(" as ").next().unwrap_or(tree).trim();
        out.push(join(prefix, path));
    }
}

fn join(prefix: &str, tail: &str) -> String {
    match (prefix.is_empty(), tail.is_empty()) {
        (true, _) => tail.to_string(),
        (_, true) => prefix.to_string(),
        _ => format!("{prefix}::{tail}"),
    }
}

/// The byte offsets where `keyword` (say `"use "`) starts a word in `code`.
fn keyword_starts<'a>(code: &'a str, keyword: &'a str) -> impl Iterator<Item = usize> + 'a {
    code.match_indices(keyword)
        .map(|(at, _)| at)
        .filter(move |&at| {
            !code[..at]
                .chars()
                .last()
                .is_some_and(|c| c.is_alphanumeric() || c == '_')
        })
}

/// The byte ranges of the inline `mod name { ... }` blocks of `code` (unit tests), with
/// their names: a `super::` inside one is the file's own module.
fn inline_mods(code: &str) -> Vec<(usize, usize, String)> {
    let mut mods = Vec::new();
    for start in keyword_starts(code, "mod ") {
        let rest = &code[start + 4..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let after = rest[name.len()..].trim_start();
        if name.is_empty() || !after.starts_with('{') {
            continue;
        }
        let open = start + 4 + rest.find('{').unwrap_or(0);
        let mut depth = 0;
        let mut close = code.len();
        for (k, ch) in code[open..].char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        close = open + k;
                        break;
                    }
                }
                _ => {}
            }
        }
        mods.push((open, close, name));
    }
    mods
}

/// Every path a file's code names from the crate root: `use` items (expanded, `super::`
/// resolved against the file's module `module`, inline modules included) and inline
/// `crate::a::b` paths.
fn crate_paths(code: &str, module: &[String]) -> Vec<String> {
    let mods = inline_mods(code);
    let mut paths = Vec::new();
    for start in keyword_starts(code, "use ") {
        let rest = &code[start + 4..];
        let end = rest.find(';').unwrap_or(rest.len());
        let mut here = module.to_vec();
        here.extend(
            mods.iter()
                .filter(|(a, b, _)| *a < start && start < *b)
                .map(|(_, _, n)| n.clone()),
        );
        let mut trees = Vec::new();
        expand_tree("", &rest[..end], &mut trees);
        for t in trees {
            if let Some(p) = resolve(&t, &here) {
                paths.push(p);
            }
        }
    }
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        let tail = &rest[at + 7..];
        let path: String = tail
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
            .collect();
        paths.push(path.trim_end_matches(':').to_string());
        rest = tail;
    }
    paths
}

/// `crate::a::b` -> `a::b`; `super::x` / `self::x` against `module`; other roots (std,
/// external crates) -> None.
fn resolve(path: &str, module: &[String]) -> Option<String> {
    let mut parts: Vec<&str> = path.split("::").map(str::trim).collect();
    let mut base: Vec<String> = match parts.first().copied() {
        Some("crate") | Some("antisway") => {
            parts.remove(0);
            Vec::new()
        }
        Some("super") | Some("self") => module.to_vec(),
        _ => return None,
    };
    while let Some(first) = parts.first().copied() {
        match first {
            "super" => {
                base.pop();
                parts.remove(0);
            }
            "self" => {
                parts.remove(0);
            }
            _ => break,
        }
    }
    base.extend(parts.iter().map(|s| s.to_string()));
    Some(base.join("::"))
}

/// The layers of docs/architecture.md, longest prefix first, by module path.
const LAYERS: [(&str, &str); 14] = [
    ("sim::plant", "sim/plant"),
    ("sim::plc", "sim/plc"),
    ("sim::offline", "sim/offline"),
    ("sim", "sim"),
    ("model", "model"),
    ("control", "control"),
    ("plc", "plc"),
    ("recorder", "recorder"),
    ("calibrate", "calibrate"),
    ("daemon", "daemon"),
    ("telemetry", "telemetry"),
    ("settings", "settings"),
    ("study", "study"),
    ("plot", "plot"),
];

/// What the simulator's root re-exports (`pub use plant::{...}` in src/sim/mod.rs): a
/// path through the root is a path into the part that holds it.
fn sim_reexports() -> Vec<(String, String)> {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/sim/mod.rs"))
            .unwrap();
    let code = code_only(&text);
    let mut map = Vec::new();
    for stmt in code.split(';') {
        let Some(tree) = stmt.trim().strip_prefix("pub use ") else {
            continue;
        };
        let mut paths = Vec::new();
        expand_tree("", tree, &mut paths);
        for p in paths {
            if let Some(last) = p.rsplit("::").next() {
                map.push((format!("sim::{last}"), format!("sim::{p}")));
            }
        }
    }
    map
}

/// `path` with a re-export of the simulator's root replaced by where it is defined.
fn through_reexports(path: &str, map: &[(String, String)]) -> String {
    for (short, full) in map {
        if path == short {
            return full.clone();
        }
        if let Some(tail) = path.strip_prefix(&format!("{short}::")) {
            return format!("{full}::{tail}");
        }
    }
    path.to_string()
}

/// The layer a module path lies in.
fn layer_of(path: &str) -> Option<&'static str> {
    LAYERS
        .iter()
        .find(|(prefix, _)| path == *prefix || path.starts_with(&format!("{prefix}::")))
        .map(|(_, layer)| *layer)
}

/// What each checked layer may import besides itself (docs/architecture.md, "may import").
/// `sim` is the simulator's root, which re-exports its parts.
const ALLOWED: [(&str, &[&str]); 11] = [
    ("model", &[]),
    ("control", &["model"]),
    ("plc", &[]),
    ("sim/plant", &["model", "control"]),
    (
        "sim/plc",
        &["plc", "sim/plant", "model", "control", "settings"],
    ),
    (
        "sim/offline",
        &[
            "control",
            "sim/plant",
            "sim/plc",
            "sim",
            "daemon",
            "model",
            "plc",
            "settings",
            "telemetry",
        ],
    ),
    ("recorder", &["control"]),
    (
        "calibrate",
        &["model", "recorder", "control", "plc", "daemon", "settings"],
    ),
    (
        "daemon",
        &[
            "control",
            "plc",
            "telemetry",
            "settings",
            "model",
            "calibrate",
            "recorder",
        ],
    ),
    ("telemetry", &["control", "plc", "model"]),
    ("settings", &["model", "control", "plc", "telemetry"]),
];

/// Arrows only a layer's unit-test file (`tests.rs`) may draw: the planner's tests drive
/// the simulated crane's drive model.
const TEST_ALLOWED: [(&str, &str); 1] = [("control", "sim/plant")];

/// The module path of a source file below src/ (`src/sim/plc/server.rs` -> sim::plc::server).
fn module_of(file: &Path) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let rel = file.strip_prefix(&root).unwrap_or(file);
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// Every import of `layer`'s files that its row does not allow: "file: path -> layer".
fn forbidden_imports(layer: &str, allowed: &[&str], files: &[(PathBuf, String)]) -> Vec<String> {
    let map = sim_reexports();
    let mut bad = Vec::new();
    for (file, text) in files {
        let module = module_of(file);
        if layer_of(&module.join("::")) != Some(layer) {
            continue;
        }
        let test_file = file.file_name().is_some_and(|n| n == "tests.rs");
        for path in crate_paths(&code_only(text), &module) {
            let path = through_reexports(&path, &map);
            let Some(target) = layer_of(&path) else {
                continue;
            };
            if test_file && TEST_ALLOWED.contains(&(layer, target)) {
                continue;
            }
            if target != layer && !allowed.contains(&target) {
                bad.push(format!("{}: {path} -> {target}", file.display()));
            }
        }
    }
    bad
}

fn all_sources() -> Vec<(PathBuf, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&root, &mut files);
    files
        .into_iter()
        .map(|f| {
            let t = std::fs::read_to_string(&f).unwrap();
            (f, t)
        })
        .collect()
}

#[test]
fn every_layer_imports_only_what_docs_architecture_allows() {
    let files = all_sources();
    let mut bad = Vec::new();
    for (layer, allowed) in ALLOWED {
        bad.extend(forbidden_imports(layer, allowed, &files));
    }
    assert!(
        bad.is_empty(),
        "imports the layer table does not allow:\n{}",
        bad.join("\n")
    );
}

/// The checker of the checker: a grouped, nested, multi-line import of a forbidden layer
/// is found, as are a `super::` path out of the layer and an inline `crate::` path; a
/// comment or a string naming the layer is not.
#[test]
fn the_import_check_sees_grouped_nested_and_inline_paths() {
    let fake = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/plc/fake.rs");
    let text =
        "use crate::{\n    model::CraneParams,\n    daemon::{core::CycleCore, validate},\n};\n\
                use super::super::control::Mode as M;\n\
                fn f() { let _ = crate::settings::Settings::default(); }\n\
                // use crate::sim::Plant;\n\
                const S: &str = \"crate::telemetry::Metrics\";\n";
    let bad = forbidden_imports("plc", &[], &[(fake, text.to_string())]);
    let targets: Vec<&str> = bad.iter().filter_map(|b| b.rsplit(" -> ").next()).collect();
    assert_eq!(
        targets,
        ["model", "daemon", "daemon", "control", "settings"],
        "{bad:?}"
    );
}

/// Only the settings tree is called `settings` where the tree can be imported: a section's
/// record in such a layer is named for what it holds (`sim/plc/sim_config.rs`), so that
/// `settings::` there always means the tree. The controller's records (`control/settings.rs`,
/// `control/path/settings.rs`, the planner's private `settings.rs`) keep the name: `control`
/// cannot import the tree, and outside it they are named by their types
/// (`control::ControllerSettings`, `control::path::PathSettings`), never by those modules'
/// paths, which this also checks.
#[test]
fn settings_means_the_tree_wherever_the_tree_is_seen() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let files = all_sources();
    let sees_tree = |layer: &str| {
        ALLOWED
            .iter()
            .any(|(l, allowed)| *l == layer && allowed.contains(&"settings"))
    };
    let mut bad = Vec::new();
    for (file, text) in &files {
        let module = module_of(file);
        let layer = layer_of(&module.join("::")).unwrap_or("cli");
        let rel = file.strip_prefix(&root).unwrap_or(file);
        if layer != "settings" && module.iter().any(|m| m == "settings") && sees_tree(layer) {
            bad.push(format!("{}: a `settings` module in {layer}", rel.display()));
        }
        if layer != "control" {
            for path in crate_paths(&code_only(text), &module) {
                if path.starts_with("control::settings")
                    || path.starts_with("control::path::settings")
                {
                    bad.push(format!("{}: {path}", rel.display()));
                }
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
