//! The simulated PLC: the plant behind the PLC's side of the register contract
//! ([`simulated_plc`]), its forwarding logic ([`plc_logic`]), its positioning when the daemon hands a move back
//! ([`handed_move`]), the sim-only registers and
//! layout it serves ([`sim_registers`]), path mode's profile, request and hoist
//! ([`path_plc`]), what it takes from the settings tree ([`sim_config`]: named apart from
//! the tree, which `sim` imports) and its error, how it answers one Modbus
//! request ([`requests`], pure), and the Modbus TCP server with the crane clock that advances it
//! in (scaled) real time.

pub mod crane_clock;
pub mod error;
pub mod handed_move;
pub mod metrics;
pub mod path_plc;
pub mod plc_logic;
pub mod requests;
pub mod server;
pub mod sim_config;
pub mod sim_registers;
pub mod simulated_plc;
