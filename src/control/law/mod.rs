//! Law: how the feedforward and the feedback are combined into one trolley command.
//!
//! `two_dof` is the default structure: the feedforward (`control::feedforward`) does the
//! move on a reference (the nominal drive lag and the sway model), and the feedback
//! (`control::feedback`) acts only on the error against that reference; it also holds
//! positioning mode's replans and the rejoin of the operator's path. A law is kept apart from
//! its parts because it decides what each part may see and when it hands over, which is what
//! the measured results depend on.
//!
//! The classic structure (SSC on the whole sway behind the shaped demand) is not a module of
//! its own: it is a few lines of `Controller::step` (`control/controller.rs`) around
//! `feedback::ssc::correction`, interleaved with the blend and the mode machine.

pub mod two_dof;
