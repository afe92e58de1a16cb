//! Subcommand implementations. Each module parses its own arguments (clap derive) and
//! returns `anyhow::Result`; errors a user can fix by changing an argument or a setting are
//! wrapped in [`UsageError`] and exit with code 2.

pub mod bench_baseline;
pub mod bench_report;
pub mod calibrate;
pub mod check_config;
pub mod demo;
pub mod freq;
pub mod generate;
pub mod health;
pub mod run;
pub mod sim;
pub mod simulate;
pub mod simulate_path;
pub mod study;

use thiserror::Error;

/// An error the user fixes by changing an argument or a setting: exit code 2.
#[derive(Debug, Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Exit code of a listen address that is in use or cannot be bound (telemetry.bind,
/// sim.bind): systemd restarts on it (the old instance may still hold the port), unlike 2.
pub const EXIT_BIND: u8 = 3;

/// Exit code for an error: 2 for usage errors (bad arguments or settings), 3 for a listen
/// address that cannot be bound, 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.downcast_ref::<UsageError>().is_some()) {
        2
    } else if e.chain().any(|c| {
        matches!(
            c.downcast_ref::<antisway::telemetry::HttpError>(),
            Some(antisway::telemetry::HttpError::Bind { .. })
        ) || matches!(
            c.downcast_ref::<antisway::sim::SimError>(),
            Some(antisway::sim::SimError::Bind { .. })
        )
    }) {
        EXIT_BIND
    } else {
        1
    }
}

/// The error and its causes on one line, each cause once: a cause whose text the line already
/// holds (errors that print their source inside their own message) is not repeated.
pub fn error_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bind_error_is_printed_once_and_exits_3() {
        let addr: std::net::SocketAddr =
            "127.0.0.1:9187".parse().unwrap_or_else(|_| unreachable!());
        let io = std::io::Error::from(std::io::ErrorKind::AddrInUse);
        let e = anyhow::Error::new(antisway::telemetry::HttpError::Bind { addr, source: io })
            .context("daemon");
        let line = error_line(&e);
        assert_eq!(line.matches("cannot listen").count(), 1, "{line}");
        assert!(line.starts_with("daemon: cannot listen for telemetry HTTP on 127.0.0.1:9187"));
        assert_eq!(exit_code(&e), EXIT_BIND);
        assert_eq!(exit_code(&anyhow::Error::new(UsageError("x".into()))), 2);
        assert_eq!(exit_code(&anyhow::anyhow!("other")), 1);
    }
}
