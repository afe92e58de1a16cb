//! Solving the stop: its start t2 from the exact rest position, its pair in closed form
//! for the sway the speed change leaves, and the shaped stop that brings the trolley to
//! rest wherever it is.

use super::layout::{Base, Moves};
use super::plan::{Plan, PlanKind, Pulse};
use super::prediction::SimState;
use super::{PlanStart, Planner, SwayMode, EMPTY, MAX_DURATION, POSITION_TOLERANCE};

/// A stop pair narrower than this [s] may fall back to the symmetric start values.
const SMALL_STOP: f64 = 1.0;

impl Planner {
    /// t2 putting the rest position on `target`, for the stop pair (p3, d2) after `plan_a`
    /// (the rest position is linear in t2: x = X0 + V t2).
    pub(super) fn stop_start_for(
        &self,
        start: &PlanStart,
        plan_a: &Plan,
        m: &Moves,
        target: f64,
    ) -> f64 {
        let at0 = self.with_pulses(plan_a, &self.pulse_pair(0.0, m.sd, m.pd, m.p3, m.d2));
        let x0 = self.rest_position(start, &at0);
        (target - x0) / m.v
    }

    /// The stop (t2, p3, d2) after the speed change of `m` (plan `plan_a`, simulation from
    /// `from`): the closed-form pair for the sway actually left, t2 from the rest position,
    /// iterated. `None` when the stop would have to start before the speed change ends or
    /// no pair cancels the sway (a small stop falls back to the symmetric pair).
    pub(super) fn closed_form_stop(
        &self,
        start: &PlanStart,
        b: &Base,
        target: f64,
        mut m: Moves,
        plan_a: &Plan,
        from: SimState,
    ) -> Option<Moves> {
        let end_a = self.speed_change_end(b, &m);
        let slack = 0.5 * POSITION_TOLERANCE / m.v.abs();
        // t2 for the current (p3, d2), if the stop can start then.
        let place = |m: &mut Moves| {
            let t2 = self.stop_start_for(start, plan_a, m, target);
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
                .pair_shape(m.sd, m.pd, r.omega, false)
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

    /// Brings the trolley to rest from `start`, position free: the two stop pulses solved
    /// for zero sway (the start sway included; the first may start up to a period later)
    /// when that is possible, otherwise a ZV stop in closed form (two half-amplitude pulses
    /// half a period apart; the start sway is left as it is), or, without a usable mode, a
    /// plain jerk-limited stop. Always a finite plan within the limits, whatever the inputs.
    pub fn shaped_stop(&mut self, start: &PlanStart, mode: &dyn Fn(f64) -> SwayMode) -> Plan {
        let mut s = *start;
        let clean = |v: f64| if v.is_finite() { v } else { 0.0 };
        s.trolley.x = clean(s.trolley.x);
        // A speed beyond any plausible one is garbage: stop from a bounded speed.
        let v_cap = 10.0 * self.limits.max_speed;
        s.trolley.v = clean(s.trolley.v).clamp(-v_cap, v_cap);
        // The lag's pending speed (lag a) bounded the same way.
        let a_cap = if self.drive_lag() > 0.0 {
            v_cap / self.drive_lag()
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
        let built = s.validate().is_ok() && self.grid.build(s.rope_length, s.hoist, mode).is_ok();
        let b = self.release_base(&s);
        let a_ff = self.pulse_level();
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
            return self.finish_with_prediction(&b, b.release, PlanKind::Hold, 0.0, 0);
        }
        let t_mid = b.t_r + 0.5 * self.half_period(b.t_r);
        let r = self.residue(&b.release, b.state, t_mid);
        if let Some(p) = self.speed_change_pair(&b, &r, sa, pa) {
            let (p1, d, it, ok) = self.solve_speed_change_pair(&b, sa, pa, p.start, p.p1, p.d);
            if ok {
                let plan = self.with_pulses(&b.release, &self.pulse_pair(p.start, sa, pa, p1, d));
                if self.check_limits(&plan).is_ok() {
                    return self.finish_with_prediction(&b, plan, PlanKind::ShapedStop, 0.0, it);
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
        self.finish_with_prediction(&b, plan, PlanKind::ZvStop, 0.0, 0)
    }
}
