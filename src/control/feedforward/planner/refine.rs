//! Newton on the simulated models, from the closed-form layout: the speed change's
//! pair, then the stop (t2, d2, p3); the robust variant is tried on the result.

use super::layout::{Base, Moves};
use super::newton;
use super::plan::{Plan, PlanKind};
use super::prediction::SimState;
use super::{
    PlanError, PlanStart, Planner, EMPTY, EVAL_MARGIN, POSITION_TOLERANCE, SWAY_TOLERANCE,
};

impl Planner {
    /// Newton on the simulated models from the closed-form layout: (p1, d) of the speed
    /// change (its start fixed), then the stop's closed form for the sway actually left and
    /// Newton on (t2, d2, p3).
    pub(super) fn refine_with_newton(
        &self,
        start: &PlanStart,
        b: &Base,
        target: f64,
        mut m: Moves,
    ) -> Result<Plan, PlanError> {
        let mut iterations = 0;
        if m.pa >= EMPTY {
            let (p1, d, it, _) = self.solve_speed_change_pair(b, m.sa, m.pa, m.s1, m.p1, m.d);
            iterations += it;
            m.p1 = p1;
            m.d = d;
        }
        let plan_a = self.speed_change_plan(b, &m);
        if m.pd < EMPTY {
            let plan = self.finish_with_prediction(b, plan_a, PlanKind::Target, m.v, iterations);
            return self.accept_target(plan, target);
        }
        let end_a = self.speed_change_end(b, &m);
        let from = self.state_after_speed_change(b, &m, &plan_a);
        let m = self
            .closed_form_stop(start, b, target, m, &plan_a, from)
            .ok_or(PlanError::Infeasible {
                reason: "the stop cannot cancel the sway the speed change left",
            })?;
        let mut m = m;
        let (sd, pd) = (m.sd, m.pd);
        let window = 10.0 * self.drive_lag() + EVAL_MARGIN + 2.0 * newton::FD_STEP;
        let half_t = self.half_period(m.t2);
        let mut eval = |x: &[f64; 3], (k, prefix): (u64, SimState)| {
            let plan = self.with_pulses(&plan_a, &self.pulse_pair(x[0], sd, pd, x[2], x[1]));
            let (s, _) = self.grid.run(&plan, prefix, k, None);
            let w = self.grid.mode_at(k as f64 * self.grid.h).omega;
            [s.osc.phi, s.osc.rate / w, s.trolley.x - target]
        };
        // Per iteration: the evaluation time, and the state where the stop starts (the
        // cruise before it is the same for every evaluation: the t2 difference is forward).
        let key = |x: &[f64; 3]| {
            let k = self
                .grid
                .ceil_k(x[0] + x[1] + self.pulse_duration(pd - x[2]) + window);
            let ks = self.grid.floor_k(x[0]).max(from.k);
            (k, self.grid.run(&plan_a, from, ks, None).0)
        };
        let project = |x: &mut [f64; 3]| {
            x[0] = x[0].max(end_a);
            x[2] = x[2].clamp(0.0, pd);
            x[1] = x[1].max(self.pulse_duration(x[2]));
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
        let mut plan = self.move_plan(b, &m);
        plan.stop_from = plan_a.pulses().len();
        let plan = self.finish_with_prediction(b, plan, PlanKind::Target, m.v, iterations);
        let plain = self.accept_target(plan, target)?;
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
    pub(super) fn solve_speed_change_pair(
        &self,
        b: &Base,
        sa: f64,
        pa: f64,
        s1: f64,
        p1: f64,
        d: f64,
    ) -> (f64, f64, u32, bool) {
        let window = 10.0 * self.drive_lag() + EVAL_MARGIN + 2.0 * newton::FD_STEP;
        let half_t = self.half_period(s1);
        let mut eval = |x: &[f64; 2], k: u64| {
            let plan = self.with_pulses(&b.release, &self.pulse_pair(s1, sa, pa, x[0], x[1]));
            let (s, _) = self.grid.run(&plan, b.state, k, None);
            let w = self.grid.mode_at(k as f64 * self.grid.h).omega;
            [s.osc.phi, s.osc.rate / w]
        };
        let key = |x: &[f64; 2]| {
            self.grid
                .ceil_k(s1 + x[1] + self.pulse_duration(pa - x[0]) + window)
        };
        let project = |x: &mut [f64; 2]| {
            x[0] = x[0].clamp(0.0, pa);
            x[1] = x[1].clamp(
                self.pulse_duration(x[0]),
                self.pulse_duration(x[0]) + 4.0 * half_t,
            );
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
}
