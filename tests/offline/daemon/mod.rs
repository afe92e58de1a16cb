//! The daemon's cycle core against the simulated PLC in the deterministic harness (virtual
//! time): the PLC contract, the hazard table, input trust (one trust authority), the
//! operator's intent.

mod contract_cycles;
mod hazard_table;
mod input_consistency;
mod one_trust;
mod operator_intent;
mod path_daemon;
