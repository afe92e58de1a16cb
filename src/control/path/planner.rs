//! The path planner: when to raise, how high, when the trolley may leave, when to lower.
//!
//! # The method
//!
//! A parametrised move on the model the positioning planner already has, not a general
//! trajectory optimiser. The hoist raises at once, at its load-dependent speed limit, to
//! the **clear length**: the longest rope with which the load passes over the highest bin
//! of the corridor between the start and the target (the columns included) with the
//! clearance. The trolley runs the positioning planner's sway-free move
//! ([`crate::control::feedforward::planner`]: two jerk-limited pulse pairs solved on the sway mode
//! along the rope-length forecast). The hoist then lowers to the target, the last
//! `path.landing_height` at the landing speed. Two times are free:
//!
//! - the trolley's **release**: the earliest time at which the trolley can start with the
//!   predicted load (its sway included) clear of every bin all the way;
//! - the **lowering**: the earliest time after the raise at which the hoist can start
//!   down with the load clear: during the travel, during the trolley's stop, or once the
//!   trolley is at rest (the landing itself waits for it).
//!
//! The trolley's move is planned once, at the release, on the hoist's whole planned motion
//! ([`scheduled_forecast`]), and the controller is given the same motion every cycle
//! (`Controller::schedule_hoist`): its stop is solved for the lowering from the start, and
//! never again part-way when the hoist starts down.
//!
//! Both are found by bisection on a prediction: the trolley plan through the nominal drive
//! lag, the sway mode's oscillator on the forecast rope length, the hoist's motion, and
//! [`clearance::margin`](super::clearance::margin) every 0.05 s. The earliest feasible
//! time is what bisection finds when feasibility is monotone in the time, which it is here:
//! a later release only keeps the load higher when it reaches an obstacle, a later lowering
//! only keeps it higher over the obstacles it still passes. The result is checked once more
//! as a whole.
//!
//! Why not collocation with a convex solver: the sway-free condition is already solved
//! exactly (to 1e-4 mrad) by the positioning planner, whose moves the controller tracks
//! and has been measured on; a new optimiser would need its own tracking and its own
//! verification on the nonlinear plant. Two scalar searches on top keep the plan within
//! what the controller is known to do, and keep the cost to a few dozen trolley plans
//! (measured in the bench).
//!
//! The same search with a rigid load (no sway, the trolley's bang-bang move at its limits)
//! gives the physical limit of a path ([`PathPlanner::rigid_limit`]); with the release at
//! the end of the raise and the lowering at the end of the travel it gives the sequential
//! move ([`Schedule::Sequential`]).
//!
//! Here: the request, the plan and the two searches; `planner/predict.rs` is one
//! prediction, `planner/rigid.rs` the rigid load's limit.

use thiserror::Error;

use super::clearance::{Columns, LoadGeometry};
use super::hoist_motion::HoistMotion;
use super::profile::{Profile, ProfileError};
use super::settings::PathSettings;
use crate::control::feedforward::planner::{HoistForecast, Plan, PlanError, Planner};
use crate::control::law::two_dof::positioning_planner;
use crate::control::settings::{ControllerSettings, SettingError};
use crate::model::{sway_mode, CraneParams, SwayMode};

/// Prediction step [s].
const STEP: f64 = 0.05;
/// Bisection steps of each search (the time found is within (range) / 2^10).
const BISECTIONS: u32 = 10;
/// The sway the clear length and the corridor leave room for, as a multiple of the
/// quasi-static angle of the positioning acceleration (a / g): the predicted sway of a
/// shaped speed change while hoisting peaked at 1.5-1.6 times it in the randomised
/// profiles of the path-mode property test.
const CLEAR_SWAY_FACTOR: f64 = 1.8;
/// A target this much deeper than its column's floor [m] is below the profile.
const FLOOR_TOLERANCE: f64 = 0.05;
/// The trolley is released no earlier than this after the raise starts [s], and a phase's
/// hoist target reaches the controller's inputs this long after its motion starts (the
/// hoist at 0.3 m/s at the default acceleration): the one-period sway forecast of the
/// controller's cycle takes a target only once it sees the rope move, its filtered rate
/// past 0.05 m/s. The trolley's plan itself is made on the scheduled motion.
pub const ANNOUNCE_DELAY: f64 = 0.6;
/// The predicted trolley counts as at rest on the target within these [m/s], [m].
const ARRIVED_SPEED: f64 = 0.002;
const ARRIVED_DISTANCE: f64 = 0.002;
/// The hoist is at the landing speed this much rope [m] before the last
/// `path.landing_height`: its drive follows the plan with a lag, so a plan that reaches the
/// landing speed exactly there lands faster.
pub const LANDING_LEAD: f64 = 0.3;
/// Longest path [s]: a prediction that has not ended by then is refused.
const MAX_DURATION: f64 = 600.0;

