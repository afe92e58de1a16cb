//! Path mode: trolley and hoist together over the obstacle profile, sway-free and clear of
//! every stack, in the least time the parametrised move allows.
//!
//! - [`profile`]: the PLC's bins of "deepest rope length allowed";
//! - [`clearance`]: is a predicted load clear of them;
//! - [`hoist_authority`]: how far the rope may be from the running plan's;
//! - [`hoist_motion`]: the hoist's planned rope length against time;
//! - [`planner`]: the search for the clear length, the trolley's release and the
//!   lowering, and the two baselines (sequential, and the rigid load's physical limit);
//! - [`settings`]: the `path` section of the settings.
//!
//! docs/path.md derives it and gives the measured table.

pub mod clearance;
pub mod execute;
pub mod hoist_authority;
pub mod hoist_motion;
pub mod planner;
pub mod profile;
pub mod settings;

pub use execute::{PathCycle, PathExecutor, PathPhase};
pub use planner::{PathPlan, PathPlanner, PathRefusal, PathRequest, Schedule};
pub use profile::{Profile, ProfileError};
pub use settings::{PathSettings, ProfileSource};
