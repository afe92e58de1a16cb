//! Strict value types for the file and environment layers.
//!
//! The `config` crate converts between types on its own: `period_ms = true` became 1.0,
//! `recovery_cycles = 1.5` became 2 and `"500"` was taken for a number. Here every key a
//! layer sets is checked against the TOML type of the same key in the built-in defaults
//! before the layers are merged:
//! - a float key takes a float or an integer (`period_ms = 5`);
//! - an integer key takes an integer only;
//! - a boolean key takes `true`/`false` only; a string key a string only;
//! - a section takes a section.
//!
//! Environment values are text: they are parsed by the type of the key they set (so
//! `ANTISWAY__CYCLE__RECOVERY_CYCLES=1.5` is an error, and a string key keeps `"0123"` as
//! written). A key the defaults do not carry (an optional one) is parsed as a boolean, an
//! integer or a float when it reads as one, else kept as text, and left to the section's
//! own validation. Every problem names its key.

use std::collections::HashMap;

use toml::{Table, Value};

use super::error::Issues;

/// The TOML type name of `v`, for messages.
fn kind(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date-time",
        Value::Array(_) => "an array",
        Value::Table(_) => "a section (table)",
    }
}

/// What a key of this default type accepts, for messages.
fn expected(default: &Value) -> &'static str {
    match default {
        Value::Float(_) => "a number",
        Value::Integer(_) => "an integer (no fraction, no quotes)",
        Value::Boolean(_) => "true or false",
        Value::String(_) => "a quoted string",
        Value::Table(_) => "a section (table)",
        Value::Array(_) => "an array",
        Value::Datetime(_) => "a date-time",
    }
}

fn same_type(default: &Value, given: &Value) -> bool {
    matches!(
        (default, given),
        (Value::Float(_), Value::Float(_) | Value::Integer(_))
            | (Value::Integer(_), Value::Integer(_))
            | (Value::Boolean(_), Value::Boolean(_))
            | (Value::String(_), Value::String(_))
            | (Value::Table(_), Value::Table(_))
            | (Value::Array(_), Value::Array(_))
            | (Value::Datetime(_), Value::Datetime(_))
    )
}

/// Checks every key of `layer` against the type of the same key in `defaults`.
/// `origin` says where the layer came from (for the message).
pub fn check_layer(defaults: &Table, layer: &Table, origin: &str, issues: &mut Issues) {
    check_table(defaults, layer, "", origin, issues);
}

fn check_table(defaults: &Table, layer: &Table, prefix: &str, origin: &str, issues: &mut Issues) {
    for (k, given) in layer {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let Some(default) = defaults.get(k) else {
            continue; // unknown keys and optional ones: the section's own checks
        };
        if !same_type(default, given) {
            issues.push(
                key,
                format!(
                    "must be {}, got {} ({origin})",
                    expected(default),
                    kind(given)
                ),
            );
            continue;
        }
        if let (Value::Table(d), Value::Table(g)) = (default, given) {
            check_table(d, g, &key, origin, issues);
        }
    }
}

/// The `ANTISWAY__*` variables of `env` as one TOML layer, each value parsed by the type of
/// its key in `defaults`. `prefix` is `ANTISWAY`.
pub fn env_layer(
    defaults: &Table,
    env: &HashMap<String, String>,
    prefix: &str,
    issues: &mut Issues,
) -> Table {
    let head = format!("{prefix}__");
    let mut vars: Vec<(&String, &String)> = env
        .iter()
        .filter(|(k, _)| k.to_ascii_uppercase().starts_with(&head))
        .collect();
    vars.sort();
    let mut out = Table::new();
    for (var, text) in vars {
        let path: Vec<String> = var[head.len()..]
            .split("__")
            .map(str::to_ascii_lowercase)
            .collect();
        let key = path.join(".");
        if path.iter().any(String::is_empty) {
            issues.push(
                key,
                format!("{var}: empty level in the variable name (use `__` between levels)"),
            );
            continue;
        }
        let default = lookup(defaults, &path);
        let value = match parse_as(default, text) {
            Ok(v) => v,
            Err(want) => {
                issues.push(key, format!("must be {want}, got `{text}` (from {var})"));
                continue;
            }
        };
        if let Err(msg) = insert(&mut out, &path, value) {
            issues.push(key, format!("{msg} (from {var})"));
        }
    }
    out
}

