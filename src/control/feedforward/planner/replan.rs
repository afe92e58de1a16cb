//! Replanning a running plan: keep its speed change and solve the stop again, plan
//! afresh, or as the last resort finish it and then move.

use super::layout::Base;
use super::plan::{Plan, PlanKind};
use super::{PlanError, PlanStart, Planner, SwayMode};

impl Planner {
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
        mode: &dyn Fn(f64) -> SwayMode,
    ) -> Result<Plan, PlanError> {
        let continued = self.continue_speed_change(previous, elapsed, start, target, mode);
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
                .finish_previous_then_move(previous, elapsed, start, target, mode)
                .map_err(|_| e),
        }
    }

    /// The last resort of a replan: the previous plan runs to its end (at rest, no sway, at
    /// its target), then a fresh move from there.
    pub(super) fn finish_previous_then_move(
        &mut self,
        previous: &Plan,
        elapsed: f64,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> SwayMode,
    ) -> Result<Plan, PlanError> {
        if previous.kind() != PlanKind::Target || !(elapsed.is_finite() && elapsed >= 0.0) {
            return Err(PlanError::Infeasible {
                reason: "the previous plan cannot be continued",
            });
        }
        start.validate()?;
        self.followed_by_move(start, previous.shifted(elapsed), 0, target, mode)
    }

    /// The first replan candidate: the previous plan's speed change kept as planned from
    /// `elapsed` on, only the stop solved again for the new target and forecast.
    pub(super) fn continue_speed_change(
        &mut self,
        previous: &Plan,
        elapsed: f64,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> SwayMode,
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
        self.grid.build(start.rope_length, start.hoist, mode)?;
        self.build_detuned(start, mode);
        let lag = self.drive_lag();
        let b = Base {
            state: self.grid.start_state(start.trolley, start.sway),
            release: speed_change,
            v_eff: start.trolley.v + lag * start.trolley.a + speed_change.moments().0,
            t_r: speed_change.duration(),
        };
        if !(b.v_eff.abs() >= 1e-6 && b.v_eff.abs() <= self.limits.max_speed * (1.0 + 1e-9)) {
            return Err(not_now);
        }
        let (m, _) = self.nominal_move(start, &b, b.v_eff);
        let m = self
            .closed_form_stop(start, &b, target, m, &b.release, b.state)
            .ok_or(not_now)?;
        self.refine_with_newton(start, &b, target, m)
    }
}
