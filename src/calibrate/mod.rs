//! Commissioning: fit the crane's sway model (rope stiffness, payload inertia, rope-length
//! encoder offset) to free sways recorded on the crane itself (`antisway calibrate`), and
//! time free sways online (the daemon's model check).
//!
//! Pure: recordings in, numbers out. Reading files is `recorder::csv`; printing is the CLI's.

pub mod fit;
pub mod input;
pub mod online;
pub mod period;
pub mod reference;
pub mod segments;
pub mod session;

pub use fit::{fit, predicted_period, predicted_rotation_period, Fit, FitError, Free, PeriodPoint};
pub use input::{drop_implausible, DropReason, Dropped};
pub use period::{measure, rotation_mode, FreeSway, PeriodError, PeriodOptions, RotationMode};
pub use segments::{free_sway_segments, Segment, SegmentRules};
pub use session::{
    calibrate, Calibration, CalibrationError, MeasuredSegment, RejectedSegment, Verdict,
};
