//! The documentation agrees with the repository and with the code:
//! - every relative link in README.md and docs/ resolves, to a file and, where one is given,
//!   to a heading of that file (GitHub's anchors);
//! - no file in src/, config/, docs/ or README.md names a `.md` file that is not in the
//!   repository;
//! - the README's register table is the default register map (`RegisterMap::default()`,
//!   which `config/default.toml` ships), and its status-word and control-word bits are the
//!   ones `src/plc/contract.rs` defines; docs/daemon.md's status table names each bit by its
//!   constant.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use antisway::plc::{ControlWord, Direction, RegisterKind, RegisterMap, StatusWord, ValueType};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// README.md and every docs/*.md.
fn markdown_files() -> Vec<PathBuf> {
    let mut files = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    assert!(docs.len() >= 10, "docs/ has {} files", docs.len());
    files.extend(docs);
    files
}

/// The text outside fenced code blocks and inline code spans, line by line (line numbers
/// kept), where a link is a link.
fn prose_lines(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut fenced = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced || line.starts_with("    ") {
            continue;
        }
        // Drop `code` spans.
        let mut kept = String::new();
        let mut in_code = false;
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
            } else if !in_code {
                kept.push(c);
            }
        }
        out.push((i + 1, kept));
    }
    out
}

/// The targets of `[text](target)` and `![alt](target)` on one line.
fn link_targets(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(i) = rest.find("](") {
        let after = &rest[i + 2..];
        match after.find(')') {
            Some(j) => {
                // `(target)` or `(target "title")`; anything else in brackets and parentheses
                // is prose or maths, e.g. `[x, v, a](t - t_i)`.
                let inner = after[..j].trim();
                let (target, title) = inner.split_once(' ').unwrap_or((inner, ""));
                if title.is_empty() || title.trim_start().starts_with('"') {
                    out.push(target.to_string());
                }
                rest = &after[j..];
            }
            None => break,
        }
    }
    out
}

/// GitHub's anchor of a heading: lower case, punctuation dropped (but `-` and `_`), each
/// space a `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == '_' || *c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// Every anchor of a Markdown file (a repeated heading gets `-1`, `-2`, ... as on GitHub).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = BTreeSet::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced || !line.starts_with('#') {
            continue;
        }
        let heading = line.trim_start_matches('#');
        if !heading.starts_with(' ') {
            continue;
        }
        let base = slug(&heading.replace('`', ""));
        let n = seen.entry(base.clone()).or_insert(0);
        out.insert(if *n == 0 {
            base.clone()
        } else {
            format!("{base}-{n}")
        });
        *n += 1;
    }
    out
}

#[test]
fn slugs_follow_github() {
    assert_eq!(
        slug("The PLC contract (for integrators)"),
        "the-plc-contract-for-integrators"
    );
    assert_eq!(
        slug("Eq. 47 on the statically stretched ropes (model::frequency)"),
        "eq-47-on-the-statically-stretched-ropes-modelfrequency"
    );
    let a = anchors("# A\n## Same\n```\n# not a heading\n```\n## Same\n#no\n");
    assert_eq!(a.into_iter().collect::<Vec<_>>(), ["a", "same", "same-1"]);
    assert_eq!(
        link_targets(
            "see [x](docs/a.md#b) and ![i](img/p.svg \"t\"), [y](https://e.org), [x, v](t - s)"
        ),
        ["docs/a.md#b", "img/p.svg", "https://e.org"]
    );
}

