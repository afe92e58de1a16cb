//! Reproduction of the paper's numerical validation (Masoud 2008, Section III, Figs. 4-6):
//! a short square trolley-acceleration pulse, a long integration of the nonlinear model,
//! the FFT of the payload response and peak picking, compared with Eq. 47 (as published and
//! on the statically stretched ropes), Eq. 1 and Eq. 46.
//!
//! Pure computation: no files, no terminal. `antisway study` (src/cli/study.rs) runs the
//! cases in parallel and writes the table, the CSV files and the plots.

pub mod cases;
pub mod error;
pub mod fft;
pub mod pulse;

pub use cases::{paper_cases, run_case, Case, CaseResult, Figure, StudySettings};
pub use error::StudyError;
pub use fft::{Peak, Spectrum};
pub use pulse::{pulse_response, PulseSpec, Response};
