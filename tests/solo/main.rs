//! Integration tests that each need the machine to themselves, run one at a time: every
//! test here takes [`alone`] for its whole run. Each was the only test of its binary, or
//! (the fault matrix) ran one at a time already, so each still runs with nothing else of
//! the suite beside it: `cargo test` runs the test binaries one after another.
//!
//! - the fault matrix: a daemon and a simulator through a fault-injecting proxy on short
//!   timeouts, which two at once on a small machine would fault on their own load;
//! - the PLC link storm: two daemons against two hostile PLCs for 60 s, counting
//!   reconnects against the backoff's timing;
//! - the telemetry crowd: 64 sockets against the daemon's HTTP port, the cycle's overruns
//!   counted (the daemon's cycle at SCHED_FIFO priority);
//! - the Prometheus chain: an alert's arrival timed against the rule's `for`;
//! - the live page across a daemon restart in a real browser, within 2 s;
//! - `antisway demo` at `--speed 5` (a 2 ms wall cycle); readiness and the watchdog under
//!   a (fake) systemd.
//!
//! Why the split (docs/architecture.md, "Tests"): see `tests/realtime/main.rs`.
//!
//! One area a module: `cargo test --test solo plc::` runs the link storm,
//! `cargo test --test solo -- --exact daemon::fault_matrix::NAME` one test.

use std::sync::{Mutex, MutexGuard};

#[path = "../common/mod.rs"]
mod common;
mod fault_injector;

mod daemon;
mod deploy;
mod ops;
mod plc;
mod telemetry;

/// Held for the whole of each test of this binary: one at a time.
static ALONE: Mutex<()> = Mutex::new(());

/// Waits until no other test of this binary runs. A test that failed while holding the
/// lock does not stop the others (the poison is ignored: the guarded value is `()`).
fn alone() -> MutexGuard<'static, ()> {
    ALONE.lock().unwrap_or_else(|e| e.into_inner())
}
