//! The offline simulator: the shipped scenarios through the library and `antisway simulate`.

mod shipped_scenarios;
mod simulate_command;
