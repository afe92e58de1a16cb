//! Integration tests that run the real thing against the wall clock: the daemon and the
//! simulator as processes over loopback Modbus TCP and HTTP with deadlines, crowds of
//! clients against the simulator, independent Modbus peers (pymodbus, mbpoll), a headless
//! browser on the live page, Alertmanager, a tmpfs, GNU time's memory figure.
//!
//! Why the integration tests are four binaries (docs/architecture.md, "Tests"): `cargo
//! test` runs the test binaries one after another, and the tests of one binary in
//! parallel, as many at a time as the machine has cores (two on CI). The tests here share
//! the machine only with each other, two at a time, as each of them did beside the other
//! tests of its former file: the CPU-heavy tests that need no clock (the productive matrix,
//! the proptest suites, lintian, the Docker build-stage check) are `tests/offline/`, and
//! the tests that each need the machine to themselves (the fault matrix, the 60 s link
//! storm, the telemetry crowd, the Prometheus chain, ...) are `tests/solo/`.
//!
//! One area a module: `cargo test --test realtime sim::` runs the simulator's tests,
//! `cargo test --test realtime -- --exact plc::client_peers::NAME` one test.

#[path = "../common/mod.rs"]
mod common;

mod daemon;
mod deploy;
mod ops;
mod plc;
mod sim;
mod telemetry;
