//! Law: how the feedforward and the feedback are combined into one trolley command.
//!
//! Two laws, one a cycle, chosen by `controller.structure`:
//! - [`two_dof`] (the default): the feedforward (`control::feedforward`) does the move on a
//!   reference (the nominal drive lag and the sway model), and the feedback
//!   (`control::feedback`) acts only on the error against that reference; it also holds
//!   positioning mode's replans and the rejoin of the operator's path.
//! - [`classic`]: the paper's SSC on the whole sway (`feedback::ssc`) behind the input
//!   shaper on the demand.
//!
//! A law is kept apart from its parts because it decides what each part may see and when it
//! hands over, which is what the measured results depend on. The controller
//! (`control::controller`) is the front both run behind: it checks the inputs, runs the
//! mode machine, the mass filter and the sway monitor, evaluates the sway mode, gives the
//! law in force one [`LawCycle`], and blends and limits the [`LawCommand`] it gets back
//! (and holds it to the authority envelope when the law has a reference path). [`Law`] is
//! the one place the front asks which law it runs.

pub mod classic;
pub mod two_dof;

use crate::control::feedback::authority::Deviation;
use crate::control::feedforward::planner::{HoistForecast, Plan};
use crate::control::io::ControllerInputs;
use crate::model::{CraneParams, SwayMode};

use classic::Classic;
use two_dof::TwoDof;

/// The law in force (`controller.structure`).
#[derive(Debug, Clone)]
pub enum Law {
    /// `structure = "classic"`.
    Classic(Box<Classic>),
    /// `structure = "two_dof"`.
    TwoDof(Box<TwoDof>),
}

/// What the front gives the law each cycle that is not a fault.
#[derive(Clone, Copy)]
pub struct LawCycle<'a> {
    /// The inputs, the operator's side (`operator_acceleration`) being what the PLC drives
    /// when it does not forward the command.
    pub inputs: &'a ControllerInputs,
    pub dt: f64,
    /// Restart from the measurements (first cycle, after a fault).
    pub restart: bool,
    /// The command reaches the drive (blend > 0, not a restart); otherwise the law follows
    /// the trolley (bumpless entry).
    pub engaged: bool,
    /// The sway mode this cycle (the model mass, the measured rope length).
    pub mode: SwayMode,
    /// The SSC law's effective length L_e [m] for `mode`.
    pub effective_length: f64,
    /// The sway sensor reading this cycle, if usable.
    pub measurement: Option<f64>,
    /// The sway sensor is required and gave nothing usable (no feedback then).
    pub no_source: bool,
    /// The operator's own motion: its acceleration [m/s^2] clamped to the acceleration
    /// limit, its speed when the PLC gives a speed reference (the PLC's ramp on it), and
    /// whether the joystick is deflected (the operator asks for motion).
    pub demand: f64,
    pub operator_speed: Option<f64>,
    pub operator_moves: bool,
    /// The crane and the model mass the mode was evaluated with [kg] (the two-degree-of-
    /// freedom law evaluates the mode along the rope-length forecast with them).
    pub params: &'a CraneParams,
    pub model_mass: f64,
    /// Measured hoist rate [m/s] (filtered).
    pub hoist_rate: f64,
    /// The hoist's whole motion when the caller commands it (`Controller::schedule_hoist`):
    /// the planner's forecast instead of the PLC's hoist target and speed.
    pub scheduled_hoist: Option<HoistForecast>,
    /// The move to run for a new positioning target (`Controller::schedule_plan`).
    pub scheduled_plan: Option<Plan>,
}

