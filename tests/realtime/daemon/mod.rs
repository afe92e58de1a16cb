//! The daemon binary over real loopback Modbus TCP: the PLC contract, the daemon against
//! `antisway sim`, robustness against hostile peers and signals, the flight recorder's
//! directory.

mod against_simulator;
mod contract_loopback;
mod recorder_directory;
mod robustness;
