//! Positioning mode of the two-degree-of-freedom law: the move planned to the PLC's target
//! from the measured state, run cycle by cycle as the reference, replanned when the rope
//! strays from the plan's hoist forecast, and dropped the moment the operator moves the
//! joystick. Methods of [`TwoDof`]; docs/control.md, "Positioning mode".

use super::*;

/// A plan being executed.
#[derive(Debug, Clone, Copy)]
pub(super) struct RunningPlan {
    pub(super) plan: Plan,
    /// Time since the plan started [s].
    pub(super) t: f64,
    /// The rope length at the start and the hoist forecast the plan was made with.
    rope_length: f64,
    hoist: Option<HoistForecast>,
    /// Replans made because the rope did not follow the forecast.
    pub(super) replans: u32,
}

impl RunningPlan {
    pub(super) fn new(plan: Plan, start: &PlanStart) -> Self {
        Self {
            plan,
            t: 0.0,
            rope_length: start.rope_length,
            hoist: start.hoist,
            replans: 0,
        }
    }

    /// The rope length the plan expects now [m].
    pub(super) fn expected_length(&self) -> f64 {
        match self.hoist {
            Some(h) => h.length_after(self.rope_length, self.t),
            None => self.rope_length,
        }
    }
}

/// The rope may stray this far [m] from the plan's forecast (a hoist that starts late, or
/// changes speed) before the move is replanned from where it is.
pub(crate) const REPLAN_LENGTH: f64 = 0.5;

/// Replans of one move at most, for the rope straying from the forecast.
pub(crate) const MAX_REPLANS: u32 = 3;

/// A move that lowers the load by more than this [m] is planned insensitive to a
/// frequency error even with a sway sensor ([`robust_moves_wanted`]).
pub(super) const ROBUST_LOWERING: f64 = 1.0;

/// Whether the next plan is to be insensitive to a sway-frequency error at a price in time
/// (`Planner::set_robust_moves`): where nothing measures the sway, and where the move
/// lowers the load. With a sensor the feedback takes a model's frequency error out of a
/// plain move at constant rope length (<= 50 mm on the grid with the plant's period 2 %
/// off) and while raising (<= 18 mm), not while lowering: the stop comes on the long rope,
/// whose slow mode the feedback damps least per second, after a forecast that carried
/// the error through the whole lowering (77-85 mm 5 s after the stop, 18 -> 30 m and
/// 15 -> 35 m with the period 2 % off; robust: 5-40 mm, 1.2-2.9 s later, within the
/// transfer goal).
pub(super) fn robust_moves_wanted(i: &LawInputs) -> bool {
    i.measurement.is_none()
        || i.hoist
            .is_some_and(|h| h.final_target() > i.rope_length + ROBUST_LOWERING)
}

/// How far past a ZV stop's end point the move that replaces it may take the trolley on
/// the way [m] (`TwoDof::withdrawn_stop`).
const STOP_OVERSHOOT: f64 = 0.3;
/// Plans tried for that move.
const STOP_TRIES: usize = 6;

/// A target refused is planned again this often [s] once the crane is at rest with the
/// load still (`TwoDof::refused_target_due`).
const REFUSED_RETRY: f64 = 1.0;

/// The lowest and highest trolley position along `plan` from `start` [m]: the command
/// stepped every 10 ms on an ideal drive (the drive's lag left out: it delays the path by
/// the lag, a few centimetres at the stop's speed).
fn excursion(plan: &Plan, start: &PlanStart) -> (f64, f64) {
    const DT: f64 = 0.01;
    let mut trolley = start.trolley;
    let (mut lo, mut hi) = (trolley.x, trolley.x);
    let steps = (plan.duration() / DT).ceil().min(1e5) as usize;
    for k in 0..steps {
        trolley.step(plan.command_mean(k as f64 * DT, DT), 0.0, DT);
        lo = lo.min(trolley.x);
        hi = hi.max(trolley.x);
    }
    (lo, hi)
}

