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
//! The command drives [`LaggedTrolley`] (the nominal first-order drive lag), whose step
//! mean acceleration drives the [`Oscillator`] phi'' + w^2 phi = -b a. The mode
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

mod closed;
mod newton;
pub mod plan;
pub(crate) mod prediction;
mod robust;

#[cfg(test)]
mod tests;

use thiserror::Error;

use super::drive_model::LaggedTrolley;
use super::modal::{ModeParams, Oscillator};
use super::settings::{Limits, SettingError};

pub use plan::{Plan, PlanKind, Pulse, MAX_PULSES};
use prediction::{Grid, SimState};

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
/// Nominal time between the end of the speed change and the start of the stop [s].
const CRUISE_GAP: f64 = 0.25;
/// Smallest gap kept between the two pulses of a speed change in the speed limit [s].
const PULSE_GAP: f64 = 0.05;
/// Evaluation margin after the last corner, on top of the lag settling [s].
const EVAL_MARGIN: f64 = 0.1;
/// Longest plan [s]; a longer one is refused.
const MAX_DURATION: f64 = 3600.0;

/// Why no plan was made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// An input (start state, target, hoist forecast) was NaN, infinite or out of its
    /// domain.
    #[error("planner input {name} is unusable: {value}")]
    InvalidInput { name: &'static str, value: f64 },
    /// The target is outside the configured travel limits (the caller refuses it).
    #[error("target {target} m is outside the travel limits [{min}, {max}] m")]
    TargetOutOfRange { target: f64, min: f64, max: f64 },
    /// The mode function returned a mode that is not finite and positive.
    #[error("no usable sway mode at rope length {rope_length} m")]
    InvalidMode { rope_length: f64 },
    /// No two-pulse profile satisfies the limits.
    #[error("no feasible plan: {reason}")]
    Infeasible { reason: &'static str },
    /// Newton did not reach the tolerance within its iteration bound.
    #[error(
        "{phase} did not converge in {iterations} iterations (sway residual {sway:e} rad, \
         position residual {position:e} m)"
    )]
    NotConverged {
        phase: &'static str,
        iterations: u32,
        sway: f64,
        position: f64,
    },
}

/// Planner settings. There is no `[controller.planner]` section: the two-DOF law builds
/// these from `controller.drive_lag` and `[controller.positioning]` (travel limits,
/// frequency robustness); the pulse level and the grid step are fixed in code. Errors
/// name the setting each value comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerSettings {
    /// Pulse level as a fraction of the max acceleration, in (0, 1]: a_ff = 0.9 x 0.5 =
    /// 0.45 m/s^2 leaves the feedback headroom (at 1.0 the hardest case overshot).
    pub feedforward_fraction: f64,
    /// Nominal drive lag time constant the prediction uses [s], in [0, 2].
    pub drive_lag: f64,
    /// Prediction grid step [s], in [0.001, 0.1]. The models are exact for held inputs;
    /// the step only limits how finely the lag's transients drive the sway model.
    pub step: f64,
    /// Lowest allowed target position [m]; `None`: no limit.
    pub travel_min: Option<f64>,
    /// Highest allowed target position [m]; `None`: no limit.
    pub travel_max: Option<f64>,
    /// Relative sway-frequency error r the move is made insensitive to, in [0, 0.1]:
    /// besides zero sway at the model frequency w, a move from rest also leaves the same
    /// sway at w (1 + r) as at w (1 - r) (its residual is stationary in the frequency), so
    /// the residual of a frequency error grows with its square instead of linearly (see
    /// `planner/robust.rs`). 0: off.
    pub frequency_robustness: f64,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            feedforward_fraction: 0.9,
            drive_lag: 0.1,
            step: 0.025,
            travel_min: None,
            travel_max: None,
            frequency_robustness: 0.0,
        }
    }
}

fn setting_err(key: &'static str, requirement: &'static str, value: f64) -> SettingError {
    SettingError {
        key,
        requirement,
        value: value.to_string(),
    }
}

impl PlannerSettings {
    /// Checks every value; the error names the setting it comes from.
    pub fn validate(&self) -> Result<(), SettingError> {
        let f = self.feedforward_fraction;
        if !(f.is_finite() && f > 0.0 && f <= 1.0) {
            return Err(setting_err(
                "planner.feedforward_fraction (fixed in code)",
                "in (0, 1]",
                f,
            ));
        }
        if !(self.drive_lag.is_finite() && (0.0..=2.0).contains(&self.drive_lag)) {
            return Err(setting_err(
                "controller.drive_lag",
                "in [0, 2] s",
                self.drive_lag,
            ));
        }
        if !(self.step.is_finite() && (0.001..=0.1).contains(&self.step)) {
            return Err(setting_err(
                "planner.step (fixed in code)",
                "in [0.001, 0.1] s",
                self.step,
            ));
        }
        for (key, v) in [
            ("controller.positioning.travel_min", self.travel_min),
            ("controller.positioning.travel_max", self.travel_max),
        ] {
            if let Some(v) = v {
                if !v.is_finite() {
                    return Err(setting_err(key, "a finite number", v));
                }
            }
        }
        let r = self.frequency_robustness;
        if !(r.is_finite() && (0.0..=0.1).contains(&r)) {
            return Err(setting_err(
                "controller.positioning.frequency_robustness",
                "in [0, 0.1]",
                r,
            ));
        }
        if let (Some(lo), Some(hi)) = (self.travel_min, self.travel_max) {
            if hi <= lo {
                return Err(setting_err(
                    "controller.positioning.travel_max",
                    "greater than controller.positioning.travel_min",
                    hi,
                ));
            }
        }
        Ok(())
    }
}

/// The command limits the plan respects (normally `controller.limits`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanLimits {
    /// |u| <= max_acceleration [m/s^2].
    pub max_acceleration: f64,
    /// |du/dt| <= max_jerk [m/s^3].
    pub max_jerk: f64,
    /// |v| <= max_speed at cruise [m/s].
    pub max_speed: f64,
}

impl Default for PlanLimits {
    /// The design crane: 0.5 m/s^2, 4 m/s^3, 3 m/s.
    fn default() -> Self {
        Self {
            max_acceleration: 0.5,
            max_jerk: 4.0,
            max_speed: 3.0,
        }
    }
}

