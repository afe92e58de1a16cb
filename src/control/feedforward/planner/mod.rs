//! Target (positioning) mode: plans the feedforward acceleration command that moves the
//! trolley to a target position and leaves zero sway there.
//!
//! # The profile
//!
//! From the start state the command first releases the current command u0 to zero at the
//! jerk limit j (over |u0| / j). Then each speed change is two jerk-limited pulses at
//! a_ff = `feedforward_fraction` x max acceleration: total width P = |dV| / a_ff (a pulse
//! of width p has area a_ff p: a trapezoid with ramps a_ff / j, or a triangle of peak
//! sqrt(a_ff p j) when p < a_ff / j), split as p1 and P - p1, the second starting d after
//! the first:
//!
//! - speed change from the start to the cruise speed V: (p1, d) solved so that the model
//!   sway (phi, phi'/w) is zero at its end (which also cancels any initial sway);
//! - cruise at V;
//! - stop: (t2 = when it starts, d2, p3) solved so that (phi, phi'/w) = 0 and x = target
//!   with the trolley at rest.
//!
//! # The model (the controller's reference runs the same)
//!
//! The command drives [`LaggedTrolley`](super::drive_model::LaggedTrolley) (the nominal
//! first-order drive lag), whose step mean acceleration drives the
//! [`Oscillator`](crate::control::modal::Oscillator) phi'' + w^2 phi = -b a. The mode
//! (w, b, mu) comes from the caller's function of rope length, evaluated on the forecast
//! lo(t): a ramp from the current length toward the hoist target at the hoist speed
//! (constant when unknown); at every mode change `remode` keeps mu phi' continuous. See
//! `planner/prediction.rs` for the grid.
//!
//! # The solver
//!
//! Newton with a forward-difference Jacobian (0.01 s), at most 8 updates per solve,
//! converged when sqrt(phi^2 + (phi'/w)^2) < 1e-7 rad (1e-4 mrad) and, for the stop,
//! |x - target| < 1 mm. From rest without sway it starts from p = P/2, d = T/2, which is
//! then the solution (two equal pulses half a period apart cancel whatever the pulse shape
//! and lag). With sway to cancel it starts from the closed form of `planner/closed.rs`: with the
//! mode held, the model is linear time-invariant and its residual after all input is a sum
//! of transforms of the command pieces, so (p1, d) solve |Z - G(p1)| = |G(P - p1)| (a
//! scan and regula falsi) and d = -arg((Z - G(p1)) / G(P - p1)) / w. When no split cancels
//! the sway from the release end, the speed change starts later (up to a period, in T/32).
//! The stop's t2 comes from the exact rest position of the lagged trolley,
//! x_rest = x0 - lag^2 a0 - integral of u(t) (t + lag) dt, linear in t2: x = X0 + V t2.
//!
//! # Choosing V
//!
//! Two pulses of width P/2 fit half a period only if P/2 + a_ff / j < T/2: V is kept within
//! a_ff (T_min - 2 a_ff / j - 0.1 s) of 0 and of the start speed (T_min: the shortest
//! period on the forecast), and within the max speed. Candidates, the earliest end wins:
//! - the stop alone (cruise on at the current speed, then stop);
//! - the nominal route: the V for which the nominal move (p = P/2, d = T/2, the stop 0.25 s
//!   after the speed change) ends at the target, by bisection on the side of the speed
//!   range the position calls for (the rest position grows with V), corrected twice for
//!   what the solved speed change shifts; a move too short for the max speed gets a lower
//!   V, a target behind the trolley or too close in front a negative one;
//! - with sway to cancel (a replan during a speed change), a scan of V over the range,
//!   refined by bisection at the edge of feasibility.
//!
//! When none works and the trolley moves, the plan is a solved shaped stop and then a move
//! from rest (six pulses). [`Planner::replan`] also tries keeping the running plan's speed
//! change and solving the stop again, and finishing the running plan before a new move.
//! A plan that cannot be solved is an error ([`PlanError`]); [`Planner::shaped_stop`] then
//! brings the trolley to rest with zero sway where it can, and always returns a plan.
//!
//! # Where things are
//!
//! - `planner/mod.rs`: this overview, [`Planner`] with [`Planner::new`] and [`Planner::plan`],
//!   the public constants and re-exports;
//! - `planner/settings.rs`: [`PlannerSettings`] and [`PlanLimits`], their validation;
//! - `planner/start.rs`: [`PlanStart`] and [`HoistForecast`], the input checks;
//! - `planner/error.rs`: [`PlanError`];
//! - `planner/layout.rs`: the start as the solves see it, the timings of both speed changes,
//!   the pulses and plans they make, the exact rest position and the residue;
//! - `planner/route.rs`: one move from the start: the speed range, the hold, choosing V (the
//!   stop alone, the nominal route by position, the scan);
//! - `planner/stop.rs`: the stop's start t2 and its closed-form pair, and
//!   [`Planner::shaped_stop`];
//! - `planner/refine.rs`: Newton on the simulated models from the closed-form layout;
//! - `planner/finish.rs`: the prediction recorded in a plan and the final checks;
//! - `planner/sequence.rs`: a first motion to rest and then a fresh move (stop-then-move);
//! - `planner/replan.rs`: [`Planner::replan`] and its candidates;
//! - `planner/robust.rs`: the frequency-robust variants of a move;
//! - `planner/closed.rs`, `planner/newton.rs`, `planner/prediction.rs`: the closed form, the
//!   Newton solver and the forecast grid; `planner/plan.rs`: [`Plan`] and [`Pulse`].
//! - `planner/tests.rs`: the replay helpers and the check on the nonlinear model;
//!   `planner/tests/`: the unit tests against the planner's own models, by subject.

