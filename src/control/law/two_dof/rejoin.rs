//! The return to ACTIVE after an interruption (a fault, a SHADOW or OFF hand-over): the
//! rejoin onto the operator's path, the return planned from the trolley's state once the
//! operator and the path are at rest, and a planned move carried through the interruption
//! and replanned from the measured state. Methods of [`TwoDof`]; docs/control.md, "Through
//! a fault".

use super::gap_pulse::PULSE_SPEED;
use super::*;

/// A gap below this share of `authority.position_error` at the rejoin is the feedback's
/// to close (its position term is linear there, and so short a bypass leaves little
/// swing), not a pulse's. Pulses on gaps of 0.06-0.17 m did worse than the feedback: with
/// a rope-length lie still on at the rejoin, the held trolley followed the sway error the
/// wrong model made (0.38 m outside the band instead of 0.09 m).
const MIN_GAP_SHARE: f64 = 0.5;

/// The hold on the path after a gap pulse ends once the swing relative to the reference is
/// below this [m] (what a clean move leaves).
pub(super) const HOLD_SWING: f64 = 0.05;

/// The LQR's position weight [1/m^2] while the trolley is held on the path after a rejoin
/// mid-move (`controller.lqr.q_position` is 0.3 by default). Damping the swing a bypass
/// ramp left costs the trolley displacement; with the joystick weight the trolley drifted
/// 1 m ahead of the path while it did (and, beyond the feedback's position saturation,
/// crept back at 8 cm/s after the stop). Measured on the mid-move hazard rows (worst row
/// outside the band, with pulses on every gap above 5 cm): 1 -> 0.83 m (the velocity
/// scale x1.5), 2 -> 0.32 m, 3 -> 0.38 m, 10 -> 0.55 m (both a rope-length lie still on
/// at the rejoin), 40 (the positioning weight) limit-cycled against the acceleration limit
/// on that row (5.4 m). With the gaps below [`MIN_GAP_SHARE`] left to the feedback, 3
/// leaves every row within 0.15 m.
pub(super) const HOLD_Q_POSITION: f64 = 3.0;

/// After the planner found no return from the trolley's state, it is tried again this much
/// later [s] (a plan search costs far more than a cycle; the state changes slowly).
const RETURN_RETRY: f64 = 0.5;

/// A return after a rejoin is planned when the load still swings by more than this [m]
/// relative to the reference once the operator is at rest (a clean move leaves <= 50 mm;
/// below this the feedback damps a swing better than a plan from its estimate does).
const RETURN_SWING: f64 = 0.3;

/// A trolley left short of both paths (behind the shaped path and the operator's own, in
/// the direction the path still moves) rejoins a path up to this share of
/// `authority.envelope_position` away, where any other gap beyond `rejoin_distance` is
/// dropped. Driving it on toward the path takes it only where the operator sent it, and
/// dropping the gap moved the operator's end point back by it: a velocity lie held 10 s
/// mid-move (the PLC's bypass keeps the shaper's lag behind the operator's path and brakes
/// at the operator's time) ended 0.22-1.18 m short of where the operator stopped. Half the
/// envelope leaves the other half to the feedback's transient on the way.
const SHORT_REJOIN_SHARE: f64 = 0.5;

impl TwoDof {
    /// Entering ACTIVE: the reference is where the operator's path put it, which after a
    /// bypass need not be where the trolley is. The feedback (saturated) brings the trolley
    /// onto it; a gap beyond `authority.rejoin_distance` is dropped by moving the path.
    pub(super) fn rejoin(&mut self, i: &LawInputs, mode: &SwayMode) {
        let reanchor = std::mem::take(&mut self.reanchor);
        // A positioning move, or a return interrupted again, is replanned from the trolley
        // (a return after the envelope was left is not: the path starts at the trolley).
        if self.plan.is_some() && (i.positioning || (self.return_plan && !reanchor)) {
            self.replan_from_trolley(i, reanchor);
            return;
        }
        if reanchor {
            // After the envelope was left the old path is where the daemon's authority
            // ended: the path starts again at the trolley, and the operator's speed (the
            // PLC's ramp) is shaped from there.
            self.follow_trolley(i, mode);
            return;
        }
        let gap = i.x - self.reference.x;
        // A parked trolley with the operator at rest is never driven toward a path left
        // elsewhere (a re-homed encoder, a move the PLC finished on its own).
        let r = if self.all_at_rest(i) {
            0.0
        } else if self.short_of_the_operator(i.x) {
            self.authority
                .rejoin_distance
                .max(SHORT_REJOIN_SHARE * self.authority.envelope_position)
        } else {
            self.authority.rejoin_distance
        };
        let shift = gap - gap.clamp(-r, r);
        if shift != 0.0 && shift.is_finite() {
            self.reference.x += shift;
            self.operator.position += shift;
        }
        // (not when the path had to be moved: a SHADOW or OFF hand-over leaves the whole
        // shaper lag, and a pulse over the rejoin distance in the operator's braking took
        // the trolley outside the envelope: FAULT `authority_exceeded`, 8.1 m beyond the
        // operator's end point instead of 3.1 m)
        if r > 0.0 && shift == 0.0 && !self.operator_at_rest(i) {
            self.close_gap(i.x - self.reference.x, i.v);
        }
        // A return is planned (once the operator and the path are at rest) when the trolley
        // may be off the path, and also when the load swings: a bypass stop can leave a
        // parked trolley with a metre of swing, which the saturated feedback then damps
        // wherever that takes the trolley and leaves it to creep back at its saturated
        // speed (a velocity lie whose fault lasted 39 s: 1.1 m of swing, 3 m off the
        // re-anchored path, 8.5 cm/s for more than 30 s).
        self.returning = r > 0.0 || self.swing(mode) > RETURN_SWING;
        self.return_wait = 0.0;
    }

