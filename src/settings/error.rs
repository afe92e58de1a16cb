//! Why settings were rejected. Every message names the key so the user knows what to fix.

use std::fmt;

use thiserror::Error;

/// One rejected setting: the dotted key (`cycle.period_ms`) and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SettingIssue {
    /// Dotted path of the key, as written in the TOML file (`plc.map.trolley_position.address`).
    pub key: String,
    /// What is wrong and what is accepted.
    pub message: String,
}

impl SettingIssue {
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for SettingIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.key, self.message)
    }
}

/// Settings could not be loaded or are not usable.
#[derive(Debug, Error)]
pub enum SettingsError {
    /// The settings file named by `--config` does not exist or cannot be read.
    #[error("settings file {path}: {reason}")]
    File { path: String, reason: String },
    /// A file or the environment could not be parsed or merged, or a value has the wrong type
    /// or an unknown key (the message from the `config` crate names the key and the source).
    #[error("{0}")]
    Parse(String),
    /// Values parsed but are out of range or inconsistent; one entry per problem.
    #[error("{}", join(.0))]
    Invalid(Vec<SettingIssue>),
}

fn join(issues: &[SettingIssue]) -> String {
    issues
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

/// Collects issues while validating a section; keys are prefixed with the section path.
#[derive(Debug, Default)]
pub struct Issues {
    pub list: Vec<SettingIssue>,
}

impl Issues {
    /// Records a problem with `key` (a full dotted path).
    pub fn push(&mut self, key: impl Into<String>, message: impl Into<String>) {
        self.list.push(SettingIssue::new(key, message));
    }

    /// Checks a finite number inside `[min, max]`.
    pub fn range(&mut self, key: &str, value: f64, min: f64, max: f64) {
        if !value.is_finite() {
            self.push(key, format!("must be a finite number, got {value}"));
        } else if value < min || value > max {
            self.push(key, format!("must be between {min} and {max}, got {value}"));
        }
    }

    /// Checks a finite number `>= min`.
    pub fn at_least(&mut self, key: &str, value: f64, min: f64) {
        if !value.is_finite() {
            self.push(key, format!("must be a finite number, got {value}"));
        } else if value < min {
            self.push(key, format!("must be >= {min}, got {value}"));
        }
    }

    /// Checks a finite number `> 0`.
    pub fn positive(&mut self, key: &str, value: f64) {
        if !value.is_finite() {
            self.push(key, format!("must be a finite number, got {value}"));
        } else if value <= 0.0 {
            self.push(key, format!("must be > 0, got {value}"));
        }
    }

    /// Checks `host:port` with a literal IP address.
    pub fn socket_addr(&mut self, key: &str, value: &str) {
        if value.parse::<std::net::SocketAddr>().is_err() {
            self.push(
                key,
                format!("must be an IP address and port like 127.0.0.1:5020, got {value:?}"),
            );
        }
    }

    pub fn into_result(self) -> Result<(), SettingsError> {
        if self.list.is_empty() {
            Ok(())
        } else {
            Err(SettingsError::Invalid(self.list))
        }
    }
}
