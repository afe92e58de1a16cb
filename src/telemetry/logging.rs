//! Log setup: `tracing-subscriber` to stderr, `RUST_LOG`-style filtering, text or JSON lines.
//!
//! stderr because systemd's journal captures it with the unit name and priority, and stdout
//! stays free for command output (`antisway demo` tables, `check-config`).

use serde::{Deserialize, Serialize};
use thiserror::Error;
use tracing_subscriber::fmt::MakeWriter;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::EnvFilter;

/// Filter used when neither `RUST_LOG` nor the settings give one.
pub const DEFAULT_FILTER: &str = "info";

/// Log line format, settable from the settings (`text` | `json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LogFormat {
    /// Human-readable single lines (timestamp, level, target, message, fields).
    #[default]
    Text,
    /// One JSON object per line, for log shippers.
    Json,
}

impl std::str::FromStr for LogFormat {
    type Err = LoggingError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "text" => Ok(LogFormat::Text),
            "json" => Ok(LogFormat::Json),
            _ => Err(LoggingError::Format(s.to_owned())),
        }
    }
}

/// Logging could not be set up.
#[derive(Debug, Error)]
pub enum LoggingError {
    /// The filter directive does not parse.
    #[error("invalid log filter {directive:?} (from {origin}): {reason}; use e.g. \"info\" or \"antisway=debug,warn\"")]
    Filter {
        /// The directive text.
        directive: String,
        /// Where it came from: `RUST_LOG` or the settings key.
        origin: &'static str,
        /// The parser's message.
        reason: String,
    },
    /// An unknown format name.
    #[error("invalid log format {0:?}: expected \"text\" or \"json\"")]
    Format(String),
}

/// Pick the filter: `RUST_LOG` if set and non-empty, else `configured`, else [`DEFAULT_FILTER`].
pub fn resolve_filter(
    rust_log: Option<&str>,
    configured: Option<&str>,
) -> Result<EnvFilter, LoggingError> {
    let (directive, origin) = match (rust_log, configured) {
        (Some(r), _) if !r.trim().is_empty() => (r, "RUST_LOG"),
        (_, Some(c)) if !c.trim().is_empty() => (c, "settings"),
        _ => (DEFAULT_FILTER, "default"),
    };
    EnvFilter::try_new(directive).map_err(|e| LoggingError::Filter {
        directive: directive.to_owned(),
        origin,
        reason: e.to_string(),
    })
}

/// A subscriber writing `format` lines to `writer`, filtered by `filter`.
pub fn subscriber<W>(
    format: LogFormat,
    filter: EnvFilter,
    writer: W,
) -> Box<dyn tracing::Subscriber + Send + Sync>
where
    W: for<'w> MakeWriter<'w> + Send + Sync + 'static,
{
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(writer)
        .with_ansi(false);
    match format {
        LogFormat::Text => Box::new(builder.finish()),
        LogFormat::Json => Box::new(
            builder
                .json()
                .flatten_event(true)
                .with_current_span(false)
                .finish(),
        ),
    }
}