    /// Whether a trolley at `x` [m] is short of both the shaped path and the operator's own
    /// path while the shaped path still moves away from it: what is left of the move is
    /// ahead of the trolley, toward where the operator sent it.
    fn short_of_the_operator(&self, x: f64) -> bool {
        let v = self.reference.v;
        if !(v.abs() >= AT_REST_SPEED && x.is_finite()) {
            return false;
        }
        let ahead = |p: f64| (p - x) * v.signum();
        ahead(self.reference.x) > 0.0 && ahead(self.operator.position) >= ahead(self.reference.x)
    }

    /// The operator still moves and the trolley is `gap` [m] off the shaped path (within
    /// the rejoin distance): the path is put on the trolley and the gap given back by a
    /// speed pulse through the shaper ([`GapPulse`]), during the move rather than after
    /// the stop. A pulse against the operator's direction (the trolley ahead: the bypass
    /// ramp ran it at the operator's unshaped speed) slows the path; one with it only when
    /// the operator's speed leaves room for the whole pulse below `limits.max_speed`
    /// (else the return after the operator's stop takes the trolley there). Only for a
    /// trolley that moves with the operator (`speed` [m/s], as the bypass ramp leaves it):
    /// one that does not follow the drive is the consistency check's, not a pulse's.
    fn close_gap(&mut self, gap: f64, speed: f64) {
        if !(gap.is_finite() && gap.abs() > MIN_GAP_SHARE * self.authority.position_error) {
            return;
        }
        let moving = self.operator.velocity;
        if !(speed * moving > 0.0 && speed.abs() >= AT_REST_SPEED) {
            return;
        }
        let slowing = gap * moving > 0.0;
        let room = self.max_speed - moving.abs().max(self.reference.v.abs());
        if !(slowing || room >= PULSE_SPEED) {
            return;
        }
        self.reference.x += gap;
        self.gap_pulse.add(-gap, PULSE_SPEED);
        self.hold_on_path = self.lqr_hold.is_some();
    }

    /// The load's swing relative to the reference [m]: the observed sway less the
    /// reference's (faded), as an amplitude at the payload.
    pub(super) fn swing(&self, mode: &SwayMode) -> f64 {
        let obs = self.observer.sway();
        let f = self.fade;
        let e = obs.phi - f * self.reference_sway.phi;
        let e_rate = obs.rate - f * self.reference_sway.rate;
        e.hypot(e_rate / mode.omega) / mode.coupling
    }

    /// The return after a rejoin in joystick mode: once the operator and the path are at
    /// rest, a trolley that is still off the path (beyond the feedback's saturations, or
    /// with the load swinging) is taken to the path's end by a plan from its measured state
    /// and the observed sway: sway-free and at the plan's pace, where the
    /// saturated feedback alone crept the last metres at its saturated speed for a minute
    /// and more (a 2 s fault in the braking phase of a 2.6 m/s move: 6 m at 8.7 cm/s).
    ///
    /// The same when the trolley is found off the path beyond the feedback's position
    /// saturation (and within the rejoin distance) with the operator and the path at rest,
    /// rejoin or not: damping a swing the rejoin found small (0.26 m after a 60 s fault)
    /// can take the trolley that far, and the saturated feedback would creep it back
    /// (8.5 cm/s for 20 s and more).
    pub(super) fn plan_return(&mut self, i: &LawInputs) {
        if self.plan.is_some() || i.operator_moves {
            return;
        }
        // (within the rejoin distance and the speed saturation only: a reading far from the
        // path is the envelope's to refuse, never a return's to follow)
        let dx = (i.x - self.reference.x).abs();
        let off = dx > self.authority.position_error
            && dx <= self.authority.rejoin_distance
            && (i.v - self.reference.v).abs() <= self.authority.speed_error;
        if !(self.returning || off) {
            return;
        }
        // The path's end is known once the operator and the shaped path are both at rest:
        // that end (where the feedback would take the trolley) is where the return goes.
        let path_at_rest = self.reference.v.abs() <= REST_SPEED
            && !self.shaper.pending()
            && !self.gap_pulse.active()
            && self.speed_debt.abs() <= 1e-9;
        if !(self.operator_at_rest(i) && path_at_rest) {
            return;
        }
        if self.return_wait > 0.0 {
            self.return_wait -= i.dt.max(0.0);
            return;
        }
        let mode = i.mode;
        let obs = self.observer.sway();
        let swing = self.swing(&mode);
        let strayed = (i.x - self.reference.x).abs() > self.authority.position_error
            || (i.v - self.reference.v).abs() > self.authority.speed_error
            || swing > RETURN_SWING;
        let target = self.reference.x;
        let inside = target >= self.travel.0 && target <= self.travel.1;
        if !(strayed && inside && target.is_finite()) {
            // On the path (the feedback closed the gap), or nowhere to go: done.
            self.returning = false;
            return;
        }
        let a = self.observer.trolley_acceleration();
        let hoist = i.hoist.filter(|_| i.hoist_rate.abs() > HOIST_MOVING);
        let start = PlanStart {
            trolley: LaggedTrolley { x: i.x, v: i.v, a },
            command: a,
            sway: obs,
            rope_length: i.rope_length,
            hoist,
        };
        self.planner
            .set_robust_moves(positioning::robust_moves_wanted(i));
        let Ok(plan) = self.planner.plan(&start, target, i.mode_at) else {
            // No plan from this state (a trolley still moving fast under a big swing has
            // no sway-free way to the end point yet): the feedback goes on, and the return
            // is tried again a moment later.
            self.return_wait = RETURN_RETRY;
            return;
        };
        self.reference = start.trolley;
        self.reference_sway = start.sway;
        self.feedforward = a;
        self.speed_debt = 0.0;
        self.fade = 1.0;
        self.clear_shaper();
        self.plan = Some(RunningPlan::new(plan, &start));
        self.planned_for = Some((target, None));
        self.return_plan = true;
        self.returning = false;
    }