mod closed;
mod error;
mod finish;
mod layout;
mod newton;
pub mod plan;
pub(crate) mod prediction;
mod refine;
mod replan;
mod robust;
mod route;
mod sequence;
mod settings;
mod start;
mod stop;

#[cfg(test)]
mod tests;

use crate::control::settings::SettingError;
use crate::model::SwayMode;

pub use error::PlanError;
pub use plan::{Plan, PlanKind, Pulse, MAX_PULSES};
use prediction::Grid;
pub use settings::{PlanLimits, PlannerSettings};
pub use start::{HoistForecast, HoistPiece, HoistProfile, PlanStart, MAX_HOIST_PIECES};

/// Most Newton updates of one solve (a pulse pair).
pub const MAX_NEWTON_ITERATIONS: u32 = newton::MAX_ITERATIONS;
/// Most Newton updates a plan reports ([`Plan::iterations`]): a stop, then a speed change,
/// a stop and the frequency-robust solve of the whole move (the stop-then-move fallback).
pub const MAX_PLAN_ITERATIONS: u32 = 3 * MAX_NEWTON_ITERATIONS + robust::MAX_ITERATIONS;

/// Sway residual below which a speed change counts as shaped [rad] (1e-4 mrad).
pub const SWAY_TOLERANCE: f64 = 1e-7;
/// Position residual below which the stop counts as on target [m].
pub const POSITION_TOLERANCE: f64 = 1e-3;
/// At rest within [`POSITION_TOLERANCE`] of the target with less sway than this [rad], a
/// plan is a [`PlanKind::Hold`]: two pulses small enough for such a move cannot cancel it,
/// the feedback damps it.
pub const HOLD_SWAY: f64 = 1e-4;
/// Evaluation margin after the last corner, on top of the lag settling [s].
const EVAL_MARGIN: f64 = 0.1;
/// Longest plan [s]; a longer one is refused.
const MAX_DURATION: f64 = 3600.0;
/// Widths below this (in seconds at a_ff) are no pulse.
const EMPTY: f64 = 1e-9;

/// The target-mode planner. Holds the settings and a work area sized at construction, so
/// planning allocates nothing.
#[derive(Debug, Clone)]
pub struct Planner {
    settings: PlannerSettings,
    limits: PlanLimits,
    grid: Grid,
    /// The same forecast at w (1 + r) and w (1 - r) (r = frequency_robustness), built
    /// with `grid` by a fresh plan (`robust_ready`) when the robustness is on.
    detuned: [Grid; 2],
    robust_ready: bool,
    /// Whether a robust move may cost time over the plain one (when
    /// `frequency_robustness` > 0): the caller's choice per plan, see
    /// [`Planner::set_robust_moves`].
    robust_moves: bool,
}

impl Planner {
    /// A planner with these settings and limits (validated; the error names the key).
    pub fn new(settings: PlannerSettings, limits: PlanLimits) -> Result<Self, SettingError> {
        settings.validate()?;
        limits.validate()?;
        Ok(Self {
            settings,
            limits,
            grid: Grid::new(settings.step, settings.drive_lag),
            detuned: [
                Grid::new(settings.step, settings.drive_lag),
                Grid::new(settings.step, settings.drive_lag),
            ],
            robust_ready: false,
            robust_moves: true,
        })
    }

    /// Whether the next plans are made insensitive to a frequency error at a price in time
    /// (on by default; only with `frequency_robustness` > 0). Off, a robust move is taken
    /// only where it ends no later than the plain one. The controller turns it off while a
    /// sway sensor is read: its feedback takes the model's error out, and the plain move is
    /// up to 0.3 periods quicker.
    pub fn set_robust_moves(&mut self, on: bool) {
        self.robust_moves = on;
    }

    /// The settings in use.
    pub fn settings(&self) -> &PlannerSettings {
        &self.settings
    }

    /// The limits in use.
    pub fn limits(&self) -> &PlanLimits {
        &self.limits
    }

    /// Plans the move from `start` to `target` [m]. `mode` gives the sway mode at a rope
    /// length; it is called at the start and end lengths and once per 0.1 s of hoisting.
    ///
    /// When no speed change + stop reaches the target with the sway cancelled (a target
    /// change while a speed change's sway is large), and the trolley is moving: a shaped
    /// stop (solved, see [`Planner::shaped_stop`]) and then a move from rest.
    pub fn plan(
        &mut self,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> SwayMode,
    ) -> Result<Plan, PlanError> {
        match self.plan_single_move(start, target, mode) {
            Ok(plan) => Ok(plan),
            Err(e @ (PlanError::Infeasible { .. } | PlanError::NotConverged { .. })) => {
                self.stop_then_move(start, target, mode).map_err(|_| e)
            }
            Err(e) => Err(e),
        }
    }
}
