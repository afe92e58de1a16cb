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
