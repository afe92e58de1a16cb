//! Why the simulator could not start or stopped: one error type for its settings, its
//! scenario, its register map and its listen socket.

use std::io;
use std::net::SocketAddr;

use thiserror::Error;

use crate::plc::MapError;
use crate::settings::SettingIssue;
use crate::sim::plant::scenario::ScenarioError;

/// Why the simulator could not start or stopped.
#[derive(Debug, Error)]
pub enum SimError {
    /// A bad `[sim]` setting; `key` is the full settings key.
    #[error("{key}: {message}")]
    Setting { key: String, message: String },
    /// The settings file or environment cannot be read or parsed.
    #[error("settings {origin}: {message}")]
    Config { origin: String, message: String },
    /// The scenario file cannot be read or is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The register map is invalid (the message names the `plc.map` key).
    #[error(transparent)]
    Map(#[from] MapError),
    /// The listen socket could not be opened.
    #[error("cannot listen on {addr}: {source}; is another simulator (or PLC) already using the port? pick another with --bind")]
    Bind {
        addr: SocketAddr,
        #[source]
        source: io::Error,
    },
    /// The accept loop failed.
    #[error("Modbus TCP server stopped: {0}")]
    Serve(#[source] io::Error),
}

/// A `[sim]` value the settings tree refused (`SimSettings::validate`, `bind_addr`).
impl From<SettingIssue> for SimError {
    fn from(issue: SettingIssue) -> Self {
        SimError::Setting {
            key: issue.key,
            message: issue.message,
        }
    }
}
