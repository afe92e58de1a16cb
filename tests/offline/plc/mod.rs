//! The PLC side's decoders on random input, and the one quantity rule of both ends.

mod fuzzed_inputs;
mod quantity_rule;