#[test]
fn every_relative_link_resolves_to_a_file_and_its_anchor() {
    let mut broken = Vec::new();
    let mut checked = 0;
    for file in markdown_files() {
        let text = read(&file);
        let dir = file.parent().unwrap().to_path_buf();
        for (line, prose) in prose_lines(&text) {
            for target in link_targets(&prose) {
                if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                    continue;
                }
                checked += 1;
                let (path, anchor) = match target.split_once('#') {
                    Some((p, a)) => (p, Some(a)),
                    None => (target.as_str(), None),
                };
                let resolved = if path.is_empty() {
                    file.clone()
                } else {
                    dir.join(path)
                };
                let at = format!(
                    "{}:{line}: {target}",
                    file.strip_prefix(root()).unwrap().display()
                );
                if !resolved.exists() {
                    broken.push(format!("{at} (no such file)"));
                    continue;
                }
                if let Some(anchor) = anchor {
                    let is_md = resolved.extension().is_some_and(|x| x == "md");
                    if !is_md || !anchors(&read(&resolved)).contains(anchor) {
                        broken.push(format!("{at} (no such heading)"));
                    }
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
    // The README alone links a dozen documents: a parser that finds nothing must fail.
    assert!(checked >= 40, "only {checked} links found");
}

/// Every file below `dir` (recursively), `.md`, `.rs`, `.toml`, `.py`, `.html`, `.json`.
fn text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries {
        let p = e.unwrap().path();
        if p.is_dir() {
            text_files(&p, out);
        } else if p.extension().is_some_and(|x| {
            ["md", "rs", "toml", "py", "html", "json"]
                .iter()
                .any(|k| x == *k)
        }) {
            out.push(p);
        }
    }
}

/// The words of `line` that end in `.md` (file names and paths).
fn md_names(line: &str) -> Vec<String> {
    let is_name = |c: char| c.is_ascii_alphanumeric() || "_-./".contains(c);
    let mut out = Vec::new();
    let mut word = String::new();
    for c in line.chars().chain([' ']) {
        if is_name(c) {
            word.push(c);
            continue;
        }
        let w = word.trim_end_matches('.');
        if w.len() > 3 && w.ends_with(".md") {
            out.push(w.to_string());
        }
        word.clear();
    }
    out
}

#[test]
fn no_file_names_a_markdown_file_the_repository_does_not_have() {
    let root = root();
    let mut files = vec![root.join("README.md")];
    for dir in ["src", "config", "docs"] {
        text_files(&root.join(dir), &mut files);
    }
    assert!(files.len() > 100, "{} files", files.len());
    let mut missing = Vec::new();
    let mut named = 0;
    for file in &files {
        let dir = file.parent().unwrap();
        for (i, line) in read(file).lines().enumerate() {
            for name in md_names(line) {
                // An absolute path is an install or output location, not a reference.
                if name.starts_with('/') {
                    continue;
                }
                named += 1;
                let found = [
                    root.join(&name),
                    dir.join(&name),
                    root.join("docs").join(&name),
                ]
                .iter()
                .any(|p| p.is_file());
                if !found {
                    missing.push(format!(
                        "{}:{}: {name}",
                        file.strip_prefix(&root).unwrap().display(),
                        i + 1
                    ));
                }
            }
        }
    }
    assert!(
        missing.is_empty(),
        "references to files not in the repository:\n{}",
        missing.join("\n")
    );
    assert!(named >= 100, "only {named} references found");
    assert_eq!(
        md_names("see docs/model.md. And no-such-file.md,"),
        ["docs/model.md", "no-such-file.md"]
    );
}

/// The rows of the Markdown table whose header line is `header`, split into trimmed cells
/// (the leading and trailing `|` dropped).
fn table(text: &str, header: &str) -> Vec<Vec<String>> {
    let mut lines = text.lines().skip_while(|l| l.trim() != header);
    assert!(lines.next().is_some(), "no table headed {header:?}");
    let sep = lines.next().unwrap_or_default();
    assert!(sep.starts_with("|---"), "{header}: no separator line");
    lines
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let inner = l.trim().trim_start_matches('|').trim_end_matches('|');
            // `\|` inside a cell is not a column separator.
            inner
                .replace("\\|", "\u{1}")
                .split('|')
                .map(|c| c.trim().replace('\u{1}', "|"))
                .collect()
        })
        .collect()
}

