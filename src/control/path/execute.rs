//! Running a path plan, one cycle at a time: the hoist's speed command, the trolley's
//! target and forecast for the positioning controller, and the clearance monitor.
//!
//! Pure: the caller passes the time since the move was requested and the cycle's
//! measurements; the same code runs in the offline simulator and the daemon.
//!
//! - **Hoist:** the plan's speed plus a correction of the length error (time constant
//!   [`LENGTH_TIME_CONSTANT`]), within the load's hoist speed and, over the last
//!   `path.landing_height`, the landing speed. The landing holds twice (see
//!   [`LANDING_SWING`]): the hoist's clock along the plan stops until the crane is ready.
//! - **Trolley:** positioning mode on the start position until the release, then on the
//!   target, with the hoist's forecast of the phase (raise, or lowering) so the
//!   controller's own planner solves the same moves the path planner predicted.
//! - **Monitor:** every cycle the load is checked [`LOOK_AHEAD`] ahead at its measured
//!   speeds against the profile, without the allowances the plan kept (they are the
//!   monitor's margin). A predicted violation stops both axes. The trolley's positioning
//!   request is withdrawn, and the controller stops it at once in its shaped stop (two
//!   pulses solved for zero sway from the plan's state, a ZV stop where none fits; about
//!   [`stop_reach`] long). The hoist stops at its deceleration,
//!   except that a raise under way goes on to the clear length (away from everything
//!   below: stopping it would leave the load low while the trolley's stop still carries
//!   it on). The move does not resume.

use super::clearance::{self, Columns, LoadGeometry};
use super::planner::{scheduled_forecast, PathPlan, ANNOUNCE_DELAY, LANDING_LEAD};
use super::profile::Profile;
use super::settings::PathSettings;
use crate::control::feedforward::planner::{HoistForecast, Plan};
use crate::control::ControllerInputs;
use crate::model::CraneParams;

/// The landing holds twice, as a crane driver sets a box down: at its start (the top of
/// the landing zone) until the trolley is at rest on the target and the swing is small
/// enough for the residual, and again just above the touchdown
/// ([`TOUCHDOWN_HEIGHT`]) until the load itself is over the target. The plan's timing was
/// a prediction; the landing waits for the crane. The second check is made with only
/// [`TOUCHDOWN_HEIGHT`] left, so the swing's phase cannot change much before the load
/// touches down (a check at the landing's start left the end to the swing's phase over
/// the whole landing: 1.0-37 mm with the sensor's delay setting, docs/path.md).
///
/// The trolley settled: within this distance of the target [m] and this speed [m/s]. At
/// the second hold the load (the trolley plus the sway's offset) must be within the same
/// distance of the target, now and at the touchdown (its speed carried on over the
/// touchdown height at the landing speed and [`TOUCHDOWN_SETTLE`]).
pub const SETTLED_DISTANCE: f64 = 0.015;
pub const SETTLED_SPEED: f64 = 0.02;
/// The swing's amplitude (the load's offset and its rate over the pendulum's frequency,
/// from the sway in use) the landing may start with [m]: the residual goal is 50 mm.
pub const LANDING_SWING: f64 = 0.03;
/// Height above the landing's end length of the second hold [m].
pub const TOUCHDOWN_HEIGHT: f64 = 0.15;
/// What the hoist takes to settle on the landing's end length after the touchdown
/// height, at the landing speed [s] (the load's forecast at the second hold runs over
/// the touchdown height at the landing speed plus this).
pub const TOUCHDOWN_SETTLE: f64 = 0.3;
/// How long the hoist's clock takes to stop at a hold, or to run again after it [s].
pub const HOLD_RAMP: f64 = 0.3;
/// Time constant of the hoist's length correction [s].
pub const LENGTH_TIME_CONSTANT: f64 = 1.0;
/// How far ahead the monitor checks the load [s].
pub const LOOK_AHEAD: f64 = 0.5;
/// Share of `path.clearance` the monitor allows the load to come into before it stops
/// the move (the plan keeps the whole clearance plus its allowances).
pub const MONITOR_SHARE: f64 = 0.5;

