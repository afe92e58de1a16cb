//! The recording file format: CSV, one header line naming each column with its unit, then
//! one line per control cycle. Lines starting with `#` are comments (the writer puts the
//! crane parameters and the reason for the dump there). A value the cycle did not have is an
//! empty field.

use std::io::{self, BufRead, Write};
use std::path::{Path, PathBuf};

use thiserror::Error;

use super::record::Record;
use crate::control::Mode;

/// The column header, units in the names.
pub const HEADER: &str = "time_s,mode,status_word,trolley_position_m,trolley_velocity_m_per_s,\
cable_length_m,mass_kg,sway_measured_rad,sway_used_rad,operator_acceleration_m_per_s2,\
command_m_per_s2,frequency_hz,model_mass_kg,target_position_m,hoist_target_m,control_word";

const COLUMNS: usize = 16;

/// A recording could not be read.
#[derive(Debug, Error)]
pub enum RecordingError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    #[error("{path}: not an antisway recording (expected the header line `{HEADER}`)")]
    Header { path: PathBuf },
    #[error("{path}:{line}: {message}")]
    Line {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// A line longer than any recording line can be (a binary file, `/dev/zero`, ...).
    #[error("{path}:{line}: a line longer than {max} bytes: not an antisway recording")]
    LineTooLong {
        path: PathBuf,
        line: usize,
        max: usize,
    },
    /// More lines than the reader takes (memory bound).
    #[error("{path}: more than {max} {what}; {hint}")]
    TooLong {
        path: PathBuf,
        max: usize,
        what: &'static str,
        hint: &'static str,
    },
}

/// Longest line a recording may hold [bytes]: a record line is under 400.
pub const MAX_LINE_BYTES: usize = 4096;
/// Most comment or blank lines a recording may hold (the writer puts about ten).
pub const MAX_OTHER_LINES: usize = 100_000;

/// Bounds of one read: memory is at most `max_records` x the size of a [`Record`] (112
/// bytes) plus one line of [`MAX_LINE_BYTES`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// Records taken at most.
    pub max_records: usize,
}

impl Default for ReadLimits {
    /// 4 million records: 11 hours at 100 Hz, about 450 MB.
    fn default() -> Self {
        Self {
            max_records: 4_000_000,
        }
    }
}

/// Reads the next line of `r` into `buf` (without the newline), refusing one longer than
/// `max` bytes without ever holding more than that: `Some(true)` a line, `Some(false)` the
/// end of the input, `None` a line longer than `max`.
fn read_bounded_line<R: BufRead>(
    r: &mut R,
    buf: &mut Vec<u8>,
    max: usize,
) -> io::Result<Option<bool>> {
    buf.clear();
    loop {
        let chunk = r.fill_buf()?;
        if chunk.is_empty() {
            return Ok(Some(!buf.is_empty()));
        }
        let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => (i, true),
            None => (chunk.len(), false),
        };
        if buf.len() + take > max {
            return Ok(None);
        }
        buf.extend_from_slice(chunk.get(..take).unwrap_or_default());
        r.consume(if done { take + 1 } else { take });
        if done {
            return Ok(Some(true));
        }
    }
}

/// Writes `comment` lines (each prefixed with `# `), the header and every record.
pub fn write_records<'a, W: Write>(
    out: &mut W,
    comment: &str,
    records: impl IntoIterator<Item = &'a Record>,
) -> io::Result<()> {
    for line in comment.lines() {
        writeln!(out, "# {line}")?;
    }
    writeln!(out, "{HEADER}")?;
    for r in records {
        write_record(out, r)?;
    }
    Ok(())
}

