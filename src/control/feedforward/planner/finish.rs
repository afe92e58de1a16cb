//! Finishing a plan: the prediction to rest recorded in it, and the final checks (on
//! target, no sway, within the limits) before a plan is handed out.

use super::layout::Base;
use super::plan::{Plan, PlanKind};
use super::{
    PlanError, Planner, EVAL_MARGIN, HOLD_SWAY, MAX_DURATION, POSITION_TOLERANCE, SWAY_TOLERANCE,
};

impl Planner {
    /// Runs the finished plan to rest and records the prediction.
    pub(super) fn finish_with_prediction(
        &self,
        b: &Base,
        mut plan: Plan,
        kind: PlanKind,
        cruise: f64,
        iterations: u32,
    ) -> Plan {
        let k = self
            .grid
            .ceil_k(plan.duration() + 10.0 * self.drive_lag() + EVAL_MARGIN);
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
    pub(super) fn accept_target(&self, plan: Plan, target: f64) -> Result<Plan, PlanError> {
        // The final run stops at a different grid point than the solver's last evaluation:
        // allow for that.
        let limit = if plan.kind == PlanKind::Hold {
            HOLD_SWAY
        } else {
            2.0 * SWAY_TOLERANCE
        };
        self.accept_with_sway_limit(plan, target, limit)
    }

    /// [`Self::accept_target`] with an explicit sway limit (a plan whose last part holds
    /// keeps the sway the first part leaves).
    pub(super) fn accept_with_sway_limit(
        &self,
        plan: Plan,
        target: f64,
        sway_limit: f64,
    ) -> Result<Plan, PlanError> {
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
    pub(super) fn check_limits(&self, plan: &Plan) -> Result<(), PlanError> {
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
}