/// Refuses every `ANTISWAY_*` variable that is not `ANTISWAY__*`: it names no key, and the
/// integrator who set it believes a value is in force that is not. The message names the
/// variable and, when its words spell a key with the wrong separators, the variable that
/// would set it.
pub fn stray_env(
    defaults: &Table,
    env: &HashMap<String, String>,
    prefix: &str,
    issues: &mut Issues,
) {
    let single = format!("{prefix}_");
    let double = format!("{prefix}__");
    let mut stray: Vec<&String> = env
        .keys()
        .filter(|k| {
            let up = k.to_ascii_uppercase();
            up.starts_with(&single) && !up.starts_with(&double)
        })
        .collect();
    if stray.is_empty() {
        return;
    }
    stray.sort();
    let mut keys = Vec::new();
    leaf_keys(defaults, &mut Vec::new(), &mut keys);
    for var in stray {
        let words = squeeze(&var[single.len()..]);
        let key = keys.iter().find(|k| squeeze(&k.join("_")) == words);
        let message = match key {
            Some(k) => format!(
                "{var} names no settings key (levels are separated by a double underscore); did you mean {double}{}?",
                k.iter()
                    .map(|w| w.to_ascii_uppercase())
                    .collect::<Vec<_>>()
                    .join("__")
            ),
            None => format!(
                "{var} names no settings key: settings variables are {double}SECTION__KEY (double underscores), and the {single} prefix is reserved for them"
            ),
        };
        let named = key.map_or_else(|| var.clone(), |k| k.join("."));
        issues.push(named, message);
    }
}

/// `s` upper-cased with every run of underscores made one.
fn squeeze(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c == '_' && out.ends_with('_') {
            continue;
        }
        out.push(c.to_ascii_uppercase());
    }
    out.trim_matches('_').to_string()
}

/// The dotted paths (as words) of every non-table value below `t`.
fn leaf_keys(t: &Table, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    for (k, v) in t {
        path.push(k.clone());
        match v {
            Value::Table(inner) => leaf_keys(inner, path, out),
            _ => out.push(path.clone()),
        }
        path.pop();
    }
}

fn lookup<'a>(t: &'a Table, path: &[String]) -> Option<&'a Value> {
    let (first, rest) = path.split_first()?;
    let v = t.get(first)?;
    if rest.is_empty() {
        return Some(v);
    }
    match v {
        Value::Table(inner) => lookup(inner, rest),
        _ => None,
    }
}

/// `text` as a value of the default's type; `Err(what was expected)` if it does not parse.
fn parse_as(default: Option<&Value>, text: &str) -> Result<Value, &'static str> {
    let t = text.trim();
    match default {
        Some(Value::String(_)) => Ok(Value::String(text.to_owned())),
        Some(Value::Boolean(_)) => match t.to_ascii_lowercase().as_str() {
            "true" => Ok(Value::Boolean(true)),
            "false" => Ok(Value::Boolean(false)),
            _ => Err("true or false"),
        },
        Some(Value::Integer(_)) => t
            .parse::<i64>()
            .map(Value::Integer)
            .map_err(|_| "an integer (no fraction)"),
        Some(Value::Float(_)) => match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Value::Float(v)),
            _ => Err("a finite number"),
        },
        Some(Value::Table(_)) => Err("set through its keys (a section cannot take a value)"),
        Some(Value::Array(_)) | Some(Value::Datetime(_)) => {
            Err("set in the settings file (not from the environment)")
        }
        None => Ok(guess(text)),
    }
}

/// A value for a key the defaults do not carry.
fn guess(text: &str) -> Value {
    let t = text.trim();
    match t.to_ascii_lowercase().as_str() {
        "true" => return Value::Boolean(true),
        "false" => return Value::Boolean(false),
        _ => {}
    }
    if let Ok(i) = t.parse::<i64>() {
        return Value::Integer(i);
    }
    match t.parse::<f64>() {
        Ok(f) if f.is_finite() => Value::Float(f),
        _ => Value::String(text.to_owned()),
    }
}