/// Where a path move is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathPhase {
    /// Raising, the trolley waiting for its release.
    Raising,
    /// The trolley moving (the hoist raising, holding or lowering).
    Travelling,
    /// The trolley at rest on the target, the hoist lowering or landing.
    Landing,
    /// Both axes at rest on the target.
    Done,
    /// Stopped by the monitor: both axes brought to rest where they were.
    Stopped,
}

/// One cycle's path commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathCycle {
    /// The controller's inputs with the path's requests (positioning, target, forecast).
    pub inputs: ControllerInputs,
    /// Hoist speed command [m/s, + = lowering].
    pub hoist_speed: f64,
    pub phase: PathPhase,
    /// The monitor's margin this cycle [m] (negative: it stopped the move).
    pub margin: f64,
    /// The plan's rope length at the hoist's clock [m] (what the hoist's authority
    /// envelope measures the rope against, `hoist_authority`).
    pub plan_length: f64,
    /// The hoist's whole motion for the controller's plans this cycle
    /// (`Controller::schedule_hoist`); `None` once the move has stopped.
    pub hoist_schedule: Option<HoistForecast>,
    /// The trolley's checked move from the release on (`Controller::schedule_plan`).
    pub trolley_plan: Option<Plan>,
}

/// A path plan being run.
#[derive(Debug, Clone)]
pub struct PathExecutor {
    plan: PathPlan,
    profile: Profile,
    settings: PathSettings,
    geometry: LoadGeometry,
    columns: Columns,
    stopped: bool,
    /// The hoist's own clock along the plan [s]: it stops at the landing's start until the
    /// trolley has settled.
    hoist_clock: f64,
    last: Option<f64>,
    /// The hoist clock at the landing's two holds: its start and the touchdown height.
    holds: [f64; 2],
    /// How many of them the crane has been released from.
    holds_passed: usize,
    /// How fast the hoist's clock runs (1: the plan's pace, 0: held).
    clock_rate: f64,
    gravity: f64,
    /// Whether the hoist was raising when the move stopped (it then goes on to the clear
    /// length).
    raising_at_stop: Option<bool>,
    /// A new profile blocked the rest of the move (the plan's time it would have met it).
    blocked_ahead: Option<f64>,
}

/// How far a sway-free stop from `v` [m/s] reaches at rope length `lo` [m]: the
/// deceleration's `v^2 / 2a`, plus the speed held over half a sway period (a shaped stop
/// is spread over about that much).
pub fn stop_reach(v: f64, lo: f64, a: f64, g: f64) -> f64 {
    let half_period = std::f64::consts::PI * (lo.max(1.0) / g).sqrt();
    v * v / (2.0 * a.max(0.05)) + v.abs() * half_period
}

impl PathExecutor {
    pub fn new(
        plan: PathPlan,
        profile: Profile,
        settings: PathSettings,
        params: &CraneParams,
    ) -> Self {
        let r = &plan.request;
        let geometry = LoadGeometry::new(params, &settings, r.mass);
        let columns = Columns::new(&profile, &geometry, r.start, r.target);
        let landing_from = r.target_length - settings.landing_height - LANDING_LEAD;
        let landing_start = if r.target_length > plan.clear_length {
            plan.hoist
                .time_at_length(plan.lowering, landing_from.max(plan.clear_length))
                .unwrap_or(plan.lowering)
        } else {
            f64::INFINITY
        };
        let touchdown_start = if landing_start.is_finite() {
            plan.hoist
                .time_at_length(landing_start, r.target_length - TOUCHDOWN_HEIGHT)
                .unwrap_or(landing_start)
        } else {
            f64::INFINITY
        };
        Self {
            plan,
            profile,
            settings,
            geometry,
            columns,
            stopped: false,
            hoist_clock: 0.0,
            last: None,
            holds: [landing_start, touchdown_start],
            holds_passed: 0,
            clock_rate: 1.0,
            gravity: params.g,
            raising_at_stop: None,
            blocked_ahead: None,
        }
    }

    pub fn plan(&self) -> &PathPlan {
        &self.plan
    }

