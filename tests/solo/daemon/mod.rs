//! The daemon through its whole container cycle under every fault class, `antisway demo` end
//! to end, readiness and watchdog under a (fake) systemd.

mod demo_command;
mod fault_matrix;
mod systemd_readiness;