/// A path move to plan: from where the trolley and the hoist are (at rest) to the target
/// pair of registers 14 and 16.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathRequest {
    /// Trolley position now [m].
    pub start: f64,
    /// Rope (unstretched) length now [m].
    pub start_length: f64,
    /// Trolley target [m].
    pub target: f64,
    /// Hoist target rope length [m].
    pub target_length: f64,
    /// Suspended mass [kg].
    pub mass: f64,
    /// Whether a sway sensor measures the sway: without one the controller runs
    /// frequency-robust moves, and the prediction runs the same.
    pub sway_sensor: bool,
}

/// Why a path move was refused (status bit "path refused").
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PathRefusal {
    #[error(transparent)]
    Profile(#[from] ProfileError),
    #[error("path request: {name} is {value}")]
    InvalidInput { name: &'static str, value: f64 },
    #[error("the hoist target {target_length:.2} m is below the profile under the target (deepest allowed {floor:.2} m with the rope stretch)")]
    TargetBelowProfile { target_length: f64, floor: f64 },
    #[error("the profile is not clearable: the load must be raised to {needed:.2} m of rope, shorter than the shortest allowed {shortest:.2} m")]
    NotClearable { needed: f64, shortest: f64 },
    #[error("the path from {from:.2} m to {to:.2} m leaves the profile ({start:.2} .. {end:.2} m): nothing is known of what stands there")]
    OutsideProfile {
        from: f64,
        to: f64,
        start: f64,
        end: f64,
    },
    #[error("no clear path: {0}")]
    NoClearPath(&'static str),
    #[error("the trolley move: {0}")]
    Trolley(#[from] PlanError),
}

/// How the two axes share the move.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Schedule {
    /// The trolley leaves as soon as the load will clear, the hoist lowers as soon as it
    /// can (path mode).
    Overlapped,
    /// Raise, then travel, then lower: each axis alone (the baseline).
    Sequential,
}

/// A planned path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPlan {
    pub request: PathRequest,
    /// The hoist's motion from t = 0.
    pub hoist: HoistMotion,
    /// The rope length the load is raised to [m].
    pub clear_length: f64,
    /// The hoist speed limit for this load [m/s].
    pub hoist_speed: f64,
    /// When the raise ends [s].
    pub raised: f64,
    /// When the trolley starts [s].
    pub release: f64,
    /// When the hoist starts down [s].
    pub lowering: f64,
    /// When the trolley's move ends (at rest on the target) [s].
    pub trolley_end: f64,
    /// When both axes are at rest on the target [s].
    pub duration: f64,
    /// The least predicted margin beyond the clearance [m].
    pub least_margin: f64,
    /// The controller's positioning acceleration [m/s^2]: how far a stop reaches.
    pub stop_acceleration: f64,
    /// The trolley's move from the release, as the prediction planned and checked it: the
    /// controller runs this plan (`Controller::schedule_plan`) rather than solving its own,
    /// whose solve from a state a hair off (the rope measured, not planned) may land on
    /// another of the frequency-robust move's solutions.
    pub trolley_plan: Option<Plan>,
    /// The predicted load along the move, every 0.05 s: what a new profile is checked
    /// against for the rest of the move ([`PathPlan::blocked_by`]).
    pub track: Vec<TrackPoint>,
}

/// The predicted load at one step of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Time since the request [s].
    pub t: f64,
    /// Trolley position [m], sway angle [rad], rope length [m].
    pub x: f64,
    pub phi: f64,
    pub lo: f64,
}

impl PathPlan {
    /// The first time from `from` [s] on at which the predicted load comes within
    /// `clearance` [m] (the sway allowance kept, the height and timing allowances not) of
    /// `profile`, or meets a bin without data: the rest of the move checked against a
    /// profile the PLC gave during it. `None`: the rest is clear.
    pub fn blocked_by(
        &self,
        profile: &Profile,
        geometry: &LoadGeometry,
        columns: &Columns,
        from: f64,
        sway_allowance: f64,
        clearance: f64,
    ) -> Option<f64> {
        self.track.iter().filter(|p| p.t >= from).find_map(|p| {
            let m = super::clearance::margin(
                profile,
                geometry,
                columns,
                p.x,
                p.phi,
                p.lo,
                sway_allowance,
                clearance,
            );
            (m.is_nan() || m < 0.0).then_some(p.t)
        })
    }

    /// The lowering's forecast for the trolley's stop: toward the start of the landing at
    /// the hoist speed (the landing's last metre hardly changes the sway mode).
    pub fn lowering_forecast(&self, landing_height: f64) -> HoistForecast {
        lowering_forecast(
            self.clear_length,
            self.request.target_length,
            landing_height,
            self.hoist_speed,
        )
    }
}

fn lowering_forecast(clear: f64, target: f64, landing_height: f64, speed: f64) -> HoistForecast {
    let toward = if target >= clear {
        (target - landing_height).max(clear)
    } else {
        target
    };
    HoistForecast {
        target: toward,
        speed,
        profile: None,
    }
}

/// The hoist forecast the executor schedules for the controller `t` [s] into the path
/// (`Controller::schedule_hoist`), and the path planner's prediction plans with: the
/// hoist's whole planned motion from `t` on (the raise, the hold, the lowering and the
/// landing), at the load's hoist speed.
pub(crate) fn scheduled_forecast(hoist: &HoistMotion, t: f64, speed: f64) -> HoistForecast {
    HoistForecast::planned(hoist.profile_from(t), speed)
}

/// What one prediction found.
#[derive(Debug, Clone, PartialEq)]
struct Outcome {
    /// Least margin over the run [m] (NaN: a bin without data was met).
    least: f64,
    /// When the trolley's move ended [s].
    trolley_end: f64,
    /// When everything ended [s].
    end: f64,
    /// The hoist's motion as run.
    hoist: HoistMotion,
    /// The trolley's plan made at the release.
    first_plan: Option<Plan>,
    /// The predicted load, every step.
    track: Vec<TrackPoint>,
}

impl Outcome {
    fn clear(&self) -> bool {
        self.least >= 0.0
    }
}

/// The path planner: the positioning planner of the controller's settings, the crane and
/// the path settings.
#[derive(Debug, Clone)]
pub struct PathPlanner {
    settings: PathSettings,
    params: CraneParams,
    controller: ControllerSettings,
    trolley: Planner,
}

impl PathPlanner {
    /// A planner for the crane `params` driven by a controller with `controller` settings.
    pub fn new(
        settings: PathSettings,
        controller: &ControllerSettings,
        params: CraneParams,
    ) -> Result<Self, SettingError> {
        settings.validate()?;
        Ok(Self {
            settings,
            params,
            controller: controller.clone(),
            trolley: positioning_planner(controller)?,
        })
    }

    pub fn settings(&self) -> &PathSettings {
        &self.settings
    }

    /// The sway mode the controller uses at rope length `lo` with `mass`.
    fn mode_fn(&self, mass: f64) -> impl Fn(f64) -> SwayMode {
        let s = &self.controller;
        let (params, model, lo_min, lo_max) = (
            self.params,
            s.frequency_model,
            s.cable_length_min,
            s.cable_length_max,
        );
        let m = mass.clamp(s.mass_min, s.mass_max);
        move |l: f64| sway_mode(&params, model, l.clamp(lo_min, lo_max), m)
    }

    fn check(&self, req: &PathRequest, profile: &Profile) -> Result<(), PathRefusal> {
        profile.check()?;
        let s = &self.controller;
        for (name, v, lo, hi) in [
            (
                "the trolley position",
                req.start,
                s.positioning.travel_min,
                s.positioning.travel_max,
            ),
            (
                "the trolley target",
                req.target,
                s.positioning.travel_min,
                s.positioning.travel_max,
            ),
            (
                "the rope length",
                req.start_length,
                s.cable_length_min,
                s.cable_length_max,
            ),
            (
                "the hoist target",
                req.target_length,
                s.cable_length_min,
                s.cable_length_max,
            ),
            ("the mass", req.mass, s.mass_min, s.mass_max),
        ] {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(PathRefusal::InvalidInput { name, value: v });
            }
        }
        Ok(())
    }

    /// The hoist motion: raise to `clear` at once, then (when `lowering` is given) lower
    /// from then to the target with the landing. Returns the motion and the raise's end.
    fn hoist(
        &self,
        req: &PathRequest,
        clear: f64,
        speed: f64,
        lowering: Option<f64>,
    ) -> (HoistMotion, f64) {
        let s = &self.settings;
        let a = s.hoist_acceleration;
        let mut m = HoistMotion::hold(req.start_length);
        let raised = m.push_move(0.0, clear, speed, a, 0.0);
        if let Some(t) = lowering {
            self.push_lowering(&mut m, t, req.target_length, clear, speed);
        }
        (m, raised)
    }

    /// Appends the lowering from `t` [s] to the target rope `to` [m]: at the hoist speed to
    /// the landing's start, then the last `landing_height` at the landing speed.
    fn push_lowering(&self, m: &mut HoistMotion, t: f64, to: f64, clear: f64, speed: f64) {
        let s = &self.settings;
        let a = s.hoist_acceleration;
        if to > clear {
            let landing_from = (to - s.landing_height - LANDING_LEAD).max(clear);
            if landing_from > clear {
                m.push_move(t, landing_from, speed, a, s.landing_speed);
                m.push_landing(to, s.landing_speed, a);
            } else {
                m.push_move(t, to, s.landing_speed, a, 0.0);
            }
        } else {
            m.push_move(t, to, speed, a, 0.0);
        }
    }

    /// Plans the path of `req` over `profile`.
    pub fn plan(
        &mut self,
        req: &PathRequest,
        profile: &Profile,
        schedule: Schedule,
    ) -> Result<PathPlan, PathRefusal> {
        self.check(req, profile)?;
        // The controller runs frequency-robust moves where nothing measures the sway, plain
        // ones where a sensor does (`Planner::set_robust_moves`): the prediction the same.
        self.trolley.set_robust_moves(!req.sway_sensor);
        let geometry = LoadGeometry::new(&self.params, &self.settings, req.mass);
        let columns = Columns::new(profile, &geometry, req.start, req.target);
        let clear = self.clear_length(
            req,
            profile,
            &geometry,
            &columns,
            self.settings.sway_allowance,
        )?;
        let speed = self.settings.hoist_speed(req.mass);
        let (_, raised) = self.hoist(req, clear, speed, None);
        let ctx = Context {
            req: *req,
            profile,
            geometry,
            columns,
            clear,
            speed,
        };
        let (release, lowering) = match schedule {
            Schedule::Overlapped => {
                let release = earliest(ANNOUNCE_DELAY.min(raised), raised, |t| {
                    Ok(self.predict(&ctx, t, None)?.clear())
                })?
                .ok_or(PathRefusal::NoClearPath(
                    "the trolley cannot leave clear of the profile even with the load raised first",
                ))?;
                // The trolley's plan is made at the release on the whole hoist motion
                // (the executor schedules it for the controller), so the lowering may
                // start anywhere: during the travel, during the stop, or once the trolley
                // is at rest (the landing itself waits for the trolley).
                let travelled = self.predict(&ctx, release, None)?;
                let from = raised.max(release);
                let last = travelled.trolley_end.max(from);
                earliest(from, last, |t| {
                    Ok(self.predict(&ctx, release, Some(t))?.clear())
                })?
                .map(|lowering| (release, lowering))
                .ok_or(PathRefusal::NoClearPath(
                    "the load cannot be lowered at the target clear of the bins beside it",
                ))?
            }
            Schedule::Sequential => {
                let travelled = self.predict(&ctx, raised, None)?;
                (raised, travelled.trolley_end.max(raised))
            }
        };
        let out = self.predict(&ctx, release, Some(lowering))?;
        if !out.clear() {
            return Err(PathRefusal::NoClearPath(
                "the predicted load comes within the clearance of the profile",
            ));
        }
        let duration = out.end.max(out.hoist.end_time());
        let hoist = out.hoist;
        Ok(PathPlan {
            request: *req,
            clear_length: clear,
            hoist_speed: speed,
            raised,
            release,
            lowering,
            trolley_end: out.trolley_end,
            duration,
            least_margin: out.least,
            stop_acceleration: self.controller.positioning.acceleration,
            trolley_plan: out.first_plan,
            track: out.track,
            hoist,
        })
    }

    /// The clear length: the longest rope that passes over the corridor's highest bin with
    /// the clearance (and no longer than the rope now).
    fn clear_length(
        &self,
        req: &PathRequest,
        profile: &Profile,
        g: &LoadGeometry,
        columns: &Columns,
        allowance: f64,
    ) -> Result<f64, PathRefusal> {
        let s = &self.settings;
        let floor = columns.target_floor(profile);
        if g.drop(req.target_length) + g.stretch > g.drop(floor) + FLOOR_TOLERANCE {
            return Err(PathRefusal::TargetBelowProfile {
                target_length: req.target_length,
                floor,
            });
        }
        // The corridor: the load's width, the allowance and the swing of a speed change
        // (the load hangs back or ahead by the pendulum length times the angle).
        let sway = CLEAR_SWAY_FACTOR * self.controller.positioning.acceleration / self.params.g;
        let swing = g.offset(req.start_length.max(req.target_length), sway);
        let half = g.half_width + allowance + if allowance > 0.0 { swing } else { 0.0 };
        let lo = req.start.min(req.target) - half;
        let hi = req.start.max(req.target) + half;
        if lo < profile.start() || hi > profile.end() {
            return Err(PathRefusal::OutsideProfile {
                from: lo,
                to: hi,
                start: profile.start(),
                end: profile.end(),
            });
        }
        let deepest = profile.deepest_over(lo, hi);
        let vertical = s.clearance + s.height_allowance + g.half_width * sway;
        let drop = g.drop(deepest) - g.stretch - vertical;
        let needed = (drop.max(0.0).powi(2) + g.c * g.c).sqrt();
        let shortest = self.controller.cable_length_min;
        if !(drop > 0.0 && needed >= shortest) {
            return Err(PathRefusal::NotClearable { needed, shortest });
        }
        Ok(needed.min(req.start_length))
    }
}

/// What one plan's predictions share.
struct Context<'a> {
    req: PathRequest,
    profile: &'a Profile,
    geometry: LoadGeometry,
    columns: Columns,
    clear: f64,
    speed: f64,
}

/// The earliest time in [lo, hi] at which `feasible` holds, by bisection (assuming it
/// holds from some time on); `None` when it does not hold at `hi`.
fn earliest(
    lo: f64,
    hi: f64,
    mut feasible: impl FnMut(f64) -> Result<bool, PathRefusal>,
) -> Result<Option<f64>, PathRefusal> {
    let hi = hi.max(lo);
    if !feasible(hi)? {
        return Ok(None);
    }
    if feasible(lo)? {
        return Ok(Some(lo));
    }
    let (mut a, mut b) = (lo, hi);
    for _ in 0..BISECTIONS {
        let m = 0.5 * (a + b);
        if feasible(m)? {
            b = m;
        } else {
            a = m;
        }
    }
    Ok(Some(b))
}

mod predict;
mod rigid;

#[cfg(test)]
mod tests;