impl TwoDof {
    /// Positioning mode for one engaged cycle; returns false when the cycle is joystick
    /// mode instead (no positioning request, or the operator moved the joystick: the
    /// operator always wins, the plan is dropped at once).
    pub(super) fn positioning_step(&mut self, i: &LawInputs, mode: &SwayMode) -> bool {
        let operator_moves = i.operator_moves;
        if self.return_plan {
            if operator_moves || i.positioning {
                // The operator (or a positioning request) takes over from the return.
                self.drop_return();
            } else if self
                .plan
                .is_some_and(|p| p.t >= p.plan.duration() && self.reference.v.abs() <= REST_SPEED)
            {
                // Arrived: joystick mode from here, with the operator's path at rest on the
                // reference (run_plan kept it there).
                self.plan = None;
                self.planned_for = None;
                self.return_plan = false;
                self.clear_shaper();
                return false;
            } else {
                return self.run_plan(i, mode);
            }
        }
        if operator_moves || !i.positioning {
            // The shaped stop of a withdrawn request (below) runs to its end: planning it
            // again every cycle would restart its jerk ramp each time, and the trolley
            // would coast on instead of stopping.
            let stopping = !operator_moves
                && self.planned_for.is_some_and(|(t, _)| t.is_nan())
                && self.plan.is_some_and(|p| p.t < p.plan.duration());
            if stopping {
                return self.run_plan(i, mode);
            }
            self.target_refused = false;
            self.planned_for = None;
            if let Some(p) = self.plan.take() {
                // Hand the motion to joystick mode where the reference is; a running plan
                // that lost its request (not the joystick) ends in a shaped stop.
                self.operator = OperatorMotion {
                    position: self.reference.x,
                    velocity: self.reference.v,
                };
                self.previous_demand = 0.0;
                self.clear_shaper();
                if !operator_moves && p.t < p.plan.duration() {
                    let start = self.plan_start(i, false);
                    let stop = self.withdrawn_stop(&start, i.mode_at);
                    self.plan = Some(RunningPlan::new(stop, &start));
                    self.planned_for = Some((f64::NAN, None));
                    return self.run_plan(i, mode);
                }
            }
            return false;
        }
        // Where the rope ends: a scheduled hoist that moves on to its next leg is the
        // same request, not a new target.
        let hoist_target = i.hoist.map(|h| h.final_target());
        let request = i.target.map(|t| (t, hoist_target));
        let changed = match (request, self.planned_for) {
            (None, _) => false,
            (Some(_), None) => true,
            (Some((t, h)), Some((t0, h0))) => {
                (t - t0).abs() > TARGET_CHANGE
                    || t0.is_nan()
                    // A new hoist target is a reason to replan; one that goes away (the hoist
                    // arrived) is not.
                    || match (h, h0) {
                        (Some(a), Some(b)) => (a - b).abs() > TARGET_CHANGE,
                        (Some(_), None) => true,
                        _ => false,
                    }
            }
        };
        let retry = !changed && request.is_some() && self.refused_target_due(i, mode);
        if changed || retry {
            if let Some((target, hoist)) = request {
                self.planned_for = Some((target, hoist.or(self.planned_for.and_then(|p| p.1))));
                let fresh = !self.moving();
                let start = self.plan_start(i, fresh);
                self.planner.set_robust_moves(robust_moves_wanted(i));
                let inside = target >= self.travel.0 && target <= self.travel.1;
                let planned = match (inside, i.scheduled_plan) {
                    // The caller's checked move (path mode), for a trolley at rest.
                    (true, Some(p)) if fresh => Some(p),
                    (true, _) => self.planner.plan(&start, target, i.mode_at).ok(),
                    (false, _) => None,
                };
                self.target_refused = planned.is_none();
                self.refused_wait = REFUSED_RETRY;
                let plan = match planned {
                    Some(p) => Some(p),
                    // Refused or unsolvable: a moving trolley gets a shaped stop; one at
                    // rest stays where it is.
                    None if self.moving() || self.reference.v.abs() > REST_SPEED => {
                        Some(self.planner.shaped_stop(&start, i.mode_at))
                    }
                    None => None,
                };
                if let Some(plan) = plan {
                    if fresh {
                        // The plan cancels the sway already there: the reference starts
                        // from the observed swing, so the error starts at zero.
                        self.reference_sway = start.sway;
                        self.fade = 1.0;
                    }
                    self.plan = Some(RunningPlan::new(plan, &start));
                }
            }
        }
        if self.plan.is_none() {
            // Positioning requested but nothing to run (no target yet, or refused at rest):
            // hold still on the reference.
            self.advance_reference(0.0, i.dt, mode);
            self.update_fade(false, i.dt);
            return true;
        }
        self.run_plan(i, mode)
    }

    /// A refused target is due to be planned again: the trolley and the reference at rest,
    /// nothing running, the load within [`HOLD_SWING`] of still, and [`REFUSED_RETRY`] since
    /// the last try. A target refused because no sway-free plan reached it from a moving,
    /// swinging state (a PLC's own move handed back mid-way) was never tried again: the
    /// crane stopped 18.7 m short of a target the PLC still requested, for good.
    fn refused_target_due(&mut self, i: &LawInputs, mode: &SwayMode) -> bool {
        if !self.target_refused {
            return false;
        }
        self.refused_wait -= i.dt.max(0.0);
        let idle = self.plan.is_none_or(|p| p.t >= p.plan.duration());
        idle && self.refused_wait <= 0.0
            && i.v.abs() < AT_REST_SPEED
            && self.reference.v.abs() <= REST_SPEED
            && self.swing(mode) <= HOLD_SWING
    }

