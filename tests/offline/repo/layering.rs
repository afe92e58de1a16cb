//! The layering of docs/architecture.md, checked on the source text: the pure layers
//! (`model`, `control`, `sim/plant`, `calibrate`, `recorder`) use no runtime, no sockets
//! and no clocks, `plc` knows nothing above it, and every layer imports only what its row
//! of the layer table lists, the table read from the document itself. A line that only
//! talks about a word (a comment, a string) does not count.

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
        } else if let Some(end) = raw_string_end(&b, i) {
            // r"..", r#".."#, br#".."#: ends at the quote followed by as many hashes
            out.push_str("\"\"");
            i = end;
        } else if c == '"' {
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
        } else if c == '\'' && b.get(i + 1) == Some(&'\\') {
            // an escaped char literal ('\'', '\"', '\n', '\u{..}'): up to its closing quote
            let close = (i + 3..b.len()).find(|&k| b[k] == '\'').unwrap_or(b.len());
            out.push_str("' '");
            i = close + 1;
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

/// Where the raw string literal starting at `i` (`r"`, `r#"`, `br#"`, ...) ends (the index
/// after its closing quote and hashes), or None if none starts there.
fn raw_string_end(b: &[char], i: usize) -> Option<usize> {
    let ident = |k: usize| b.get(k).is_some_and(|c| c.is_alphanumeric() || *c == '_');
    let starts = b.get(i) == Some(&'r')
        && (i == 0 || !ident(i - 1) || (b[i - 1] == 'b' && (i == 1 || !ident(i - 2))));
    if !starts {
        return None;
    }
    let hashes = b[i + 1..].iter().take_while(|c| **c == '#').count();
    if b.get(i + 1 + hashes) != Some(&'"') {
        return None;
    }
    let mut k = i + 2 + hashes;
    while k < b.len() {
        if b[k] == '"' && (1..=hashes).all(|h| b.get(k + h) == Some(&'#')) {
            return Some(k + 1 + hashes);
        }
        k += 1;
    }
    Some(b.len())
}

/// Expands one `use` tree (`a::{b, c::{d, e}}`, `a::{self, b}`, `a::b as c`, `a::*`) into
/// its full paths.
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
        // `a::{self, b}`: the `self` is `a` itself
        out.push(if path == "self" && !prefix.is_empty() {
            prefix.to_string()
        } else {
            join(prefix, path)
        });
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
        let Some((name, after)) = mod_declared_at(code, start) else {
            continue;
        };
        if !after.starts_with('{') {
            continue;
        }
        let open = start + 4 + code[start + 4..].find('{').unwrap_or(0);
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

/// The modules `code` declares (`mod name;` and inline `mod name { .. }`): a `use name::..`
/// there is a path into that child.
fn child_mods(code: &str) -> Vec<String> {
    keyword_starts(code, "mod ")
        .filter_map(|start| {
            let (name, after) = mod_declared_at(code, start)?;
            (after.starts_with(';') || after.starts_with('{')).then_some(name)
        })
        .collect()
}

/// The module name after the `mod ` keyword at `start`, and the code after it (leading
/// blanks trimmed); `None` if no name follows.
fn mod_declared_at(code: &str, start: usize) -> Option<(String, &str)> {
    let rest = &code[start + 4..];
    let name: String = rest
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    let after = rest[name.len()..].trim_start();
    (!name.is_empty()).then_some((name, after))
}

/// Every path a file's code names from the crate root: `use` items (expanded, `super::`
/// and paths into the file's own child modules resolved against the file's module
/// `module`, inline modules included), and inline `crate::a::b` and `super::a::b` paths
/// outside `use` items.
fn crate_paths(code: &str, module: &[String]) -> Vec<String> {
    let mods = inline_mods(code);
    let children = child_mods(code);
    let mut paths = Vec::new();
    let mut use_items = Vec::new();
    for start in keyword_starts(code, "use ") {
        let rest = &code[start + 4..];
        let end = rest.find(';').unwrap_or(rest.len());
        use_items.push((start, start + 4 + end));
        let mut here = module.to_vec();
        here.extend(
            mods.iter()
                .filter(|(a, b, _)| *a < start && start < *b)
                .map(|(_, _, n)| n.clone()),
        );
        let mut trees = Vec::new();
        expand_tree("", &rest[..end], &mut trees);
        for t in trees {
            let child = t
                .split("::")
                .next()
                .is_some_and(|first| children.iter().any(|c| c == first.trim()));
            if child {
                paths.push(format!("{}::{}", here.join("::"), t.trim()));
            } else if let Some(p) = resolve(&t, &here) {
                paths.push(p);
            }
        }
    }
    let in_use = |at: usize| use_items.iter().any(|(a, b)| *a <= at && at < *b);
    for root in ["crate::", "super::"] {
        for (at, _) in code.match_indices(root) {
            let before = code[..at].chars().last();
            if in_use(at) || before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            let path: String = code[at..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let mut here = module.to_vec();
            here.extend(
                mods.iter()
                    .filter(|(a, b, _)| *a < at && at < *b)
                    .map(|(_, _, n)| n.clone()),
            );
            if let Some(p) = resolve(path.trim_end_matches(':'), &here) {
                paths.push(p);
            }
        }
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

/// The layers of docs/architecture.md, longest prefix first, by module path (the binary's
/// `main.rs` and `cli/` are the `cli` layer).
const LAYERS: [(&str, &str); 16] = [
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
    ("cli", "cli"),
    ("main", "cli"),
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

/// Every layer but the binary's, for the `cli` row ("everything").
const EVERYTHING: &[&str] = &[
    "model",
    "control",
    "plc",
    "sim/plant",
    "sim/plc",
    "sim",
    "sim/offline",
    "recorder",
    "calibrate",
    "daemon",
    "telemetry",
    "settings",
    "study",
    "plot",
];

/// What each layer may import besides itself: the "may import" column of
/// docs/architecture.md, row by row (`every_row_of_the_layer_table_is_checked_as_written`
/// holds the two together). `sim` is the simulator's root, which re-exports its parts.
const ALLOWED: [(&str, &[&str]); 15] = [
    ("model", &[]),
    ("control", &["model"]),
    ("plc", &[]),
    ("sim/plant", &["model", "control"]),
    (
        "sim/plc",
        &["plc", "sim/plant", "model", "control", "settings"],
    ),
    ("sim", &["sim/plant", "sim/plc", "sim/offline"]),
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
        &["model", "recorder", "control", "plc", "settings"],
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
    ("study", &["model"]),
    ("plot", &[]),
    ("cli", EVERYTHING),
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

/// The same on the settings row, the one whose upward arrows were cut: a grouped import
/// of the simulator through its root's re-exports, a nested one, an inline `super::` path
/// into the daemon and a path into a child module that is itself fine; a raw string with
/// a lone quote and escaped char literals (`'\\''`, `'\\"'`) neither hide the imports
/// after them nor count as code.
#[test]
fn the_import_check_sees_a_grouped_import_up_from_the_settings() {
    let fake = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/settings/fake.rs");
    let text = r##"
const KEY: &str = r#"scenario_file = "x.toml"#;
const Q: char = '\'';
const D: char = '\"';
mod part;
use part::Record;
use crate::{
    control::ControllerSettings,
    sim::{
        SimConfig,
        plc::sim_config::{self, check_scenario_file},
    },
};
fn f() -> usize {
    let _ = "use crate::daemon::core::CycleCore;";
    super::super::daemon::trust_window::ShareWindow::new(4).len()
}
"##;
    let bad = forbidden_imports("settings", &["control"], &[(fake, text.to_string())]);
    let found: Vec<&str> = bad.iter().filter_map(|b| b.split(": ").nth(1)).collect();
    assert_eq!(
        found,
        [
            "sim::plc::sim_config::SimConfig -> sim/plc",
            "sim::plc::sim_config -> sim/plc",
            "sim::plc::sim_config::check_scenario_file -> sim/plc",
            "daemon::trust_window::ShareWindow::new -> daemon",
        ],
        "{bad:?}"
    );
}

/// The layer table of docs/architecture.md: each row's layer (the first name in code
/// quotes of its first cell) and the layers its "may import" cell names in code quotes
/// (`everything`: every layer; `nothing of ours`: none).
fn doc_table() -> Vec<(String, Vec<String>)> {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/architecture.md"))
            .unwrap();
    let known: Vec<&str> = EVERYTHING.iter().copied().chain(["cli"]).collect();
    let quoted = |cell: &str| -> Vec<String> {
        cell.split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .collect()
    };
    let mut rows = Vec::new();
    let table = text
        .lines()
        .skip_while(|l| !l.starts_with("| layer | holds | may import |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'));
    for line in table {
        let cells: Vec<&str> = line.trim().trim_matches('|').split(" | ").collect();
        assert_eq!(cells.len(), 3, "a row of three cells: {line}");
        let layer = quoted(cells[0]).into_iter().next().unwrap_or_default();
        let mut names: Vec<String> = if cells[2].trim() == "everything" {
            EVERYTHING.iter().map(|s| s.to_string()).collect()
        } else {
            quoted(cells[2])
                .into_iter()
                .filter(|n| known.contains(&n.as_str()) && *n != layer)
                .collect()
        };
        names.sort();
        names.dedup();
        rows.push((layer, names));
    }
    rows
}

/// Every row of the layer table is a rule of this check, with the same arrows (an arrow only
/// a unit-test file may draw counts as listed), and every rule is a row: the table and the
/// check cannot drift apart.
#[test]
fn every_row_of_the_layer_table_is_checked_as_written() {
    let rows = doc_table();
    assert!(rows.len() >= 10, "the layer table was not found: {rows:?}");
    let mut in_doc: Vec<&str> = rows.iter().map(|(l, _)| l.as_str()).collect();
    let mut in_check: Vec<&str> = ALLOWED.iter().map(|(l, _)| *l).collect();
    in_doc.sort();
    in_check.sort();
    assert_eq!(in_doc, in_check, "the table's rows and the check's rules");
    for (layer, names) in &rows {
        let (_, allowed) = ALLOWED.iter().find(|(l, _)| l == layer).unwrap();
        let mut expected: Vec<String> = allowed
            .iter()
            .map(|s| s.to_string())
            .chain(
                TEST_ALLOWED
                    .iter()
                    .filter(|(l, _)| l == layer)
                    .map(|(_, t)| t.to_string()),
            )
            .collect();
        expected.sort();
        expected.dedup();
        assert_eq!(names, &expected, "the {layer} row's \"may import\"");
    }
}

/// Every source file below src/ lies in a layer of the table, so none goes unchecked.
#[test]
fn every_source_file_is_in_a_row() {
    let unplaced: Vec<String> = all_sources()
        .iter()
        .map(|(f, _)| module_of(f))
        // the crate root only declares the layers
        .filter(|m| m != &["lib"])
        .filter(|m| {
            let layer = layer_of(&m.join("::"));
            !layer.is_some_and(|l| ALLOWED.iter().any(|(a, _)| *a == l))
        })
        .map(|m| m.join("::"))
        .collect();
    assert!(unplaced.is_empty(), "in no row: {unplaced:?}");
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
