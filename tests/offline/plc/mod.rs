//! The PLC side's decoders on random input.

mod fuzzed_inputs;
