//! The names of the recorder's own files. `recorder.dir` may be shared with other people's
//! files (a calibration input, an integrator's exports, files of an older version), so the
//! daemon creates, and prunes, only names of these two exact patterns:
//!
//! - dumps (FAULT, SIGUSR1): `antisway-<unix s>.<ms>-<reason>[.<n>].csv`, e.g.
//!   `antisway-1766512345.123-fault-stale_input.csv`;
//! - continuous files: `antisway-continuous-<unix s>.<ms>[.<n>].csv`.
//!
//! `<n>` (1, 2, ...) is added when the plain name is already taken (two files in the same
//! millisecond, or something else sitting on the name: the file is never overwritten).
//! Anything else in the directory is not the recorder's and is never touched. Pure: names
//! in, names out; the file system is the daemon's business (`daemon::recording`).

/// Every recorder file name starts with this.
pub const PREFIX: &str = "antisway-";
/// Continuous files start with this (dumps never do: their name goes on with a digit).
pub const CONTINUOUS_PREFIX: &str = "antisway-continuous-";
/// The extension of every recorder file.
pub const EXTENSION: &str = ".csv";

/// The two kinds of recorder file (pruned separately, `recorder.max_files` each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// A FAULT or requested dump.
    Dump,
    /// A continuous recording file.
    Continuous,
}

/// Where a recorder file sorts: by the time in its name, then its `<n>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct FileOrder {
    pub seconds: u64,
    pub millis: u16,
    pub attempt: u32,
}

/// `<unix s>.<ms>` with exactly three decimals, as written into the names.
fn stamp(unix: f64) -> String {
    let unix = if unix.is_finite() && unix >= 0.0 {
        unix
    } else {
        0.0
    };
    format!("{unix:.3}")
}

fn suffix(attempt: u32) -> String {
    if attempt == 0 {
        EXTENSION.to_string()
    } else {
        format!(".{attempt}{EXTENSION}")
    }
}

/// The name of a dump written at `unix` [s] for `reason` (`requested`, `fault-<label>`);
/// `attempt` > 0 when the plain name is taken. Characters of `reason` outside
/// `[a-z0-9_-]` become `_`, so the name always parses back.
pub fn dump_name(unix: f64, reason: &str, attempt: u32) -> String {
    let reason: String = reason
        .chars()
        .map(|c| if tag_char(c) { c } else { '_' })
        .collect();
    let reason = if reason.is_empty() {
        "dump".to_string()
    } else {
        reason
    };
    format!("{PREFIX}{}-{reason}{}", stamp(unix), suffix(attempt))
}

/// The name of a continuous file started at `unix` [s].
pub fn continuous_name(unix: f64, attempt: u32) -> String {
    format!("{CONTINUOUS_PREFIX}{}{}", stamp(unix), suffix(attempt))
}

fn tag_char(c: char) -> bool {
    c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-'
}

/// `<digits>.<3 digits>` at the start of `s`: (seconds, millis, rest).
fn parse_stamp(s: &str) -> Option<(u64, u16, &str)> {
    let (secs, rest) = s.split_once('.')?;
    if secs.is_empty() || secs.len() > 19 || !secs.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let ms = rest.get(..3)?;
    if !ms.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((secs.parse().ok()?, ms.parse().ok()?, rest.get(3..)?))
}

/// `[.<n>].csv` (the whole rest): the attempt number.
fn parse_suffix(s: &str) -> Option<u32> {
    let body = s.strip_suffix(EXTENSION)?;
    if body.is_empty() {
        return Some(0);
    }
    let n = body.strip_prefix('.')?;
    if n.is_empty() || n.len() > 9 || !n.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    n.parse().ok()
}

/// What the file called `name` is, if it is one of the recorder's own names.
pub fn parse(name: &str) -> Option<(FileKind, FileOrder)> {
    if let Some(rest) = name.strip_prefix(CONTINUOUS_PREFIX) {
        let (seconds, millis, rest) = parse_stamp(rest)?;
        let attempt = parse_suffix(rest)?;
        return Some((
            FileKind::Continuous,
            FileOrder {
                seconds,
                millis,
                attempt,
            },
        ));
    }
    let rest = name.strip_prefix(PREFIX)?;
    let (seconds, millis, rest) = parse_stamp(rest)?;
    let rest = rest.strip_prefix('-')?;
    // `<reason>` then `[.<n>].csv`: the reason holds no dot.
    let (reason, tail) = match rest.find('.') {
        Some(i) => (rest.get(..i)?, rest.get(i..)?),
        None => return None,
    };
    if reason.is_empty() || !reason.chars().all(tag_char) {
        return None;
    }
    let attempt = parse_suffix(tail)?;
    Some((
        FileKind::Dump,
        FileOrder {
            seconds,
            millis,
            attempt,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_names_parse_back_and_sort_in_time_order() {
        let a = dump_name(1_766_512_345.123_4, "fault-stale_input", 0);
        assert_eq!(a, "antisway-1766512345.123-fault-stale_input.csv");
        let b = dump_name(1_766_512_345.123_4, "fault-stale_input", 2);
        assert_eq!(b, "antisway-1766512345.123-fault-stale_input.2.csv");
        let c = continuous_name(1_766_512_346.5, 0);
        assert_eq!(c, "antisway-continuous-1766512346.500.csv");
        let (ka, oa) = parse(&a).unwrap();
        let (kb, ob) = parse(&b).unwrap();
        let (kc, oc) = parse(&c).unwrap();
        assert_eq!(
            (ka, kb, kc),
            (FileKind::Dump, FileKind::Dump, FileKind::Continuous)
        );
        assert!(oa < ob && ob < oc, "{oa:?} {ob:?} {oc:?}");
        assert_eq!(
            parse(&dump_name(1.0, "Weird Reason/..", 0)).map(|p| p.0),
            Some(FileKind::Dump)
        );
    }

    #[test]
    fn other_peoples_names_are_not_ours() {
        for name in [
            "CALIBRATION-INPUT.csv",
            "move-00.csv",
            // the names of earlier versions, without the prefix
            "1766512345.123-requested.csv",
            "continuous-1766512345.123.csv",
            "antisway-notes.csv",
            "antisway-1766512345.123-requested.csv.bak",
            "antisway-1766512345.123-requested.txt",
            "antisway-1766512345.12-requested.csv",
            "antisway-1766512345.123.csv",
            "antisway-1766512345.123-.csv",
            "antisway-1766512345.123-Requested.csv",
            "antisway-1766512345.123-requested.x.csv",
            "antisway-continuous-1766512345.123-x.csv",
            "antisway-continuous-.csv",
            ".antisway-1766512345.123-requested.csv",
        ] {
            assert_eq!(parse(name), None, "{name}");
        }
    }
}
