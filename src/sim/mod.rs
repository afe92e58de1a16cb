//! The simulated crane: a pure plant (the nonlinear model with drives, an operator program,
//! sensors and disturbances) described by scenario files, and an offline closed-loop runner
//! that puts a controller in the loop and measures how well it removes the sway.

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
