//! The simulated PLC (`antisway sim`, `sim::SimServer`) over real loopback Modbus TCP.

mod client_crowd;
mod independent_readers;
mod modbus_server;
mod server_clients;
mod sim_command;