/// Install the global subscriber: stderr, `format`, filter from `RUST_LOG` / `configured` /
/// [`DEFAULT_FILTER`].
///
/// Returns `Ok(true)` if installed, `Ok(false)` if a global subscriber (or `log` logger) was
/// already set (a second call, or a test harness): safe to call more than once.
pub fn init(format: LogFormat, configured: Option<&str>) -> Result<bool, LoggingError> {
    let rust_log = std::env::var("RUST_LOG").ok();
    let filter = resolve_filter(rust_log.as_deref(), configured)?;
    // `try_init` also installs the `log` -> `tracing` bridge, so records from crates that log
    // through `log` (tokio-modbus) reach the same filter and output.
    Ok(subscriber(format, filter, std::io::stderr)
        .try_init()
        .is_ok())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::sync::{Arc, Mutex};

    /// An in-memory writer to capture what the subscriber emits.
    #[derive(Clone, Default)]
    struct Buf(Arc<Mutex<Vec<u8>>>);

    impl Write for Buf {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl<'a> MakeWriter<'a> for Buf {
        type Writer = Buf;
        fn make_writer(&'a self) -> Self::Writer {
            self.clone()
        }
    }

    fn capture(format: LogFormat, filter: &str, f: impl FnOnce()) -> String {
        let buf = Buf::default();
        let sub = subscriber(
            format,
            resolve_filter(None, Some(filter)).unwrap(),
            buf.clone(),
        );
        tracing::subscriber::with_default(sub, f);
        let bytes = buf.0.lock().unwrap().clone();
        String::from_utf8(bytes).unwrap()
    }

    #[test]
    fn json_lines_parse_and_carry_fields() {
        let out = capture(LogFormat::Json, "info", || {
            tracing::info!(reason = "plc_unreachable", mode = "fault", "mode change");
            tracing::debug!("filtered out");
        });
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines.len(), 1, "{out}");
        let v: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
        assert_eq!(v["level"], "INFO");
        assert_eq!(v["message"], "mode change");
        assert_eq!(v["reason"], "plc_unreachable");
        assert_eq!(v["mode"], "fault");
        assert!(v["timestamp"].is_string());
    }

    #[test]
    fn text_lines_and_target_directives() {
        let out = capture(LogFormat::Text, "warn,antisway=debug", || {
            tracing::debug!(target: "antisway::daemon", "cycle detail");
            tracing::info!(target: "other_crate", "noise");
            tracing::warn!(target: "other_crate", "kept");
        });
        assert!(
            out.contains("DEBUG") && out.contains("cycle detail"),
            "{out}"
        );
        assert!(!out.contains("noise"), "{out}");
        assert!(out.contains("kept"), "{out}");
        assert!(!out.contains('{'), "text format must not be JSON: {out}");
    }

    #[test]
    fn filter_precedence_and_errors() {
        // RUST_LOG wins over settings; empty RUST_LOG falls through.
        let out =
            |rl: Option<&str>, cfg: Option<&str>| resolve_filter(rl, cfg).unwrap().to_string();
        assert_eq!(out(Some("debug"), Some("warn")), "debug");
        assert_eq!(out(Some(""), Some("warn")), "warn");
        assert_eq!(out(None, None), "info");
        let err = resolve_filter(None, Some("antisway=notalevel")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("settings") && msg.contains("notalevel"),
            "{msg}"
        );
    }

    #[test]
    fn format_parses_from_settings_words() {
        assert_eq!("json".parse::<LogFormat>().unwrap(), LogFormat::Json);
        assert_eq!("Text".parse::<LogFormat>().unwrap(), LogFormat::Text);
        assert!("xml".parse::<LogFormat>().is_err());
        let f: LogFormat = serde_json::from_str("\"json\"").unwrap();
        assert_eq!(f, LogFormat::Json);
    }

    /// The real thing: `init` in a fresh child process writes JSON lines to stderr, with
    /// `RUST_LOG` taking precedence over the configured filter.
    #[test]
    fn init_writes_json_to_stderr_in_a_child_process() {
        const CHILD: &str = "ANTISWAY_LOGGING_TEST_CHILD";
        if std::env::var_os(CHILD).is_some() {
            assert!(init(LogFormat::Json, Some("warn")).unwrap());
            tracing::debug!(target: "antisway::probe", cycle = 7, "debug kept by RUST_LOG");
            tracing::trace!(target: "antisway::probe", "trace dropped");
            return;
        }
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "telemetry::logging::tests::init_writes_json_to_stderr_in_a_child_process",
                "--test-threads=1",
                "--nocapture",
            ])
            .env(CHILD, "1")
            .env("RUST_LOG", "antisway=debug")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stdout)
        );
        let stderr = String::from_utf8(out.stderr).unwrap();
        let lines: Vec<serde_json::Value> = stderr
            .lines()
            .filter(|l| l.starts_with('{'))
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 1, "{stderr}");
        assert_eq!(lines[0]["level"], "DEBUG");
        assert_eq!(lines[0]["target"], "antisway::probe");
        assert_eq!(lines[0]["cycle"], 7);
        assert!(
            !String::from_utf8_lossy(&out.stdout).contains("debug kept"),
            "logs must not go to stdout"
        );
    }

    #[test]
    fn init_twice_is_safe() {
        let first = init(LogFormat::Text, Some("warn")).unwrap();
        let second = init(LogFormat::Json, Some("warn")).unwrap();
        assert!(!second, "second init must report already-installed");
        // `first` may be false if another test in this process installed one already.
        let _ = first;
    }
}
