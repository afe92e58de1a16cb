//! The decoded PLC register values the daemon exchanges each cycle (from the `plc` codec).

pub use crate::plc::{PlcInputs, PlcOutputs};