/// What a law returns for one cycle: the command and what the outputs report of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawCommand {
    /// The anti-sway command [m/s^2], finite, before the blend and the limits.
    pub acceleration: f64,
    /// Observed sway angle [rad].
    pub sway_angle: f64,
    /// Observed sway rate [rad/s].
    pub sway_rate: f64,
    /// SSC delay in use [s] (0 for the laws without one).
    pub delay: f64,
    /// The correction the feedback makes [m], within `controller.limits.max_correction`.
    pub correction: f64,
    /// That correction was clamped (counts as a limit while ACTIVE).
    pub correction_clamped: bool,
    /// A planned positioning move is running (status bit 9).
    pub positioning: bool,
    /// The target was refused or no sway-free plan exists (status bit 10).
    pub target_refused: bool,
    /// The trolley's deviation from the law's reference path.
    pub deviation: Deviation,
    /// The part of the command the authority envelope does not count as the feedback's
    /// (the feedforward) [m/s^2]: the envelope bounds what the written command adds to it.
    /// `None`: a law without a reference path, which the envelope does not bound.
    pub envelope: Option<f64>,
    /// The law's reference speed [m/s], where the PLC's ramp is while positioning mode
    /// has the joystick released (`None`: the law has no reference path).
    pub reference_speed: Option<f64>,
}

impl Law {
    /// One cycle that is not a fault: the anti-sway command, before the blend and the
    /// limits.
    pub fn step(&mut self, c: &LawCycle) -> LawCommand {
        match self {
            Law::Classic(l) => l.step(c),
            Law::TwoDof(l) => l.cycle(c),
        }
    }

    /// Whether a feedforward move is under way (the model mass stays frozen meanwhile).
    /// The classic law has no such move: its model mass is the filtered one every cycle.
    pub fn moving(&self) -> bool {
        match self {
            Law::Classic(_) => false,
            Law::TwoDof(t) => t.moving(),
        }
    }

    /// The observer's sway angle [rad] now (NaN before it started).
    pub fn sway_estimate(&self) -> f64 {
        match self {
            Law::Classic(c) => c.sway_estimate(),
            Law::TwoDof(t) => t.sway_estimate(),
        }
    }

    /// The sway angle a FAULT cycle reports [rad]: the classic observer's; 0 for the
    /// two-degree-of-freedom law, whose FAULT cycles have always reported none.
    pub fn fault_sway_angle(&self) -> f64 {
        match self {
            Law::Classic(c) => c.sway_angle(),
            Law::TwoDof(_) => 0.0,
        }
    }

    /// A cycle without a usable read (FAULT): the operator's path keeps its time
    /// (`TwoDof::advance_path`); the classic law has no path to carry.
    pub fn advance_path(
        &mut self,
        demand: f64,
        operator_speed: Option<f64>,
        read: (f64, Option<f64>),
        dt: f64,
    ) {
        match self {
            Law::Classic(_) => {}
            Law::TwoDof(t) => t.advance_path(demand, operator_speed, read, dt),
        }
    }

    /// Back to the power-on state.
    pub fn reset(&mut self) {
        match self {
            Law::Classic(c) => c.reset(),
            Law::TwoDof(t) => t.reset(),
        }
    }

    /// After an I/O gap the front carried through; `observer_blind`: the observer ran on
    /// the PLC's ramp alone for longer than the front trusts, and restarts from the
    /// measurements.
    pub fn interrupt(&mut self, observer_blind: bool) {
        match self {
            Law::Classic(c) => c.interrupt(),
            Law::TwoDof(t) => {
                if observer_blind {
                    t.restart_observer();
                }
                t.interrupt();
            }
        }
    }

    /// The position reading's coordinates moved by `offset` [m]: the two-degree-of-freedom
    /// law moves its path with them (`TwoDof::shift_coordinates`); the classic law's
    /// operator motion is left as it is.
    pub fn shift_coordinates(&mut self, offset: f64) {
        match self {
            Law::Classic(_) => {}
            Law::TwoDof(t) => t.shift_coordinates(offset),
        }
    }

    /// Whether a planned move is under way (not yet at rest at its end): a shift of the
    /// position's coordinates is then not the law's to follow (`TwoDof::shift_coordinates`).
    pub fn planned_move_running(&self) -> bool {
        match self {
            Law::Classic(_) => false,
            Law::TwoDof(t) => t.planned_move_running(),
        }
    }

    /// The authority envelope was left: the next entry into ACTIVE starts the path at the
    /// trolley (`TwoDof::reanchor`).
    pub fn reanchor(&mut self) {
        match self {
            Law::Classic(_) => {}
            Law::TwoDof(t) => t.reanchor(),
        }
    }
}