/// `(name, bit)` of every `pub const NAME: u16 = 1 << BIT;` in `impl <ty>` of contract.rs.
fn contract_bits(ty: &str) -> Vec<(String, u32)> {
    let text = read(&root().join("src/plc/contract.rs"));
    let start = text
        .find(&format!("impl {ty} {{"))
        .unwrap_or_else(|| panic!("no impl {ty}"));
    let body = &text[start..];
    let body = &body[..body.find("\n}\n").unwrap_or(body.len())];
    body.lines()
        .filter_map(|l| {
            let l = l.trim().strip_prefix("pub const ")?;
            let (name, rest) = l.split_once(": u16 = 1 << ")?;
            let bit = rest.trim_end_matches(';').parse().ok()?;
            Some((name.to_string(), bit))
        })
        .collect()
}

/// The status bits as the crate defines them (the values, not the text).
fn status_constants() -> BTreeMap<&'static str, u16> {
    BTreeMap::from([
        ("ACTIVE", StatusWord::ACTIVE),
        ("SHADOW", StatusWord::SHADOW),
        ("FAULT", StatusWord::FAULT),
        ("STALE_INPUT", StatusWord::STALE_INPUT),
        ("INVALID_INPUT", StatusWord::INVALID_INPUT),
        ("NO_SWAY_SOURCE", StatusWord::NO_SWAY_SOURCE),
        ("COMMAND_LIMITED", StatusWord::COMMAND_LIMITED),
        ("SENSORLESS", StatusWord::SENSORLESS),
        ("SWAY_SENSOR_REJECTED", StatusWord::SWAY_SENSOR_REJECTED),
        ("POSITIONING", StatusWord::POSITIONING),
        ("TARGET_REFUSED", StatusWord::TARGET_REFUSED),
        ("COASTING", StatusWord::COASTING),
        ("MASS_HELD", StatusWord::MASS_HELD),
        ("INCONSISTENT", StatusWord::INCONSISTENT),
        ("PATH_ACTIVE", StatusWord::PATH_ACTIVE),
        ("PATH_REFUSED", StatusWord::PATH_REFUSED),
    ])
}

/// A phrase the README's meaning of each status bit must contain (lower case).
fn status_phrase(name: &str) -> &'static str {
    match name {
        "ACTIVE" => "active",
        "SHADOW" => "shadow",
        "FAULT" => "fault",
        "STALE_INPUT" => "stale input",
        "INVALID_INPUT" => "invalid input",
        "NO_SWAY_SOURCE" => "no sway source",
        "COMMAND_LIMITED" => "command limited",
        "SENSORLESS" => "sensorless",
        "SWAY_SENSOR_REJECTED" => "sway sensor",
        "POSITIONING" => "positioning",
        "TARGET_REFUSED" => "target refused",
        "COASTING" => "coast",
        "MASS_HELD" => "load cell",
        "INCONSISTENT" => "inconsistent",
        "PATH_ACTIVE" => "path active",
        "PATH_REFUSED" => "path refused",
        other => {
            panic!("no phrase for the new status bit {other}: add one here and a row to the README")
        }
    }
}

#[test]
fn the_readme_status_bits_are_the_contracts() {
    let code = status_constants();
    let parsed = contract_bits("StatusWord");
    // The list above is the whole of contract.rs (a new bit must be added to both).
    let parsed_map: BTreeMap<&str, u16> = parsed
        .iter()
        .map(|(n, b)| (n.as_str(), 1u16 << b))
        .collect();
    assert_eq!(parsed_map, code, "contract.rs vs the constants");

    let readme = read(&root().join("README.md"));
    let rows = table(&readme, "| bit | meaning |");
    let readme_bits: BTreeMap<u32, String> = rows
        .iter()
        .map(|r| {
            (
                r[0].parse().unwrap_or_else(|_| panic!("{r:?}")),
                r[1].to_lowercase(),
            )
        })
        .collect();
    assert_eq!(readme_bits.len(), rows.len(), "a bit listed twice");
    let code_bits: BTreeMap<u32, &str> =
        code.iter().map(|(n, v)| (v.trailing_zeros(), *n)).collect();
    assert_eq!(
        readme_bits.keys().collect::<Vec<_>>(),
        code_bits.keys().collect::<Vec<_>>(),
        "README status bits vs contract.rs"
    );
    for (bit, name) in &code_bits {
        let meaning = &readme_bits[bit];
        assert!(
            meaning.contains(status_phrase(name)),
            "README bit {bit} ({name}): {meaning:?}"
        );
        assert!(
            !meaning.contains("reserved") && !meaning.contains("not set"),
            "README bit {bit} ({name}) is defined and set: {meaning:?}"
        );
    }

    // docs/daemon.md names each bit by its constant.
    let daemon = read(&root().join("docs/daemon.md"));
    let rows = table(&daemon, "| bit | name | set when |");
    let named: BTreeMap<u32, String> = rows
        .iter()
        .map(|r| (r[0].parse().unwrap(), r[1].clone()))
        .collect();
    let expected: BTreeMap<u32, String> =
        code_bits.iter().map(|(b, n)| (*b, n.to_string())).collect();
    assert_eq!(
        named, expected,
        "docs/daemon.md status table vs contract.rs"
    );
}

