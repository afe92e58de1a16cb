//! The flight recorder: every control cycle's inputs, model state and outputs in a bounded
//! in-memory ring, written out as CSV when something goes wrong (a FAULT, SIGUSR1) or
//! continuously to rotating files.
//!
//! Why CSV and not Arrow/Parquet: the people who read these files after an incident are
//! PLC integrators with a spreadsheet, `awk` or pandas on a laptop at the crane; a CSV
//! opens everywhere without a library, diffs in git, and at 100 Hz x 17 columns a minute
//! is ~1 MB, so columnar compression buys nothing that matters. `antisway calibrate` reads
//! the same files.
//!
//! Pure data structures only: the ring, the format and the file names (`names`: the
//! daemon touches only files of its own name patterns). Where the records come from (the
//! daemon's cycle core) and when files are written are the daemon's business.

pub mod csv;
pub mod names;
pub mod record;
pub mod ring;

pub use csv::{
    read_records, read_records_limited, write_records, ReadLimits, RecordingError, HEADER,
};
pub use record::Record;
pub use ring::Ring;