    /// The operator moves again during a return: the return is dropped and joystick mode
    /// goes on from the operator's own motion, at rest on the end point the return was
    /// heading for. The reference is put back there (as if no return had been planned)
    /// and the saturated feedback takes the trolley onto the path; the operator's next
    /// stop plans a return again if the trolley is still off it.
    pub(super) fn drop_return(&mut self) {
        let target = self.planned_for.map_or(self.reference.x, |p| p.0);
        self.plan = None;
        self.planned_for = None;
        self.return_plan = false;
        self.reference = LaggedTrolley::at_rest(target);
        self.reference_sway = Oscillator::REST;
        self.feedforward = 0.0;
        self.speed_debt = 0.0;
        self.operator = OperatorMotion {
            position: target,
            velocity: 0.0,
        };
        self.previous_demand = 0.0;
        self.clear_shaper();
        self.returning = true;
        self.return_wait = 0.0;
    }

    /// A running plan advanced by `dt` while the daemon does not drive: the reference stays
    /// where the plan would have the trolley.
    pub(super) fn carry_plan(&mut self, dt: f64, mode: &SwayMode) {
        if let Some(mut p) = self.plan {
            let u = p.plan.command_mean(p.t, dt);
            p.t += dt;
            self.plan = Some(p);
            self.advance_reference(u, dt, mode);
        }
    }

    /// The return to ACTIVE in the middle of a planned move: the PLC drove meanwhile, so the
    /// move is replanned from the measured trolley and the observed sway, continuing the
    /// interrupted plan where it can (its speed change's sway cancellation is under way);
    /// a shaped stop when no plan reaches the target.
    pub(super) fn replan_from_trolley(&mut self, i: &LawInputs, reanchor: bool) {
        let (Some(p), Some((target, _))) =
            (self.plan, self.planned_for.filter(|f| f.0.is_finite()))
        else {
            return;
        };
        // Still close to the plan (a short bypass): the plan goes on and the feedback, well
        // inside its saturation, closes the gap. A plan solved again from a state a little
        // off its own can need a speed the limits refuse, and the fresh plan from mid-pulse
        // has to cancel the sway the interrupted pulse pair was about to cancel itself.
        let near = (i.x - self.reference.x).abs() <= 0.5 * self.authority.position_error
            && (i.v - self.reference.v).abs() <= 0.5 * self.authority.speed_error
            && !reanchor;
        if near {
            return;
        }
        let a = self.observer.trolley_acceleration();
        let hoist = i.hoist.filter(|_| i.hoist_rate.abs() > HOIST_MOVING);
        let start = PlanStart {
            trolley: LaggedTrolley { x: i.x, v: i.v, a },
            // The command the interrupted plan has now (the drive's acceleration follows
            // it within the lag): a continued plan starts from it without a step.
            command: p.plan.command(p.t),
            sway: self.observer.sway(),
            rope_length: i.rope_length,
            hoist,
        };
        self.planner
            .set_robust_moves(positioning::robust_moves_wanted(i));
        let plan = match self.planner.replan(&p.plan, p.t, &start, target, i.mode_at) {
            Ok(plan) => plan,
            Err(_) => {
                self.target_refused = !self.return_plan;
                self.planner.shaped_stop(&start, i.mode_at)
            }
        };
        self.reference = start.trolley;
        self.reference_sway = start.sway;
        self.feedforward = a;
        self.speed_debt = 0.0;
        self.fade = 1.0;
        self.plan = Some(RunningPlan::new(plan, &start));
    }
}
