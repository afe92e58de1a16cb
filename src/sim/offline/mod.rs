//! Offline evaluation: the closed-loop runner that puts a controller in the loop with the
//! plant (the plant's measurements as the controller's inputs: `inputs`), the score of a
//! run, the controller variants compared by `antisway simulate`, path mode's runs and the
//! skilled driver it is compared with, and the deterministic harness that runs the
//! daemon's cycle core against the simulated PLC in virtual time.

pub mod closed_loop;
pub mod harness;
pub mod inputs;
pub mod judged;
pub mod path_run;
pub mod score;
pub mod skilled_driver;
pub mod variant;
