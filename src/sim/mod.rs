//! The simulated crane, in three parts:
//! - [`plant`]: the pure plant (the nonlinear model with drives, an operator program,
//!   sensors and disturbances) described by scenario files;
//! - [`plc`]: the simulated PLC around it (its contract logic, registers, what it takes
//!   from the settings tree, error, request rules, the Modbus TCP server and its crane
//!   clock);
//! - [`offline`]: the closed-loop runner that puts a controller in the loop and scores how
//!   well it removes the sway, the controller variants, and the deterministic harness that
//!   runs the daemon's cycle core against the simulated PLC in virtual time.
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

pub mod offline;
pub mod plant;
pub mod plc;

// The flat paths (`sim::scenario`, `sim::server`, ...) predate the three folders.
pub use offline::{closed_loop, path_run, score, skilled_driver, variant};
pub use plant::{drive, gust, hoist, operator, overrides, scenario, sensor, ship_profile};
pub use plc::{
    crane_clock, metrics, path_plc, plc_logic, server, sim_config, sim_registers, simulated_plc,
};

pub use plant::overrides::{ProgramMode, ScenarioOverrides, TravelMode};
pub use plant::scenario::{Scenario, ScenarioError};
pub use plant::{Measurements, Plant, Truth};
pub use plc::error::SimError;
pub use plc::server::{run_sim, RunningSim, ServerStats, SimHandle, SimServer};
pub use plc::sim_config::SimConfig;
pub use plc::simulated_plc::{SimSnapshot, SimulatedPlc};
