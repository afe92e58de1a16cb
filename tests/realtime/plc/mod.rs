//! The daemon's Modbus client against independent and hostile PLCs.

mod client_peers;
