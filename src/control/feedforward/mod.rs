//! Feedforward: the command that does the move, computed from the demand and the model, with
//! nothing measured in it.
//!
//! The input shapers on the operator's demand (`shaper` for the classic structure,
//! `phase_shaper` with its period-following impulses for joystick mode), the planner of
//! positioning mode (`planner`), the PLC's speed ramp that gives the operator's own motion
//! (`operator_ramp`), and the nominal drive lag that the reference and the planner run the
//! command through (`drive_model`). They belong together because each predicts: a move
//! shaped or solved on the model so that it leaves no sway, before any sensor has seen it.
//! What a move did not foresee is the feedback's job (`control::feedback`).
//!
//! Path mode (`control::path`) is not here, although its planner is feedforward too: it
//! plans both axes on top of this planner and runs the plan from outside the controller (its
//! executor hands the controller a target and a hoist forecast, and stops both axes when its
//! monitor sees a violation), with its own settings section and the PLC's profile. It is a
//! client of the controller, so it stays beside it at the top of `control/`.

pub mod drive_model;
pub mod operator_ramp;
pub mod phase_shaper;
pub mod planner;
pub mod shaper;
