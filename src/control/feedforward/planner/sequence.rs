//! Plans of two parts: a first motion that ends at rest (a shaped stop, or the previous
//! plan), then a fresh move from where it ends, predicted as a whole.

use super::layout::Base;
use super::plan::{Plan, PlanKind, Pulse, MAX_PULSES};
use super::{PlanError, PlanStart, Planner, SwayMode, EVAL_MARGIN, HOLD_SWAY, SWAY_TOLERANCE};

impl Planner {
    /// The fallback of [`Planner::plan`] for a moving trolley: a solved shaped stop, then a
    /// fresh move from rest.
    pub(super) fn stop_then_move(
        &mut self,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> SwayMode,
    ) -> Result<Plan, PlanError> {
        let moving = (start.trolley.v + self.drive_lag() * start.trolley.a).abs() > 1e-3;
        let stop = self.shaped_stop(start, mode);
        if !moving || stop.kind() != PlanKind::ShapedStop {
            return Err(PlanError::Infeasible {
                reason: "no shaped stop to start from",
            });
        }
        let iterations = stop.iterations();
        self.followed_by_move(start, stop, iterations, target, mode)
    }

    /// `first` (ending at rest) from `start`, then a fresh move from where it ends to
    /// `target`; the prediction is of the whole. `first_iterations`: the Newton updates that
    /// made `first` (0 when it is the previous plan's rest).
    pub(super) fn followed_by_move(
        &mut self,
        start: &PlanStart,
        first: Plan,
        first_iterations: u32,
        target: f64,
        mode: &dyn Fn(f64) -> SwayMode,
    ) -> Result<Plan, PlanError> {
        let not_now = PlanError::Infeasible {
            reason: "too many pulses to finish the previous motion first",
        };
        if first.pulses().len() + 4 > MAX_PULSES {
            return Err(not_now);
        }
        let hoist = start.hoist;
        self.grid.build(start.rope_length, hoist, mode)?;
        let state = self.grid.start_state(start.trolley, start.sway);
        let k_end = self
            .grid
            .ceil_k(first.duration() + 10.0 * self.drive_lag() + EVAL_MARGIN);
        let t_end = k_end as f64 * self.grid.h;
        let (at_end, _) = self.grid.run(&first, state, k_end, None);
        let then = PlanStart {
            trolley: at_end.trolley,
            command: 0.0,
            sway: at_end.osc,
            rope_length: self.grid.length_at(t_end),
            hoist: start.hoist.map(|h| h.advanced(t_end)),
        };
        let next = self.plan_single_move(&then, target, mode)?;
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
        let plan = self.finish_with_prediction(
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
        self.accept_with_sway_limit(plan, target, limit)
    }
}