    /// A new profile from the PLC during the move: the rest of the plan's predicted load
    /// is checked against it at once (the whole clearance and the sway allowance), and the
    /// monitor checks against it from the next cycle on. A profile that blocks the rest of
    /// the move stops it now, however far ahead ([`PathExecutor::blocked_ahead`]); the
    /// caller plans again from rest.
    pub fn set_profile(&mut self, profile: Profile) {
        let r = &self.plan.request;
        self.columns = Columns::new(&profile, &self.geometry, r.start, r.target);
        if !self.stopped {
            let from = self.last.unwrap_or(0.0);
            let s = &self.settings;
            let blocked = self.plan.blocked_by(
                &profile,
                &self.geometry,
                &self.columns,
                from,
                s.sway_allowance,
                s.clearance,
            );
            if let Some(at) = blocked {
                self.stopped = true;
                self.blocked_ahead = Some(at);
            }
        }
        self.profile = profile;
    }

    /// When a new profile stopped the move: the time along the plan [s] at which the
    /// predicted load would have come within the clearance of it.
    pub fn blocked_ahead(&self) -> Option<f64> {
        self.blocked_ahead
    }

    /// Stops the move from the next cycle on, as the monitor does (see the module
    /// header); the move does not resume.
    pub fn stop(&mut self) {
        self.stopped = true;
    }

    /// Whether the move was stopped (by the monitor or [`PathExecutor::stop`]).
    pub fn is_stopped(&self) -> bool {
        self.stopped
    }