/// One CSV line for `r`.
pub fn write_record<W: Write>(out: &mut W, r: &Record) -> io::Result<()> {
    let nums = [
        r.trolley_position,
        r.trolley_velocity,
        r.cable_length,
        r.mass,
        r.sway_measured,
        r.sway_used,
        r.operator_acceleration,
        r.command,
        r.frequency_hz,
        r.model_mass,
        r.target_position,
        r.hoist_target,
    ];
    write!(out, "{:.4},{},{}", r.time, r.mode.as_str(), r.status)?;
    for v in nums {
        if v.is_finite() {
            // Shortest representation that round-trips: no precision lost for calibration.
            write!(out, ",{v}")?;
        } else {
            write!(out, ",")?;
        }
    }
    writeln!(out, ",{}", r.control_word)
}

/// Reads every record of the recording at `path` (within the default [`ReadLimits`]).
pub fn read_records(path: &Path) -> Result<Vec<Record>, RecordingError> {
    read_records_limited(path, ReadLimits::default())
}

/// Reads every record of the recording at `path`, refusing a line longer than
/// [`MAX_LINE_BYTES`], more than [`MAX_OTHER_LINES`] comment or blank lines, and more than
/// `limits.max_records` records: any input (a binary file, `/dev/zero`, an endless pipe)
/// is refused within bounded memory.
pub fn read_records_limited(
    path: &Path,
    limits: ReadLimits,
) -> Result<Vec<Record>, RecordingError> {
    let io_err = |source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io_err)?;
    let mut reader = io::BufReader::with_capacity(64 * 1024, file);
    let mut records = Vec::new();
    let mut header = false;
    let mut other = 0usize;
    let mut buf = Vec::with_capacity(MAX_LINE_BYTES);
    let mut i = 0usize;
    loop {
        i += 1;
        match read_bounded_line(&mut reader, &mut buf, MAX_LINE_BYTES).map_err(io_err)? {
            None => {
                return Err(RecordingError::LineTooLong {
                    path: path.to_path_buf(),
                    line: i,
                    max: MAX_LINE_BYTES,
                })
            }
            Some(false) => break,
            Some(true) => {}
        }
        let line = std::str::from_utf8(&buf).map_err(|_| RecordingError::Line {
            path: path.to_path_buf(),
            line: i,
            message: "not text (invalid UTF-8)".into(),
        })?;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            other += 1;
            if other > MAX_OTHER_LINES {
                return Err(RecordingError::TooLong {
                    path: path.to_path_buf(),
                    max: MAX_OTHER_LINES,
                    what: "comment or blank lines",
                    hint: "not an antisway recording",
                });
            }
            continue;
        }
        if !header {
            if line != HEADER {
                return Err(RecordingError::Header {
                    path: path.to_path_buf(),
                });
            }
            header = true;
            continue;
        }
        if records.len() >= limits.max_records {
            return Err(RecordingError::TooLong {
                path: path.to_path_buf(),
                max: limits.max_records,
                what: "records",
                hint: "split the recording, or raise the limit (antisway calibrate --max-records)",
            });
        }
        let record = parse_line(line).map_err(|message| RecordingError::Line {
            path: path.to_path_buf(),
            line: i,
            message,
        })?;
        records.push(record);
    }
    if !header {
        return Err(RecordingError::Header {
            path: path.to_path_buf(),
        });
    }
    Ok(records)
}

