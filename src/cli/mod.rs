//! Subcommand implementations. Each module parses its own arguments (clap derive) and
//! returns `anyhow::Result`; errors a user can fix by changing an argument or a setting are
//! wrapped in [`UsageError`] and exit with code 2.

pub mod calibrate;
pub mod check_config;
pub mod demo;
pub mod freq;
pub mod run;
pub mod sim;
pub mod simulate;
pub mod study;

use thiserror::Error;

/// An error the user fixes by changing an argument or a setting: exit code 2.
#[derive(Debug, Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Exit code for an error: 2 for usage errors (bad arguments or settings), 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.downcast_ref::<UsageError>().is_some()) {
        2
    } else {
        1
    }
}