impl From<&Limits> for PlanLimits {
    fn from(l: &Limits) -> Self {
        Self {
            max_acceleration: l.max_acceleration,
            max_jerk: l.max_jerk,
            max_speed: l.max_speed,
        }
    }
}

impl PlanLimits {
    fn validate(&self) -> Result<(), SettingError> {
        for (key, v) in [
            ("controller.limits.max_acceleration", self.max_acceleration),
            ("controller.limits.max_jerk", self.max_jerk),
            ("controller.limits.max_speed", self.max_speed),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(setting_err(key, "a finite number > 0", v));
            }
        }
        Ok(())
    }
}

/// Where the hoist is going: the forecast of the rope length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoistForecast {
    /// Target (unstretched) rope length [m].
    pub target: f64,
    /// Hoist speed toward it, magnitude [m/s].
    pub speed: f64,
}

impl HoistForecast {
    /// The rope length `t` [s] after it was `from` [m]: toward the target at the speed,
    /// held there once reached.
    pub fn length_after(&self, from: f64, t: f64) -> f64 {
        let span = self.target - from;
        from + (self.speed * t).min(span.abs()).copysign(span)
    }
}

/// The state a plan starts from (t = 0 of the plan).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStart {
    /// Trolley position, velocity and drive acceleration (the model behind the lag).
    pub trolley: LaggedTrolley,
    /// The acceleration command being sent now [m/s^2]; the plan ramps it to zero at the
    /// jerk limit first.
    pub command: f64,
    /// Model sway now (phi, phi') [rad, rad/s]; the plan cancels it.
    pub sway: Oscillator,
    /// Rope (unstretched cable) length now [m].
    pub rope_length: f64,
    /// Where the hoist is going; `None`: the length stays.
    pub hoist: Option<HoistForecast>,
}

impl PlanStart {
    /// At rest at `x`, no sway, rope length `lo`, no hoisting.
    pub fn at_rest(x: f64, lo: f64) -> Self {
        Self {
            trolley: LaggedTrolley::at_rest(x),
            command: 0.0,
            sway: Oscillator::REST,
            rope_length: lo,
            hoist: None,
        }
    }

    fn validate(&self) -> Result<(), PlanError> {
        let bad = |name, value: f64| Err(PlanError::InvalidInput { name, value });
        for (name, v) in [
            ("trolley position", self.trolley.x),
            ("trolley velocity", self.trolley.v),
            ("trolley acceleration", self.trolley.a),
            ("command", self.command),
            ("sway angle", self.sway.phi),
            ("sway rate", self.sway.rate),
        ] {
            if !v.is_finite() {
                return bad(name, v);
            }
        }
        if !(self.rope_length.is_finite() && self.rope_length > 0.0) {
            return bad("rope length", self.rope_length);
        }
        if let Some(h) = self.hoist {
            if !(h.target.is_finite() && h.target > 0.0) {
                return bad("hoist target", h.target);
            }
            if !(h.speed.is_finite() && h.speed >= 0.0) {
                return bad("hoist speed", h.speed);
            }
        }
        Ok(())
    }
}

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

/// What every solve works from: the start as simulation state and as the release plan.
#[derive(Debug, Clone, Copy)]
struct Base {
    state: SimState,
    release: Plan,
    /// Speed the trolley settles to with no more command after the release [m/s]:
    /// v0 + lag a0 + u0 t_r / 2.
    v_eff: f64,
    /// End of the release ramp, the earliest pulse start [s].
    t_r: f64,
}

/// Both speed changes of a move: to the cruise speed (A, may be empty) and the stop (D).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Moves {
    /// Cruise speed [m/s].
    v: f64,
    /// A: sign, total width P [s], first pulse start, first width, second pulse delay.
    sa: f64,
    pa: f64,
    s1: f64,
    p1: f64,
    d: f64,
    /// D: sign, total width, start t2, first width p3, second pulse delay d2.
    sd: f64,
    pd: f64,
    t2: f64,
    p3: f64,
    d2: f64,
}

/// The residue a pulse pair must cancel (see `closed.rs`): transform, origin, frequency.
#[derive(Debug, Clone, Copy)]
struct Residue {
    y: closed::C,
    t0: f64,
    omega: f64,
}