fn insert(t: &mut Table, path: &[String], value: Value) -> Result<(), &'static str> {
    let Some((first, rest)) = path.split_first() else {
        return Ok(());
    };
    if rest.is_empty() {
        if t.contains_key(first) {
            return Err("set twice in the environment");
        }
        t.insert(first.clone(), value);
        return Ok(());
    }
    let entry = t
        .entry(first.clone())
        .or_insert_with(|| Value::Table(Table::new()));
    match entry {
        Value::Table(inner) => insert(inner, rest, value),
        _ => Err("a key and a section of the same name"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn defaults() -> Table {
        toml::from_str(
            "[cycle]\nperiod_ms = 10.0\nrecovery_cycles = 20\nname = \"x\"\nflag = false\n",
        )
        .unwrap()
    }

    #[test]
    fn wrong_types_in_a_file_name_the_key() {
        let d = defaults();
        let layer: Table = toml::from_str(
            "[cycle]\nperiod_ms = true\nrecovery_cycles = 1.5\nname = 3\nflag = \"yes\"\n",
        )
        .unwrap();
        let mut issues = Issues::default();
        check_layer(&d, &layer, "file", &mut issues);
        let keys: Vec<&str> = issues.list.iter().map(|i| i.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "cycle.flag",
                "cycle.name",
                "cycle.period_ms",
                "cycle.recovery_cycles"
            ]
        );
        // an integer for a float key is fine
        let ok: Table = toml::from_str("[cycle]\nperiod_ms = 5\n").unwrap();
        let mut issues = Issues::default();
        check_layer(&d, &ok, "file", &mut issues);
        assert!(issues.list.is_empty());
    }

    #[test]
    fn single_underscore_variables_are_refused_with_the_spelling_that_works() {
        let d = defaults();
        let env: HashMap<String, String> = [
            ("ANTISWAY_CYCLE_PERIOD_MS", "5"),
            ("ANTISWAY_CYCLE__PERIOD_MS", "5"),
            ("ANTISWAY_NOTHING", "1"),
            ("ANTISWAY__CYCLE__PERIOD_MS", "5"),
            ("OTHER_CYCLE_PERIOD_MS", "5"),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v.to_owned()))
        .collect();
        let mut issues = Issues::default();
        stray_env(&d, &env, "ANTISWAY", &mut issues);
        let got: Vec<String> = issues.list.iter().map(ToString::to_string).collect();
        assert_eq!(got.len(), 3, "{got:?}");
        assert!(
            got[0].starts_with("cycle.period_ms: ANTISWAY_CYCLE_PERIOD_MS names no settings key"),
            "{got:?}"
        );
        assert!(
            got[0].ends_with("did you mean ANTISWAY__CYCLE__PERIOD_MS?"),
            "{got:?}"
        );
        assert!(
            got[1].starts_with("cycle.period_ms: ANTISWAY_CYCLE__PERIOD_MS"),
            "{got:?}"
        );
        assert!(
            got[2].starts_with("ANTISWAY_NOTHING: ANTISWAY_NOTHING names no settings key"),
            "{got:?}"
        );
    }

    #[test]
    fn env_values_are_parsed_by_the_type_of_their_key() {
        let d = defaults();
        let env: HashMap<String, String> = [
            ("ANTISWAY__CYCLE__PERIOD_MS", "5"),
            ("ANTISWAY__CYCLE__RECOVERY_CYCLES", "1.5"),
            ("ANTISWAY__CYCLE__NAME", "0123"),
            ("ANTISWAY__CYCLE__FLAG", "1"),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v.to_owned()))
        .collect();
        let mut issues = Issues::default();
        let t = env_layer(&d, &env, "ANTISWAY", &mut issues);
        let keys: Vec<&str> = issues.list.iter().map(|i| i.key.as_str()).collect();
        assert_eq!(keys, ["cycle.flag", "cycle.recovery_cycles"]);
        let c = t["cycle"].as_table().unwrap();
        assert_eq!(c["period_ms"], Value::Float(5.0));
        assert_eq!(c["name"], Value::String("0123".into()));
    }
}
