//! The controller and the planner: closed loop on the nonlinear model, properties over any
//! input, the productive matrix.

mod closed_loop;
mod controller_properties;
mod path_mode;
mod planner_properties;
mod productive_matrix;
