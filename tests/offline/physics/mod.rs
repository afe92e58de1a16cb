//! The crane model against the paper and `antisway freq`.

mod freq_command;
mod paper_validation;
