//! The simulated crane: a pure plant (the nonlinear model with drives, an operator program,
//! sensors and disturbances) described by scenario files, and an offline closed-loop runner
//! that puts a controller in the loop and measures how well it removes the sway.
//!
//! Driving the plant the way a PLC does (here: bypass, the operator demand straight to the
//! drive, at 1 kHz):
//!
//! ```
//! use antisway::sim::{Plant, Scenario};
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/config/scenarios/grid_50t_25m.toml");
//! let scenario = Scenario::from_file(std::path::Path::new(path)).unwrap();
//! let mut plant = Plant::new(&scenario).unwrap();
//! while !plant.operator_done() {
//!     let m = plant.measurements(); // what the PLC registers carry
//!     plant.step(m.operator_acceleration, 0.001);
//! }
//! let truth = plant.truth(); // what really happened
//! assert!((truth.trolley.position - 40.0).abs() < 0.01);
//! ```

pub mod drive;
pub mod gust;
pub mod hoist;
pub mod operator;
pub mod plant;
pub mod scenario;
pub mod sensor;

pub use plant::{Measurements, Plant, Truth};
pub use scenario::{Scenario, ScenarioError};
pub mod closed_loop;
pub mod metrics;
pub mod pacer;
pub mod plc_logic;
pub mod server;
pub mod settings;
pub mod sim_registers;
pub mod simulated_plc;
pub mod variant;

pub use server::{run_sim, RunningSim, ServerStats, SimError, SimHandle, SimServer};
pub use settings::{SimConfig, SimSettings};
pub use simulated_plc::{SimSnapshot, SimulatedPlc};