    /// One cycle `t` [s] after the request, with the PLC's `inputs`, the controller's
    /// sway estimate `sway` [rad] (the sensor's reading, or the observer's) and the
    /// observer's sway rate `sway_rate` [rad/s].
    pub fn cycle(
        &mut self,
        t: f64,
        inputs: &ControllerInputs,
        sway: f64,
        sway_rate: f64,
    ) -> PathCycle {
        let p = &self.plan;
        let s = &self.settings;
        let r = &p.request;
        let lo = inputs.cable_length;
        let dt = self.last.map_or(0.0, |l| (t - l).max(0.0));
        self.last = Some(t);
        let offset = self
            .geometry
            .offset(lo, if sway.is_finite() { sway } else { 1.0 });
        // The offset's rate: the pendulum's length times the sway's rate (the rope's own
        // rate adds its speed times the angle, under 1 mm/s in a landing).
        let pendulum = self.geometry.pendulum(lo);
        let offset_rate = if sway_rate.is_finite() && sway.is_finite() {
            pendulum * sway.cos() * sway_rate
        } else {
            0.0
        };
        let omega = (self.gravity / pendulum.max(1.0)).sqrt();
        let swing = offset.hypot(offset_rate / omega);
        let trolley_settled = (inputs.trolley_position - r.target).abs() <= SETTLED_DISTANCE
            && inputs.trolley_velocity.abs() <= SETTLED_SPEED;
        // The load over the target now and where it will be when it touches down.
        let load = inputs.trolley_position + offset - r.target;
        let to_touchdown = TOUCHDOWN_HEIGHT / s.landing_speed + TOUCHDOWN_SETTLE;
        let load_then = load + (inputs.trolley_velocity + offset_rate) * to_touchdown;
        // The next hold and whether the crane is ready to go on past it. The hoist's
        // clock slows to a stop at a hold and speeds up again when it is released, over
        // HOLD_RAMP: the planned speed ramps as the drive can follow, so the rope does not
        // run past its plan at the landing speed when the hold begins or ends.
        let ready = match self.holds_passed {
            0 => trolley_settled && swing <= LANDING_SWING,
            _ => {
                trolley_settled
                    && load.abs() <= SETTLED_DISTANCE
                    && load_then.abs() <= SETTLED_DISTANCE
            }
        };
        let hold_at = self
            .holds
            .get(self.holds_passed)
            .copied()
            .unwrap_or(f64::INFINITY);
        let braking = self.hoist_clock >= hold_at - 0.5 * HOLD_RAMP;
        if braking && ready {
            self.holds_passed += 1;
        }
        let want = if braking && !ready { 0.0 } else { 1.0 };
        let step = dt / HOLD_RAMP;
        self.clock_rate += (want - self.clock_rate).clamp(-step, step);
        let mut clock = self.hoist_clock + dt * self.clock_rate;
        if braking && !ready {
            clock = clock.min(hold_at);
        }
        self.hoist_clock = clock;
        let (lo_plan, v_plan) = p.hoist.at(clock);
        let v_plan = v_plan * self.clock_rate;
        // The landing's speed limit from LANDING_LEAD before the landing (the length
        // correction must not carry the lowering speed into it).
        let landing_from = r.target_length - s.landing_height - LANDING_LEAD;
        let landing = r.target_length > p.clear_length
            && t >= p.lowering
            && (lo_plan >= landing_from - 1e-6 || lo >= landing_from);
        let limit = if landing {
            s.landing_speed
        } else {
            p.hoist_speed
        };
        let mut hoist_speed = (v_plan + (lo_plan - lo) / LENGTH_TIME_CONSTANT).clamp(-limit, limit);
        // Monitor: the load LOOK_AHEAD ahead at its measured speeds, the plan's allowances
        // taken away.
        let x_ahead = inputs.trolley_position + inputs.trolley_velocity * LOOK_AHEAD;
        let lo_ahead = lo + hoist_speed * LOOK_AHEAD;
        let margin = clearance::margin(
            &self.profile,
            &self.geometry,
            &self.columns,
            x_ahead,
            if sway.is_finite() { sway } else { 0.0 },
            lo_ahead,
            0.0,
            MONITOR_SHARE * s.clearance,
        );
        if margin.is_nan() || margin < 0.0 {
            self.stopped = true;
        }
        let mut out = *inputs;
        out.operator_acceleration = 0.0;
        if self.stopped {
            // The controller's stop of a withdrawn positioning request: two pulses solved
            // for zero sway from the plan's state, held where they end.
            out.positioning = false;
            out.target_position = None;
            out.operator_speed_reference = Some(0.0);
            out.hoist_target = None;
            out.hoist_speed = None;
            // A raise goes on to the clear length (never a lowering in a stop).
            let raise = if lo > p.clear_length + 0.005 {
                (-(lo - p.clear_length) / LENGTH_TIME_CONSTANT)
                    .clamp(-p.hoist_speed, 0.0)
                    .min(0.0)
            } else {
                0.0
            };
            let raising = *self
                .raising_at_stop
                .get_or_insert(v_plan < 0.0 || hoist_speed < 0.0);
            if raising && raise < 0.0 {
                // The stop is planned for the rope the raise leaves.
                out.hoist_target = Some(p.clear_length);
                out.hoist_speed = Some(p.hoist_speed);
            }
            return PathCycle {
                inputs: out,
                hoist_speed: if raising { raise } else { 0.0 },
                phase: PathPhase::Stopped,
                margin,
                plan_length: lo_plan,
                hoist_schedule: None,
                trolley_plan: None,
            };
        }
        out.positioning = true;
        out.operator_speed_reference = Some(0.0);
        out.target_position = Some(if t >= p.release { r.target } else { r.start });
        // The forecast's speed is the plan's mean speed to where the phase goes, so the
        // controller's ramp forecast arrives when the hoist does.
        let toward = |target: f64| {
            p.hoist
                .mean_speed_to(t, target)
                .map(|v| (target, v.clamp(0.0, p.hoist_speed)))
        };
        let forecast = if t < p.raised {
            toward(p.clear_length)
        } else if t >= p.lowering + ANNOUNCE_DELAY {
            toward(p.lowering_forecast(s.landing_height).target)
        } else {
            None
        };
        out.hoist_target = forecast.map(|f| f.0);
        out.hoist_speed = forecast.map(|f| f.1);
        // The controller plans on the whole hoist motion (the path planner predicted the
        // same): from the hoist's clock, which holds at the landing's start.
        let hoist_schedule = Some(scheduled_forecast(&p.hoist, clock, p.hoist_speed));
        let phase = if t < p.release {
            PathPhase::Raising
        } else if t < p.trolley_end {
            PathPhase::Travelling
        } else if t < p.duration {
            PathPhase::Landing
        } else {
            PathPhase::Done
        };
        if phase == PathPhase::Done && (lo - r.target_length).abs() < 0.005 {
            hoist_speed = 0.0;
        }
        PathCycle {
            inputs: out,
            hoist_speed,
            phase,
            margin,
            plan_length: lo_plan,
            hoist_schedule,
            trolley_plan: if t >= p.release { p.trolley_plan } else { None },
        }
    }
}

#[cfg(test)]
mod tests;