/// Widths below this (in seconds at a_ff) are no pulse.
const EMPTY: f64 = 1e-9;
/// Residue |Y| (relative to a_ff / w, the scale of a pulse's transform) above which the
/// scan route is tried as well: sway left from a speed change under way.
const RESIDUE_SCAN: f64 = 0.02;
/// A stop pair narrower than this [s] may fall back to the symmetric start values.
const SMALL_STOP: f64 = 1.0;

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

    fn a_ff(&self) -> f64 {
        self.settings.feedforward_fraction * self.limits.max_acceleration
    }

    fn lag(&self) -> f64 {
        self.settings.drive_lag
    }

    /// Ramp time of a full pulse, a_ff / j [s].
    fn ramp(&self) -> f64 {
        self.a_ff() / self.limits.max_jerk
    }

    fn pulse(&self, start: f64, sign: f64, width: f64) -> Pulse {
        Pulse::jerk_limited(start, sign, self.a_ff(), self.limits.max_jerk, width)
    }

    /// Duration of a jerk-limited pulse of width `p` at a_ff.
    fn dur(&self, p: f64) -> f64 {
        self.pulse(0.0, 1.0, p).duration()
    }

    fn pair(&self, start: f64, sign: f64, total: f64, p1: f64, d: f64) -> [Pulse; 2] {
        [
            self.pulse(start, sign, p1),
            self.pulse(start + d, sign, total - p1),
        ]
    }

    fn with_pulses(&self, base: &Plan, pulses: &[Pulse]) -> Plan {
        let mut plan = *base;
        let mut all = [Pulse::default(); MAX_PULSES];
        let existing = plan.pulses().len();
        all[..existing].copy_from_slice(plan.pulses());
        let n = (existing + pulses.len()).min(MAX_PULSES);
        all[existing..n].copy_from_slice(&pulses[..n - existing]);
        plan.set_pulses(&all[..n]);
        plan
    }

    fn plan_a(&self, b: &Base, m: &Moves) -> Plan {
        if m.pa < EMPTY {
            return b.release;
        }
        self.with_pulses(&b.release, &self.pair(m.s1, m.sa, m.pa, m.p1, m.d))
    }

    fn plan_full(&self, b: &Base, m: &Moves) -> Plan {
        let a = self.plan_a(b, m);
        if m.pd < EMPTY {
            return a;
        }
        self.with_pulses(&a, &self.pair(m.t2, m.sd, m.pd, m.p3, m.d2))
    }

    /// End of the speed change to cruise (of its command) [s].
    fn end_a(&self, b: &Base, m: &Moves) -> f64 {
        if m.pa < EMPTY {
            b.t_r
        } else {
            m.s1 + m.d + self.dur(m.pa - m.p1)
        }
    }

    /// End of the stop's command [s].
    fn end_d(&self, b: &Base, m: &Moves) -> f64 {
        if m.pd < EMPTY {
            self.end_a(b, m)
        } else {
            m.t2 + m.d2 + self.dur(m.pd - m.p3)
        }
    }

    fn base(&self, start: &PlanStart) -> Base {
        let release = Plan::releasing(
            start.command,
            self.limits.max_jerk,
            self.limits.max_acceleration,
        );
        let (u0, t_r) = release.release();
        Base {
            state: self.grid.start_state(start.trolley, start.sway),
            release,
            v_eff: start.trolley.v + self.lag() * start.trolley.a + 0.5 * u0 * t_r,
            t_r,
        }
    }

    /// Exact rest position of the lagged trolley under `plan` when the plan brings the speed
    /// to zero: with a' = (u - a) / lag and v0 + lag a0 + integral u = 0,
    /// x_rest = x0 - lag^2 a0 - integral of u(t) (t + lag) over t >= 0.
    fn rest_position(&self, start: &PlanStart, plan: &Plan) -> f64 {
        let lag = self.lag();
        let (m0, m1) = plan.moments();
        start.trolley.x - lag * lag * start.trolley.a - (m1 + lag * m0)
    }

    fn half_period(&self, t: f64) -> f64 {
        0.5 * self.grid.mode_at(t).period()
    }

    /// Half the period expected while a pulse pair of total width `p` starting at `t0` runs.
    fn pair_half_period(&self, t0: f64, p: f64) -> f64 {
        let first = self.half_period(t0);
        self.half_period(t0 + 0.5 * (first + 0.5 * p))
    }

    /// What the pulses still to come must cancel: the transform Y (see `closed.rs`) of the
    /// motion `without` them, simulated from `from` to the grid point at or after `t_mid`
    /// (and after `without` has ended), with the mode there.
    fn residue(&self, without: &Plan, from: SimState, t_mid: f64) -> Residue {
        let t_mid = t_mid.max(without.duration());
        let k = self.grid.ceil_k(t_mid).max(from.k);
        let (s, _) = self.grid.run(without, from, k, None);
        let t0 = k as f64 * self.grid.h;
        let mode = self.grid.mode_at(t0);
        Residue {
            y: closed::target_transform(
                s.osc.phi,
                s.osc.rate,
                s.trolley.a,
                mode.omega,
                mode.coupling,
                self.lag(),
            ),
            t0,
            omega: mode.omega,
        }
    }

    fn shape(&self, sign: f64, total: f64, omega: f64, empty_first_ok: bool) -> closed::PairShape {
        closed::PairShape {
            sign,
            level: self.a_ff(),
            jerk: self.limits.max_jerk,
            total,
            omega,
            empty_first_ok,
        }
    }

    /// The speed change's pair from the start's residue: at the release end or up to a
    /// period later; `None` when no (non-degenerate) pair of this total width cancels it.
    fn a_pair(&self, b: &Base, r: &Residue, sa: f64, pa: f64) -> Option<closed::Pair> {
        // Roots at an edge (a pulse almost empty) are badly conditioned for Newton: a
        // delayed start with a proper split is preferred (a replan that simply continues
        // the previous speed change is `Planner::replan`'s business).
        self.shape(sa, pa, r.omega, false)
            .solve(r.y, r.t0, b.t_r, true)
            .filter(|p| !p.degenerate)
    }

    /// Simulation state at the end of the speed change to cruise (grid point at or before
    /// it), where the stop's simulations start.
    fn snapshot(&self, b: &Base, m: &Moves, plan_a: &Plan) -> SimState {
        let k = self.grid.floor_k(self.end_a(b, m));
        if k == 0 {
            return b.state;
        }
        let (s, snap) = self.grid.run(plan_a, b.state, k, Some(k));
        snap.unwrap_or(s)
    }

    /// t2 putting the rest position on `target`, for the stop pair (p3, d2) after `plan_a`
    /// (the rest position is linear in t2: x = X0 + V t2).
    fn t2_for(&self, start: &PlanStart, plan_a: &Plan, m: &Moves, target: f64) -> f64 {
        let at0 = self.with_pulses(plan_a, &self.pair(0.0, m.sd, m.pd, m.p3, m.d2));
        let x0 = self.rest_position(start, &at0);
        (target - x0) / m.v
    }

    /// The nominal move at cruise speed `v` (p = P/2, d = T/2, the stop CRUISE_GAP after
    /// the speed change) and its rest position.
    fn nominal(&self, start: &PlanStart, b: &Base, v: f64) -> (Moves, f64) {
        let a_ff = self.a_ff();
        let dv = v - b.v_eff;
        let pa = dv.abs() / a_ff;
        let mut m = Moves {
            v,
            sa: dv.signum(),
            pa,
            s1: b.t_r,
            p1: 0.5 * pa,
            d: self.pair_half_period(b.t_r, pa),
            sd: -v.signum(),
            pd: v.abs() / a_ff,
            t2: 0.0,
            p3: 0.0,
            d2: 0.0,
        };
        m.t2 = self.end_a(b, &m) + CRUISE_GAP;
        m.p3 = 0.5 * m.pd;
        m.d2 = self.pair_half_period(m.t2, m.pd);
        let x = self.rest_position(start, &self.plan_full(b, &m));
        (m, x)
    }

    /// The cruise speed on the side (lo, hi) of the speed range for which the nominal move
    /// ends at the target (bisection: the rest position grows with V on each side), or the
    /// end of the side with a cruise when the target is beyond it. `shift`: a correction of
    /// the nominal rest position (from the solved speed change).
    fn cruise_speed(
        &self,
        start: &PlanStart,
        b: &Base,
        target: f64,
        (lo, hi): (f64, f64),
        shift: f64,
    ) -> Option<f64> {
        let g = |v: f64| target - (self.nominal(start, b, v).1 + shift);
        if hi > 0.0 && g(hi) >= 0.0 {
            return Some(hi);
        }
        if lo < 0.0 && g(lo) <= 0.0 {
            return Some(lo);
        }
        let (mut a, mut c) = (lo, hi);
        if !(g(a) > 0.0 && g(c) < 0.0) {
            return None;
        }
        for _ in 0..50 {
            let m = 0.5 * (a + c);
            if g(m) > 0.0 {
                a = m;
            } else {
                c = m;
            }
            if c - a < 1e-7 {
                break;
            }
        }
        Some(0.5 * (a + c))
    }

    /// The layout at cruise speed `v`: the speed change's pair in closed form from the
    /// start's residue `r`, a symmetric stop after it (the speed change leaves no sway),
    /// t2 from the rest position. `None` when no pair cancels the start sway at this
    /// speed change; otherwise the moves and whether the stop starts after the speed
    /// change (the layout is feasible).
    fn quick(
        &self,
        start: &PlanStart,
        b: &Base,
        r: &Residue,
        target: f64,
        v: f64,
    ) -> Option<(Moves, bool)> {
        let (mut m, _) = self.nominal(start, b, v);
        if m.pa >= EMPTY {
            let p = self.a_pair(b, r, m.sa, m.pa)?;
            m.s1 = p.start;
            m.p1 = p.p1;
            m.d = p.d;
        }
        let plan_a = self.plan_a(b, &m);
        if m.pd < EMPTY {
            let on_target =
                (self.rest_position(start, &plan_a) - target).abs() < POSITION_TOLERANCE;
            return Some((m, on_target));
        }
        let end_a = self.end_a(b, &m);
        m.p3 = 0.5 * m.pd;
        m.d2 = self.pair_half_period(end_a, m.pd);
        for _ in 0..2 {
            m.t2 = self.t2_for(start, &plan_a, &m, target);
            m.d2 = self.pair_half_period(m.t2.max(end_a), m.pd);
        }
        m.t2 = self.t2_for(start, &plan_a, &m, target);
        // A stop that would have to start a fraction of a millimetre of travel too early
        // starts on time instead.
        let slack = 0.5 * POSITION_TOLERANCE / m.v.abs();
        let ok = m.t2 >= end_a - slack && m.t2 <= MAX_DURATION;
        if ok {
            m.t2 = m.t2.max(end_a);
        }
        Some((m, ok))
    }

    /// The stop (t2, p3, d2) after the speed change of `m` (plan `plan_a`, simulation from
    /// `from`): the closed-form pair for the sway actually left, t2 from the rest position,
    /// iterated. `None` when the stop would have to start before the speed change ends or
    /// no pair cancels the sway (a small stop falls back to the symmetric pair).
    fn full_stop(
        &self,
        start: &PlanStart,
        b: &Base,
        target: f64,
        mut m: Moves,
        plan_a: &Plan,
        from: SimState,
    ) -> Option<Moves> {
        let end_a = self.end_a(b, &m);
        let slack = 0.5 * POSITION_TOLERANCE / m.v.abs();
        // t2 for the current (p3, d2), if the stop can start then.
        let place = |m: &mut Moves| {
            let t2 = self.t2_for(start, plan_a, m, target);
            let ok = t2 >= end_a - slack && t2 <= MAX_DURATION;
            m.t2 = t2.max(end_a);
            ok
        };
        let mut good: Option<Moves> = None;
        let mut last_move = f64::INFINITY;
        for _ in 0..3 {
            let before = m.t2;
            if !place(&mut m) {
                break;
            }
            // The sway and the position are coupled through t2: stop iterating when t2
            // does not settle (Newton handles the coupling from the last good values).
            if good.is_some() {
                let moved = (m.t2 - before).abs();
                if moved > 0.5 * last_move {
                    break;
                }
                last_move = moved;
            }
            let t_mid = m.t2 + 0.5 * self.half_period(m.t2) + 0.25 * m.pd;
            let r = self.residue(plan_a, from, t_mid);
            match self
                .shape(m.sd, m.pd, r.omega, false)
                .solve(r.y, r.t0, m.t2, false)
            {
                Some(p) if !p.degenerate => {
                    m.p3 = p.p1;
                    m.d2 = p.d;
                    let mut placed = m;
                    if place(&mut placed) {
                        good = Some(placed);
                    }
                }
                // A small stop (the speed change ends near the target) may find no root
                // for the little sway left: symmetric, Newton does the rest.
                None if m.pd < SMALL_STOP && good.is_none() => {
                    m.p3 = 0.5 * m.pd;
                    m.d2 = self.pair_half_period(m.t2, m.pd);
                    let mut placed = m;
                    if place(&mut placed) {
                        good = Some(placed);
                    }
                    break;
                }
                // Iterating moved t2 where no pair fits: keep the last one that did.
                _ => break,
            }
        }
        good
    }

    /// The nominal route: the cruise speed for which the nominal move ends at the target
    /// (on the side of the speed range the position calls for), corrected for what the
    /// solved speed change does to the position.
    fn by_position(
        &self,
        start: &PlanStart,
        b: &Base,
        r: &Residue,
        target: f64,
        (lo, hi): (f64, f64),
    ) -> Option<Moves> {
        let ve = b.v_eff;
        let eps = 1e-6;
        let side = if ve.abs() < 1e-6 {
            (lo, hi)
        } else {
            // Beyond where stopping right away ends: faster; short of it: slower.
            let beyond = (target - self.nominal(start, b, ve).1) * ve.signum() >= 0.0;
            if beyond == (ve > 0.0) {
                ((ve + eps).min(hi), hi)
            } else {
                (lo, (ve - eps).max(lo))
            }
        };
        if side.0 >= side.1 {
            return None;
        }
        let mut shift = 0.0;
        for _ in 0..3 {
            let v = self.cruise_speed(start, b, target, side, shift)?;
            let (m, ok) = self.quick(start, b, r, target, v)?;
            if ok {
                return Some(m);
            }
            // Where the solved speed change puts the rest position (stop CRUISE_GAP after
            // it) against the nominal.
            let end_a = self.end_a(b, &m);
            let x_gap = target - v * (m.t2 - end_a - CRUISE_GAP);
            let delta = x_gap - self.nominal(start, b, v).1;
            if !(delta.is_finite() && (delta - shift).abs() > 1e-6) {
                return None;
            }
            shift = delta;
        }
        None
    }

    /// The scan route (a replan while the sway of a speed change is large): cruise speeds
    /// across the whole range, the earliest feasible end kept, then bisection toward the
    /// neighbouring infeasible speeds (the best lies at the feasibility edge).
    fn by_scan(
        &self,
        start: &PlanStart,
        b: &Base,
        r: &Residue,
        target: f64,
        (lo, hi): (f64, f64),
    ) -> Option<Moves> {
        const N: usize = 12;
        let eval = |v: f64| match self.quick(start, b, r, target, v) {
            Some((m, true)) if m.pd >= EMPTY => Some(m),
            _ => None,
        };
        let vs: [f64; N + 1] = std::array::from_fn(|i| lo + (hi - lo) * i as f64 / N as f64);
        let ms: [Option<Moves>; N + 1] = std::array::from_fn(|i| eval(vs[i]));
        let mut best: Option<(usize, Moves)> = None;
        for (i, m) in ms.iter().enumerate() {
            if let Some(m) = m {
                if best.is_none_or(|(_, bm)| self.end_d(b, m) < self.end_d(b, &bm)) {
                    best = Some((i, *m));
                }
            }
        }
        let (i, mut bm) = best?;
        for j in [i.wrapping_sub(1), i + 1] {
            if j > N || ms[j].is_some() {
                continue;
            }
            let (mut good, mut bad) = (vs[i], vs[j]);
            for _ in 0..8 {
                let mid = 0.5 * (good + bad);
                match eval(mid) {
                    Some(m) => {
                        good = mid;
                        if self.end_d(b, &m) < self.end_d(b, &bm) {
                            bm = m;
                        }
                    }
                    None => bad = mid,
                }
            }
        }
        Some(bm)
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
        mode: &dyn Fn(f64) -> ModeParams,
    ) -> Result<Plan, PlanError> {
        match self.plan_direct(start, target, mode) {
            Ok(plan) => Ok(plan),
            Err(e @ (PlanError::Infeasible { .. } | PlanError::NotConverged { .. })) => {
                self.stop_then_go(start, target, mode).map_err(|_| e)
            }
            Err(e) => Err(e),
        }
    }

    fn stop_then_go(
        &mut self,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> ModeParams,
    ) -> Result<Plan, PlanError> {
        let moving = (start.trolley.v + self.lag() * start.trolley.a).abs() > 1e-3;
        let stop = self.shaped_stop(start, mode);
        if !moving || stop.kind() != PlanKind::ShapedStop {
            return Err(PlanError::Infeasible {
                reason: "no shaped stop to start from",
            });
        }
        let iterations = stop.iterations();
        self.concat(start, stop, iterations, target, mode)
    }

    /// `first` (ending at rest) from `start`, then a fresh move from where it ends to
    /// `target`; the prediction is of the whole. `first_iterations`: the Newton updates that
    /// made `first` (0 when it is the previous plan's rest).
    fn concat(
        &mut self,
        start: &PlanStart,
        first: Plan,
        first_iterations: u32,
        target: f64,
        mode: &dyn Fn(f64) -> ModeParams,
    ) -> Result<Plan, PlanError> {
        let not_now = PlanError::Infeasible {
            reason: "too many pulses to finish the previous motion first",
        };
        if first.pulses().len() + 4 > MAX_PULSES {
            return Err(not_now);
        }
        let hoist = start.hoist.map(|h| (h.target, h.speed));
        self.grid.build(start.rope_length, hoist, mode)?;
        let state = self.grid.start_state(start.trolley, start.sway);
        let k_end = self
            .grid
            .ceil_k(first.duration() + 10.0 * self.lag() + EVAL_MARGIN);
        let t_end = k_end as f64 * self.grid.h;
        let (at_end, _) = self.grid.run(&first, state, k_end, None);
        let then = PlanStart {
            trolley: at_end.trolley,
            command: 0.0,
            sway: at_end.osc,
            rope_length: self.grid.length_at(t_end),
            hoist: start.hoist,
        };
        let next = self.plan_direct(&then, target, mode)?;
        let mut pulses = [Pulse::default(); MAX_PULSES];
        let n = first.pulses().len();
        pulses[..n].copy_from_slice(first.pulses());
        for (i, p) in next.pulses().iter().enumerate() {
            pulses[n + i] = Pulse {
                start: p.start + t_end,
                ..*p
            };
        }
        let mut plan = first;
        plan.set_pulses(&pulses[..n + next.pulses().len()]);
        plan.stop_from = n + next.stop_from;
        // The prediction of the whole, from now.
        self.grid.build(start.rope_length, hoist, mode)?;
        let b = Base {
            state,
            release: first,
            v_eff: 0.0,
            t_r: 0.0,
        };
        let plan = self.finish(
            &b,
            plan,
            PlanKind::Target,
            next.cruise_speed(),
            first_iterations + next.iterations(),
        );
        // A held second part keeps the sway the first leaves (at most HOLD_SWAY).
        let limit = if next.kind() == PlanKind::Hold {
            HOLD_SWAY
        } else {
            2.0 * SWAY_TOLERANCE
        };
        self.accept_within(plan, target, limit)
    }

    fn plan_direct(
        &mut self,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> ModeParams,
    ) -> Result<Plan, PlanError> {
        start.validate()?;
        if !target.is_finite() {
            return Err(PlanError::InvalidInput {
                name: "target position",
                value: target,
            });
        }
        let (min, max) = (
            self.settings.travel_min.unwrap_or(f64::NEG_INFINITY),
            self.settings.travel_max.unwrap_or(f64::INFINITY),
        );
        if target < min || target > max {
            return Err(PlanError::TargetOutOfRange { target, min, max });
        }
        self.grid.build(
            start.rope_length,
            start.hoist.map(|h| (h.target, h.speed)),
            mode,
        )?;
        self.build_detuned(start, mode);
        let b = self.base(start);
        // At rest on the target: nothing to plan (a little sway left is the feedback's).
        let amplitude = start.sway.amplitude(self.grid.mode_at(0.0).omega);
        if b.v_eff.abs() < 1e-6 && amplitude < HOLD_SWAY {
            let x = self.rest_position(start, &b.release);
            if (x - target).abs() < POSITION_TOLERANCE {
                return Ok(self.finish(&b, b.release, PlanKind::Hold, 0.0, 0));
            }
        }

        // Speed range: two pulses of P/2 must fit in half a period.
        let fit = self.a_ff() * (self.grid.min_period - 2.0 * self.ramp() - 2.0 * PULSE_GAP);
        if fit.is_nan() || fit <= 0.0 {
            return Err(PlanError::Infeasible {
                reason: "the sway period is too short for two pulses at this jerk limit",
            });
        }
        let vm = self.limits.max_speed.min(fit);
        let range = ((-vm).max(b.v_eff - fit), vm.min(b.v_eff + fit));
        if range.0 > range.1 {
            return Err(PlanError::Infeasible {
                reason: "the trolley is too fast to stop with two pulses at this rope length",
            });
        }
        let ve = b.v_eff;
        let t_mid = b.t_r + 0.5 * self.half_period(b.t_r);
        let r = self.residue(&b.release, b.state, t_mid);

        // Candidates: the stop alone (cruise on at the current speed, then stop), the
        // nominal route, and (only when that finds nothing) the scan.
        let stop_only = if ve.abs() >= 1e-6 && ve.abs() <= vm {
            let (m, _) = self.nominal(start, &b, ve);
            self.full_stop(start, &b, target, m, &b.release, b.state)
        } else {
            None
        };
        let by_position = self.by_position(start, &b, &r, target, range);
        // With sway to cancel (a replan during a speed change), the nominal route may be
        // slow or find nothing: scan as well.
        let significant = r.y.norm() > RESIDUE_SCAN * self.a_ff() / r.omega;
        let by_scan = if by_position.is_none() || significant {
            self.by_scan(start, &b, &r, target, range)
        } else {
            None
        };
        let mut candidates = [stop_only, by_position, by_scan];
        candidates.sort_by(|x, y| {
            let end = |m: &Option<Moves>| m.map_or(f64::INFINITY, |m| self.end_d(&b, &m));
            end(x).total_cmp(&end(y))
        });
        let mut last_err = PlanError::Infeasible {
            reason: "no cruise speed brings the trolley to the target with the sway cancelled",
        };
        for m in candidates.into_iter().flatten() {
            match self.refine(start, &b, target, m) {
                Ok(plan) => return Ok(plan),
                Err(e) => last_err = e,
            }
        }
        Err(last_err)
    }

    /// Replans a running plan: `previous` started `elapsed` seconds ago and `start` is the
    /// state now (the target, the hoist forecast or the mode changed). Two candidates, the
    /// earlier end wins:
    /// - the previous speed change continues as planned (its sway cancellation is already
    ///   under way) and only the stop is solved again, for the new target and forecast
    ///   (while the previous plan has not begun its stop);
    /// - a fresh [`Planner::plan`] from `start`.
    ///
    /// The first keeps a replan with the same cruise speed from depending on a new pair
    /// being able to cancel the sway the old one left mid-way (at the old plan's solution
    /// exactly, with no margin). Errors as [`Planner::plan`]'s (the fresh plan's).
    pub fn replan(
        &mut self,
        previous: &Plan,
        elapsed: f64,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> ModeParams,
    ) -> Result<Plan, PlanError> {
        let continued = self.continue_plan(previous, elapsed, start, target, mode);
        let fresh = self.plan(start, target, mode);
        let best = match (continued, fresh) {
            // A robust plan is worth a little time over a plain one.
            (Ok(c), Ok(f)) if f.is_robust() != c.is_robust() => {
                let (robust, plain) = if f.is_robust() { (f, c) } else { (c, f) };
                Ok(if self.worth_it(&robust, &plain) {
                    robust
                } else {
                    plain
                })
            }
            (Ok(c), Ok(f)) => Ok(if c.duration() <= f.duration() { c } else { f }),
            (Ok(c), Err(_)) => Ok(c),
            (Err(_), fresh) => fresh,
        };
        match best {
            Ok(plan) => Ok(plan),
            Err(e) => self
                .chain_plan(previous, elapsed, start, target, mode)
                .map_err(|_| e),
        }
    }

    /// The last resort of a replan: the previous plan runs to its end (at rest, no sway, at
    /// its target), then a fresh move from there.
    fn chain_plan(
        &mut self,
        previous: &Plan,
        elapsed: f64,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> ModeParams,
    ) -> Result<Plan, PlanError> {
        if previous.kind() != PlanKind::Target || !(elapsed.is_finite() && elapsed >= 0.0) {
            return Err(PlanError::Infeasible {
                reason: "the previous plan cannot be continued",
            });
        }
        start.validate()?;
        self.concat(start, previous.shifted(elapsed), 0, target, mode)
    }

    fn continue_plan(
        &mut self,
        previous: &Plan,
        elapsed: f64,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> ModeParams,
    ) -> Result<Plan, PlanError> {
        start.validate()?;
        let not_now = PlanError::Infeasible {
            reason: "the previous plan cannot be continued",
        };
        if previous.kind() != PlanKind::Target
            || !(elapsed.is_finite() && elapsed >= 0.0)
            || elapsed >= previous.stop_start()
        {
            return Err(not_now);
        }
        let (min, max) = (
            self.settings.travel_min.unwrap_or(f64::NEG_INFINITY),
            self.settings.travel_max.unwrap_or(f64::INFINITY),
        );
        if !(target.is_finite() && target >= min && target <= max) {
            return Err(not_now);
        }
        // The previous plan's speed change from now on, as the fixed part of the new plan.
        let mut speed_change = previous.shifted(elapsed);
        let keep = speed_change.stop_from;
        let pulses = speed_change.pulses;
        speed_change.set_pulses(&pulses[..keep]);
        self.grid.build(
            start.rope_length,
            start.hoist.map(|h| (h.target, h.speed)),
            mode,
        )?;
        self.build_detuned(start, mode);
        let lag = self.lag();
        let b = Base {
            state: self.grid.start_state(start.trolley, start.sway),
            release: speed_change,
            v_eff: start.trolley.v + lag * start.trolley.a + speed_change.moments().0,
            t_r: speed_change.duration(),
        };
        if !(b.v_eff.abs() >= 1e-6 && b.v_eff.abs() <= self.limits.max_speed * (1.0 + 1e-9)) {
            return Err(not_now);
        }
        let (m, _) = self.nominal(start, &b, b.v_eff);
        let m = self
            .full_stop(start, &b, target, m, &b.release, b.state)
            .ok_or(not_now)?;
        self.refine(start, &b, target, m)
    }

    /// Newton on the simulated models from the closed-form layout: (p1, d) of the speed
    /// change (its start fixed), then the stop's closed form for the sway actually left and
    /// Newton on (t2, d2, p3).
    fn refine(
        &self,
        start: &PlanStart,
        b: &Base,
        target: f64,
        mut m: Moves,
    ) -> Result<Plan, PlanError> {
        let mut iterations = 0;
        if m.pa >= EMPTY {
            let (p1, d, it, _) = self.solve_pair(b, m.sa, m.pa, m.s1, m.p1, m.d);
            iterations += it;
            m.p1 = p1;
            m.d = d;
        }
        let plan_a = self.plan_a(b, &m);
        if m.pd < EMPTY {
            let plan = self.finish(b, plan_a, PlanKind::Target, m.v, iterations);
            return self.accept(plan, target);
        }
        let end_a = self.end_a(b, &m);
        let from = self.snapshot(b, &m, &plan_a);
        let m =
            self.full_stop(start, b, target, m, &plan_a, from)
                .ok_or(PlanError::Infeasible {
                    reason: "the stop cannot cancel the sway the speed change left",
                })?;
        let mut m = m;
        let (sd, pd) = (m.sd, m.pd);
        let window = 10.0 * self.lag() + EVAL_MARGIN + 2.0 * newton::FD_STEP;
        let half_t = self.half_period(m.t2);
        let mut eval = |x: &[f64; 3], (k, prefix): (u64, SimState)| {
            let plan = self.with_pulses(&plan_a, &self.pair(x[0], sd, pd, x[2], x[1]));
            let (s, _) = self.grid.run(&plan, prefix, k, None);
            let w = self.grid.mode_at(k as f64 * self.grid.h).omega;
            [s.osc.phi, s.osc.rate / w, s.trolley.x - target]
        };
        // Per iteration: the evaluation time, and the state where the stop starts (the
        // cruise before it is the same for every evaluation: the t2 difference is forward).
        let key = |x: &[f64; 3]| {
            let k = self.grid.ceil_k(x[0] + x[1] + self.dur(pd - x[2]) + window);
            let ks = self.grid.floor_k(x[0]).max(from.k);
            (k, self.grid.run(&plan_a, from, ks, None).0)
        };
        let project = |x: &mut [f64; 3]| {
            x[0] = x[0].max(end_a);
            x[2] = x[2].clamp(0.0, pd);
            x[1] = x[1].max(self.dur(x[2]));
        };
        let converged =
            |r: &[f64; 3]| r[0].hypot(r[1]) < SWAY_TOLERANCE && r[2].abs() < POSITION_TOLERANCE;
        let mut problem = newton::Problem {
            eval: &mut eval,
            key: &key,
            project: &project,
            converged: &converged,
            upper: [f64::INFINITY, f64::INFINITY, pd],
            max_step: [half_t, 0.5 * half_t, 0.5 * pd.max(newton::FD_STEP)],
            max_iterations: newton::MAX_ITERATIONS,
        };
        let out = newton::solve(&mut problem, [m.t2, m.d2, m.p3]);
        iterations += out.iterations;
        if !out.converged {
            return Err(PlanError::NotConverged {
                phase: "the stop",
                iterations: out.iterations,
                sway: out.residual[0].hypot(out.residual[1]),
                position: out.residual[2],
            });
        }
        [m.t2, m.d2, m.p3] = out.x;
        let mut plan = self.plan_full(b, &m);
        plan.stop_from = plan_a.pulses().len();
        let plan = self.finish(b, plan, PlanKind::Target, m.v, iterations);
        let plain = self.accept(plan, target)?;
        let robust = self
            .robust(start, b, target, &m, iterations)
            .or_else(|| self.robust_stop(start, b, target, &m, iterations));
        match robust {
            Some(robust) if self.worth_it(&robust, &plain) => Ok(robust),
            _ => Ok(plain),
        }
    }

    /// Newton on (p1, d) for zero sway at the end of a speed change of total width `pa`
    /// (sign `sa`) starting at `s1`. Returns (p1, d, iterations, converged); when not
    /// converged, the start values (the next phase then has to cancel what is left).
    fn solve_pair(
        &self,
        b: &Base,
        sa: f64,
        pa: f64,
        s1: f64,
        p1: f64,
        d: f64,
    ) -> (f64, f64, u32, bool) {
        let window = 10.0 * self.lag() + EVAL_MARGIN + 2.0 * newton::FD_STEP;
        let half_t = self.half_period(s1);
        let mut eval = |x: &[f64; 2], k: u64| {
            let plan = self.with_pulses(&b.release, &self.pair(s1, sa, pa, x[0], x[1]));
            let (s, _) = self.grid.run(&plan, b.state, k, None);
            let w = self.grid.mode_at(k as f64 * self.grid.h).omega;
            [s.osc.phi, s.osc.rate / w]
        };
        let key = |x: &[f64; 2]| self.grid.ceil_k(s1 + x[1] + self.dur(pa - x[0]) + window);
        let project = |x: &mut [f64; 2]| {
            x[0] = x[0].clamp(0.0, pa);
            x[1] = x[1].clamp(self.dur(x[0]), self.dur(x[0]) + 4.0 * half_t);
        };
        let converged = |r: &[f64; 2]| r[0].hypot(r[1]) < SWAY_TOLERANCE;
        let mut problem = newton::Problem {
            eval: &mut eval,
            key: &key,
            project: &project,
            converged: &converged,
            upper: [pa, f64::INFINITY],
            max_step: [0.5 * pa.max(newton::FD_STEP), 0.5 * half_t],
            max_iterations: newton::MAX_ITERATIONS,
        };
        let out = newton::solve(&mut problem, [p1, d]);
        if out.converged {
            (out.x[0], out.x[1], out.iterations, true)
        } else {
            (p1, d, out.iterations, false)
        }
    }

    /// Runs the finished plan to rest and records the prediction.
    fn finish(
        &self,
        b: &Base,
        mut plan: Plan,
        kind: PlanKind,
        cruise: f64,
        iterations: u32,
    ) -> Plan {
        let k = self
            .grid
            .ceil_k(plan.duration() + 10.0 * self.lag() + EVAL_MARGIN);
        let (s, _) = self.grid.run(&plan, b.state, k, None);
        plan.end_position = s.trolley.x;
        plan.end_sway = s.osc;
        plan.cruise_speed = cruise;
        plan.iterations = iterations;
        plan.kind = kind;
        // Made robust only by `robust` (a continued plan copies the previous one's flag).
        plan.robust = false;
        plan
    }

    /// Final checks of a target plan: on target, no sway, within the limits.
    fn accept(&self, plan: Plan, target: f64) -> Result<Plan, PlanError> {
        // The final run stops at a different grid point than the solver's last evaluation:
        // allow for that.
        let limit = if plan.kind == PlanKind::Hold {
            HOLD_SWAY
        } else {
            2.0 * SWAY_TOLERANCE
        };
        self.accept_within(plan, target, limit)
    }

    fn accept_within(&self, plan: Plan, target: f64, sway_limit: f64) -> Result<Plan, PlanError> {
        let w = self.grid.mode_at(plan.duration()).omega;
        let sway = plan.end_sway.amplitude(w);
        let position = plan.end_position - target;
        if !(sway < sway_limit && position.abs() < POSITION_TOLERANCE) {
            return Err(PlanError::NotConverged {
                phase: "the move",
                iterations: plan.iterations,
                sway,
                position,
            });
        }
        self.check_limits(&plan)?;
        Ok(plan)
    }

    /// The pulses do not overlap (so |u| <= a_ff and |du/dt| <= j), the cruise is within
    /// the max speed, and everything is finite.
    fn check_limits(&self, plan: &Plan) -> Result<(), PlanError> {
        let (_, release_time) = plan.release();
        let mut prev_end = if release_time > 0.0 {
            release_time
        } else {
            f64::NEG_INFINITY
        };
        for p in plan.pulses() {
            let ok = [p.start, p.amplitude, p.rise, p.flat]
                .iter()
                .all(|v| v.is_finite())
                && p.start >= prev_end - 1e-9
                && p.amplitude.abs() <= self.limits.max_acceleration * (1.0 + 1e-12)
                && p.rise >= 0.0
                && p.flat >= 0.0;
            if !ok {
                return Err(PlanError::Infeasible {
                    reason: "the solved pulses overlap",
                });
            }
            prev_end = p.end();
        }
        if plan.cruise_speed.is_nan()
            || plan.cruise_speed.abs() > self.limits.max_speed * (1.0 + 1e-9)
        {
            return Err(PlanError::Infeasible {
                reason: "the cruise speed exceeds the max speed",
            });
        }
        if !(plan.duration().is_finite() && plan.duration() <= MAX_DURATION) {
            return Err(PlanError::Infeasible {
                reason: "the move would last longer than an hour",
            });
        }
        Ok(())
    }

    /// Brings the trolley to rest from `start`, position free: the two stop pulses solved
    /// for zero sway (the start sway included; the first may start up to a period later)
    /// when that is possible, otherwise a ZV stop in closed form (two half-amplitude pulses
    /// half a period apart; the start sway is left as it is), or, without a usable mode, a
    /// plain jerk-limited stop. Always a finite plan within the limits, whatever the inputs.
    pub fn shaped_stop(&mut self, start: &PlanStart, mode: &dyn Fn(f64) -> ModeParams) -> Plan {
        let mut s = *start;
        let clean = |v: f64| if v.is_finite() { v } else { 0.0 };
        s.trolley.x = clean(s.trolley.x);
        // A speed beyond any plausible one is garbage: stop from a bounded speed.
        let v_cap = 10.0 * self.limits.max_speed;
        s.trolley.v = clean(s.trolley.v).clamp(-v_cap, v_cap);
        // The lag's pending speed (lag a) bounded the same way.
        let a_cap = if self.lag() > 0.0 {
            v_cap / self.lag()
        } else {
            f64::INFINITY
        };
        s.trolley.a = clean(s.trolley.a).clamp(-a_cap, a_cap);
        s.command = clean(s.command);
        s.sway.phi = clean(s.sway.phi);
        s.sway.rate = clean(s.sway.rate);
        if s.validate().is_err() {
            s.hoist = None;
        }
        let built = s.validate().is_ok()
            && self
                .grid
                .build(s.rope_length, s.hoist.map(|h| (h.target, h.speed)), mode)
                .is_ok();
        let b = self.base(&s);
        let a_ff = self.a_ff();
        let pa = b.v_eff.abs() / a_ff;
        let sa = -b.v_eff.signum();
        if !built {
            // No usable mode: a plain stop at a_ff.
            let mut plan = self.with_pulses(&b.release, &[self.pulse(b.t_r, sa, pa)]);
            plan.kind = PlanKind::ZvStop;
            plan.end_position = self.rest_position(&s, &plan);
            return plan;
        }
        if pa < EMPTY {
            return self.finish(&b, b.release, PlanKind::Hold, 0.0, 0);
        }
        let t_mid = b.t_r + 0.5 * self.half_period(b.t_r);
        let r = self.residue(&b.release, b.state, t_mid);
        if let Some(p) = self.a_pair(&b, &r, sa, pa) {
            let (p1, d, it, ok) = self.solve_pair(&b, sa, pa, p.start, p.p1, p.d);
            if ok {
                let plan = self.with_pulses(&b.release, &self.pair(p.start, sa, pa, p1, d));
                if self.check_limits(&plan).is_ok() {
                    return self.finish(&b, plan, PlanKind::ShapedStop, 0.0, it);
                }
            }
        }
        // ZV: the stop pulse (width pa at a_ff) split in two half-amplitude copies half a
        // period apart; their sum stays within a_ff and, with ramps at j/2, within the jerk
        // limit even where they overlap.
        let d = self.pair_half_period(b.t_r, pa);
        let half = 0.5 * a_ff;
        let j2 = 0.5 * self.limits.max_jerk;
        let zv = [
            Pulse::jerk_limited(b.t_r, sa, half, j2, pa),
            Pulse::jerk_limited(b.t_r + d, sa, half, j2, pa),
        ];
        let plan = self.with_pulses(&b.release, &zv);
        self.finish(&b, plan, PlanKind::ZvStop, 0.0, 0)
    }
}
