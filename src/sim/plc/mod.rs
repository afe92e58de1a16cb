//! The simulated PLC: the plant behind the PLC's side of the register contract, its
//! fallback logic, the register layout it serves, its settings, and the Modbus TCP server
//! with the pacer that advances it in (scaled) real time.

pub mod pacer;
pub mod plc_logic;
pub mod server;
pub mod settings;
pub mod sim_registers;
pub mod simulated_plc;
