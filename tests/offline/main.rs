//! Integration tests that need no wall clock: the crane model, the controller, the planner
//! and the daemon's cycle core in virtual time (the deterministic harness), property and
//! fuzz suites, `antisway freq|simulate|calibrate|check-config` as processes, the shipped
//! package and deploy files, the documentation and the layering.
//!
//! Why the integration tests are four binaries (docs/architecture.md, "Tests"):
//! `cargo test` runs the test binaries one after another and the tests of one binary in
//! parallel, as many at a time as the machine has cores. Everything here may be CPU-heavy
//! (the productive matrix runs 100+ closed-loop simulations on rayon, the proptest suites,
//! lintian, `cargo check` of the Docker build stage) but none of it measures time: a
//! result here is the same on an idle machine and on a loaded one, only slower. The tests
//! that measure time (real daemons on loopback with deadlines, crowds and storms against
//! sockets, a browser) are `tests/realtime/` and `tests/solo/`, so they never compete with
//! these; the tests that measure the test process itself (its resident memory, its
//! allocations) are `tests/footprint/`.
//!
//! One area a module: `cargo test --test offline control::` runs the controller tests,
//! `cargo test --test offline -- --exact control::productive_matrix::NAME` one test.

#[path = "../common/mod.rs"]
mod common;
mod standard_move;

mod control;
mod daemon;
mod deploy;
mod ops;
mod physics;
mod plc;
mod repo;
mod sim;