    /// The stop of a running move whose request was withdrawn (path mode's monitor, a
    /// stale profile): the planner's shaped stop, whose two pulses cancel the sway there is;
    /// where none fits it is a ZV stop, which leaves that sway as it is. Then a move from
    /// the same state to the ZV stop's end point, which cancels it, when the planner finds
    /// one that goes no further along the way than [`STOP_OVERSHOOT`] past that end point.
    /// (The stale-profile stop began in the move's own swing, 1.7 m while raising: the ZV
    /// stop left 1.55 m at rest, and damping it moved the trolley 3.3 m.)
    fn withdrawn_stop(&mut self, start: &PlanStart, mode_at: &dyn Fn(f64) -> SwayMode) -> Plan {
        let stop = self.planner.shaped_stop(start, mode_at);
        if stop.kind() != PlanKind::ZvStop {
            return stop;
        }
        let end = stop.end_position();
        let dir = if start.trolley.v >= 0.0 { 1.0 } else { -1.0 };
        // The cancelling move swings the trolley past its end point: its target is drawn
        // back (a secant on how far past, against the target), [`STOP_TRIES`] plans at most.
        let mut target = end;
        let mut last: Option<(f64, f64)> = None;
        for _ in 0..STOP_TRIES {
            let Ok(plan) = self.planner.plan(start, target, mode_at) else {
                return stop;
            };
            let (lo, hi) = excursion(&plan, start);
            let past = if dir > 0.0 { hi - end } else { end - lo };
            if !(past.is_finite() && plan.kind() == PlanKind::Target) {
                return stop;
            }
            if past <= STOP_OVERSHOOT {
                return plan;
            }
            let slope = last
                .map(|(t0, p0)| (past - p0) / (dir * (target - t0)))
                .filter(|k| k.is_finite() && *k > 0.1)
                .unwrap_or(1.0);
            last = Some((target, past));
            target -= dir * (past - 0.5 * STOP_OVERSHOOT) / slope;
        }
        stop
    }

    pub(super) fn plan_start(&self, i: &LawInputs, fresh: bool) -> PlanStart {
        // The forecast holds the rope until the hoist is seen moving: the hoist may start
        // seconds after its target is announced, and a forecast that starts it at once
        // plans the stop for a rope that is not there (the move is replanned once the
        // rope leaves the held length).
        // A scheduled hoist (path mode's own) is planned with from the start.
        let hoist = i
            .hoist
            .filter(|_| i.hoist_scheduled || i.hoist_rate.abs() > HOIST_MOVING);
        PlanStart {
            trolley: self.reference,
            command: self.feedforward,
            sway: if fresh {
                self.observer.sway()
            } else {
                self.reference_sway
            },
            rope_length: i.rope_length,
            hoist,
        }
    }

    pub(super) fn run_plan(&mut self, i: &LawInputs, mode: &SwayMode) -> bool {
        let Some(mut p) = self.plan else {
            return false;
        };
        let strayed = (i.rope_length - p.expected_length()).abs() > REPLAN_LENGTH;
        if strayed && p.replans < MAX_REPLANS && p.t + 1.0 < p.plan.duration() {
            if let Some((target, _)) = self.planned_for.filter(|f| f.0.is_finite()) {
                let start = self.plan_start(i, false);
                self.planner.set_robust_moves(robust_moves_wanted(i));
                p.replans += 1;
                p.rope_length = start.rope_length;
                p.hoist = start.hoist;
                if let Ok(plan) = self.planner.replan(&p.plan, p.t, &start, target, i.mode_at) {
                    p.plan = plan;
                    p.t = 0.0;
                } else {
                    // Keep the plan in hand; its forecast restarts from here.
                    p.rope_length = i.rope_length;
                }
            }
        }
        let u = p.plan.command_mean(p.t, i.dt);
        p.t += i.dt;
        self.plan = Some(p);
        // Keep the joystick state on the reference (bumpless operator takeover).
        self.operator = OperatorMotion {
            position: self.reference.x,
            velocity: self.reference.v,
        };
        self.previous_demand = 0.0;
        let running = p.t < p.plan.duration() || self.reference.v.abs() > REST_SPEED;
        if running && self.fade <= 0.0 {
            // A replan or stop from rest after the fade: keep the reference sway as is.
            self.fade = 1.0;
        }
        self.advance_reference(u, i.dt, mode);
        self.update_fade(running, i.dt);
        true
    }
}