#[test]
fn the_readme_register_table_is_the_default_map() {
    let readme = read(&root().join("README.md"));
    let rows = table(&readme, "| addr | signal | dir | unit |");
    let placed = RegisterMap::default().placed().unwrap();
    assert_eq!(rows.len(), placed.len(), "one README row per mapped signal");
    let by_addr: BTreeMap<u16, &Vec<String>> = rows
        .iter()
        .map(|r| (r[0].parse().unwrap_or_else(|_| panic!("{r:?}")), r))
        .collect();
    assert_eq!(by_addr.len(), rows.len(), "an address listed twice");
    for p in &placed {
        let row = by_addr
            .get(&p.address)
            .unwrap_or_else(|| panic!("{} at {} is not in the README", p.signal, p.address));
        let (text, dir) = (&row[1], &row[2]);
        let expected_dir = match p.signal.direction() {
            Direction::Input => "PLC → daemon",
            Direction::Output => "daemon → PLC",
        };
        assert_eq!(dir, expected_dir, "{}: {row:?}", p.signal);
        // Holding registers, unit 1, f32 ABCD or u16 (the words), as the README says.
        assert_eq!(p.kind, RegisterKind::Holding, "{}", p.signal);
        assert_eq!(p.unit_id, 1, "{}", p.signal);
        assert_eq!(
            text.contains("(u16"),
            p.value_type == ValueType::U16,
            "{}: {text}",
            p.signal
        );
        assert!(
            p.value_type == ValueType::U16 || p.value_type == ValueType::F32,
            "{}",
            p.signal
        );
        assert_eq!(
            text.contains("optional"),
            !p.signal.is_required(),
            "{}: required = {}, README: {text}",
            p.signal,
            p.signal.is_required()
        );
    }
    assert!(readme.contains("Holding registers, unit id 1, f32 in ABCD (big-endian) word order"));

    // The map config/default.toml ships is that default map.
    let shipped = antisway::settings::load(Some(&root().join("config/default.toml")))
        .unwrap()
        .settings
        .plc
        .map
        .placed()
        .unwrap();
    let key = |p: &antisway::plc::map::Placed| {
        (
            p.signal,
            p.address,
            p.kind,
            p.value_type,
            p.word_order,
            p.unit_id,
        )
    };
    assert_eq!(
        shipped.iter().map(key).collect::<Vec<_>>(),
        placed.iter().map(key).collect::<Vec<_>>()
    );

    // The control word's bits in the register-13 row.
    let cw = &by_addr[&13][1];
    for (bit, words) in [
        (ControlWord::ENABLE, "anti-sway enable"),
        (ControlWord::SHADOW, "shadow"),
        (ControlWord::POSITIONING, "positioning"),
        (ControlWord::PATH, "path mode"),
    ] {
        let said = format!("bit {} {words}", bit.trailing_zeros());
        assert!(
            cw.to_lowercase().contains(&said),
            "register 13 should say {said:?}: {cw}"
        );
    }
    let defined: Vec<u32> = contract_bits("ControlWord").iter().map(|b| b.1).collect();
    assert_eq!(
        defined,
        [0, 1, 2, 3],
        "a new control-word bit needs its README words"
    );
}
