//! A move that is insensitive to a sway-frequency error.
//!
//! The plain plan cancels the sway of each speed change on its own, at the model frequency
//! w. When the true frequency is w (1 + e) (a load cell 20 % off moves Eq. 47 by about
//! 1 %), each pair leaves a residual proportional to e, and the two add up at the end of
//! the move: without a sway sensor nothing takes it out (100-170 mm on the grid).
//!
//! The move has four pulses and five free timings: the split p1 and delay d of the speed
//! change, the stop's start t2, its split p3 and delay d2 (the start of the speed change
//! and the cruise speed stay). Zero sway (2 equations) and the target (1) leave two free;
//! zero sway at w (1 + r) as well (2 more, r = `frequency_robustness`) makes the residual
//! stationary in the frequency, so it grows as e^2. With impulses (period T, the stop
//! starting S after the speed change) the solution is a continuous family from the
//! symmetric pairs: splits between 1/3 and 1/2 (the speed change's p1 / P and the stop's
//! (P - p3) / P alike), delays 0.44-0.55 T, for every S from T on; at S = n T the plain
//! pairs are already robust. It ends within 0.05 T of the plain move. The price is a swing
//! during the cruise (up to a third of one pulse's) that the stop cancels.
//!
//! Newton on the five timings from the plain solution, on the two simulated forecasts
//! (`grid` and `detuned`, the same models at w and w (1 + r)). When it does not converge
//! or the result breaks a limit, the plain plan stands.

use super::newton;
use super::plan::{Plan, PlanKind};
use super::{Base, ModeParams, Moves, PlanStart, Planner, EMPTY, EVAL_MARGIN, SWAY_TOLERANCE};

/// Difference of the sway left at w (1 + r) and w (1 - r) accepted as zero [rad]: 1e-3
/// of what a plain move leaves there (a few mrad at r = 1 %).
const DETUNED_TOLERANCE: f64 = 1e-6;

/// Longest a robust move may take over the plain one, in shortest periods of the
/// forecast: the transfer goal allows half a period over the rigid-body minimum and the
/// plain move uses 0.1-0.35 of it.
pub(super) const ROBUST_PRICE: f64 = 0.3;

/// Most Newton updates of the robust solve: it starts farther from its solution than a
/// pair's solve (a third of the width moves between the pulses) and takes shorter steps.
pub(super) const MAX_ITERATIONS: u32 = 12;

impl Planner {
    /// Builds the detuned forecast for a fresh plan when the robustness is on.
    pub(super) fn build_detuned(&mut self, start: &PlanStart, mode: &dyn Fn(f64) -> ModeParams) {
        let r = self.settings.frequency_robustness;
        self.robust_ready = false;
        if r <= 0.0 {
            return;
        }
        let hoist = start.hoist.map(|h| (h.target, h.speed));
        let mut ok = true;
        for (grid, factor) in self.detuned.iter_mut().zip([1.0 + r, 1.0 - r]) {
            let detuned = |lo: f64| {
                let mut m = mode(lo);
                m.omega *= factor;
                m
            };
            ok = ok && grid.build(start.rope_length, hoist, &detuned).is_ok();
        }
        self.robust_ready = ok;
    }

    /// The robust move from the plain solution `m` (both pairs solved), or `None` (off, no
    /// speed change to reshape, not converged, or outside a limit): the caller keeps the
    /// plain plan.
    pub(super) fn robust(
        &self,
        start: &PlanStart,
        b: &Base,
        target: f64,
        m: &Moves,
        iterations: u32,
    ) -> Option<Plan> {
        if !self.robust_ready || m.pa < EMPTY || m.pd < EMPTY {
            return None;
        }
        let detuned_start = self
            .detuned
            .each_ref()
            .map(|g| g.start_state(start.trolley, start.sway));
        let window = 10.0 * self.lag() + EVAL_MARGIN + 2.0 * newton::FD_STEP;
        let (pa, pd) = (m.pa, m.pd);
        let with = |x: &[f64; 5]| Moves {
            p1: x[0],
            d: x[1],
            t2: x[2],
            d2: x[3],
            p3: x[4],
            ..*m
        };
        let mut eval = |x: &[f64; 5], k: u64| {
            let plan = self.plan_full(b, &with(x));
            let t = k as f64 * self.grid.h;
            let (s, _) = self.grid.run(&plan, b.state, k, None);
            let w = self.grid.mode_at(t).omega;
            // The sway left at w (1 + r) and at w (1 - r), in the same units.
            let left = |i: usize| {
                let (q, _) = self.detuned[i].run(&plan, detuned_start[i], k, None);
                let wq = self.detuned[i].mode_at(t).omega;
                (q.osc.phi, q.osc.rate / wq)
            };
            let (up, down) = (left(0), left(1));
            [
                s.osc.phi,
                s.osc.rate / w,
                up.0 - down.0,
                up.1 - down.1,
                s.trolley.x - target,
            ]
        };
        let key = |x: &[f64; 5]| {
            let stop_end = x[2] + x[3] + self.dur(pd - x[4]);
            self.grid.ceil_k(stop_end + window)
        };
        let project = |x: &mut [f64; 5]| {
            x[0] = x[0].clamp(0.0, pa);
            x[1] = x[1].max(self.dur(x[0]));
            x[2] = x[2].max(m.s1 + x[1] + self.dur(pa - x[0]));
            x[4] = x[4].clamp(0.0, pd);
            x[3] = x[3].max(self.dur(x[4]));
        };
        let converged = |r: &[f64; 5]| {
            r[0].hypot(r[1]) < SWAY_TOLERANCE
                && r[2].hypot(r[3]) < DETUNED_TOLERANCE
                && r[4].abs() < super::POSITION_TOLERANCE
        };
        let half_t = self.half_period(m.s1);
        let mut problem = newton::Problem {
            eval: &mut eval,
            key: &key,
            project: &project,
            converged: &converged,
            upper: [pa, f64::INFINITY, f64::INFINITY, f64::INFINITY, pd],
            max_step: [
                0.25 * pa.max(newton::FD_STEP),
                0.25 * half_t,
                0.5 * half_t,
                0.25 * half_t,
                0.25 * pd.max(newton::FD_STEP),
            ],
            max_iterations: MAX_ITERATIONS,
        };
        // From the plain solution, then with a third of the width moved between the
        // pulses of both pairs either way (where the robust family lies from rest).
        let mut out = newton::solve(&mut problem, [m.p1, m.d, m.t2, m.d2, m.p3]);
        for shift in [-1.0 / 6.0, 1.0 / 6.0] {
            if out.converged {
                break;
            }
            let p1 = (m.p1 + shift * pa).clamp(0.0, pa);
            let p3 = (m.p3 - shift * pd).clamp(0.0, pd);
            out = newton::solve(&mut problem, [p1, m.d, m.t2, m.d2, p3]);
        }
        if !out.converged {
            return None;
        }
        let solved = with(&out.x);
        let mut plan = self.plan_full(b, &solved);
        plan.stop_from = self.plan_a(b, &solved).pulses().len();
        let mut plan = self.finish(
            b,
            plan,
            PlanKind::Target,
            solved.v,
            iterations + out.iterations,
        );
        plan.robust = true;
        self.accept(plan, target).ok()
    }

    /// Whether `robust` (a robust move) is worth its time against `plain` (a plain one):
    /// it ends at most [`ROBUST_PRICE`] shortest periods (of the forecast) later.
    pub(super) fn worth_it(&self, robust: &Plan, plain: &Plan) -> bool {
        robust.is_robust()
            && robust.duration() <= plain.duration() + ROBUST_PRICE * self.grid.min_period
    }
}