fn parse_line(line: &str) -> Result<Record, String> {
    let fields: Vec<&str> = line.split(',').collect();
    if fields.len() != COLUMNS {
        return Err(format!(
            "{} fields, expected {COLUMNS} (see the header)",
            fields.len()
        ));
    }
    let num = |i: usize| -> Result<f64, String> {
        let f = fields.get(i).copied().unwrap_or("");
        if f.is_empty() {
            return Ok(f64::NAN);
        }
        f.parse::<f64>()
            .map_err(|_| format!("column {}: not a number: {f:?}", i + 1))
    };
    let word = |i: usize| -> Result<u16, String> {
        let f = fields.get(i).copied().unwrap_or("");
        f.parse::<u16>()
            .map_err(|_| format!("column {}: not a 16-bit word: {f:?}", i + 1))
    };
    let mode_field = fields.get(1).copied().unwrap_or("");
    let mode = Mode::ALL
        .into_iter()
        .find(|m| m.as_str() == mode_field)
        .ok_or_else(|| format!("column 2: unknown mode {mode_field:?}"))?;
    Ok(Record {
        time: num(0)?,
        mode,
        status: word(2)?,
        trolley_position: num(3)?,
        trolley_velocity: num(4)?,
        cable_length: num(5)?,
        mass: num(6)?,
        sway_measured: num(7)?,
        sway_used: num(8)?,
        operator_acceleration: num(9)?,
        command: num(10)?,
        frequency_hz: num(11)?,
        model_mass: num(12)?,
        target_position: num(13)?,
        hoist_target: num(14)?,
        control_word: word(15)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_values_and_missing_fields() {
        let r = Record {
            time: 12.34,
            mode: Mode::Shadow,
            status: 0x0042,
            trolley_position: 1.0 / 3.0,
            trolley_velocity: -0.25,
            cable_length: 25.000_001,
            mass: 50_123.5,
            sway_measured: f64::NAN,
            sway_used: 0.012_345_678_9,
            operator_acceleration: 0.5,
            command: 0.5,
            frequency_hz: 0.094_321,
            model_mass: 50_000.0,
            target_position: f64::NAN,
            hoist_target: 30.0,
            control_word: 3,
        };
        let dir = std::env::temp_dir().join(format!("antisway-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.csv");
        let mut buf = Vec::new();
        write_records(&mut buf, "reason: test\nk = 1e6", [&r, &r]).unwrap();
        std::fs::write(&path, &buf).unwrap();
        let back = read_records(&path).unwrap();
        assert_eq!(back.len(), 2);
        let b = back[0];
        assert!(b.sway_measured.is_nan() && b.target_position.is_nan());
        assert_eq!(b.trolley_position, r.trolley_position);
        assert_eq!(b.sway_used, r.sway_used);
        assert_eq!((b.mode, b.status, b.control_word), (Mode::Shadow, 0x42, 3));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_foreign_file_is_refused_with_the_expected_header() {
        let dir = std::env::temp_dir().join(format!("antisway-csv-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("x.csv");
        std::fs::write(&path, "a,b,c\n1,2,3\n").unwrap();
        let e = read_records(&path).unwrap_err().to_string();
        assert!(e.contains("not an antisway recording"), "{e}");
        std::fs::write(&path, format!("{HEADER}\n1,active,0\n")).unwrap();
        let e = read_records(&path).unwrap_err().to_string();
        assert!(e.contains(":2:") && e.contains("fields"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn long_lines_and_too_many_records_are_refused_in_bounded_memory() {
        let dir = std::env::temp_dir().join(format!("antisway-csv-long-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("zeros.csv");
        std::fs::write(&path, vec![0u8; 3 * MAX_LINE_BYTES]).unwrap();
        let e = read_records(&path).unwrap_err();
        assert!(
            matches!(e, RecordingError::LineTooLong { line: 1, .. }),
            "{e}"
        );
        let mut text = format!("{HEADER}\n");
        let line = "1.0000,shadow,0,1,0,25,30000,0.01,0.01,0,0,0.1,30000,,,3\n";
        for _ in 0..5 {
            text.push_str(line);
        }
        std::fs::write(&path, &text).unwrap();
        assert_eq!(read_records(&path).unwrap().len(), 5);
        let e = read_records_limited(&path, ReadLimits { max_records: 4 }).unwrap_err();
        assert!(e.to_string().contains("more than 4 records"), "{e}");
        // The last line without its newline still counts.
        std::fs::write(&path, text.trim_end()).unwrap();
        assert_eq!(read_records(&path).unwrap().len(), 5);
        std::fs::remove_dir_all(&dir).ok();
    }
}
