//! Choosing the cruise speed V: one move from the start (the speed range, the hold at
//! the target, the candidates, the earliest end first) and the routes to its V: the stop
//! alone, the nominal route by position and the scan.

use super::layout::{Base, Moves, Residue};
use super::plan::{Plan, PlanKind};
use super::{
    PlanError, PlanStart, Planner, SwayMode, EMPTY, HOLD_SWAY, MAX_DURATION, POSITION_TOLERANCE,
};

/// Nominal time between the end of the speed change and the start of the stop [s].
const CRUISE_GAP: f64 = 0.25;
/// Smallest gap kept between the two pulses of a speed change in the speed limit [s].
const PULSE_GAP: f64 = 0.05;
/// Residue |Y| (relative to a_ff / w, the scale of a pulse's transform) above which the
/// scan route is tried as well: sway left from a speed change under way.
const RESIDUE_SCAN: f64 = 0.02;

impl Planner {
    /// One move from `start` (speed change, cruise, stop) with no stop-then-move fallback:
    /// checks the inputs, builds the forecast and tries the route candidates.
    pub(super) fn plan_single_move(
        &mut self,
        start: &PlanStart,
        target: f64,
        mode: &dyn Fn(f64) -> SwayMode,
    ) -> Result<Plan, PlanError> {
        start.validate()?;
        if !target.is_finite() {
            return Err(PlanError::InvalidInput {
                name: "target position",
                value: target,
            });
        }
        let (min, max) = (
            self.settings.travel_min.unwrap_or(f64::NEG_INFINITY),
            self.settings.travel_max.unwrap_or(f64::INFINITY),
        );
        if target < min || target > max {
            return Err(PlanError::TargetOutOfRange { target, min, max });
        }
        self.grid.build(start.rope_length, start.hoist, mode)?;
        self.build_detuned(start, mode);
        let b = self.release_base(start);
        // At rest on the target: nothing to plan (a little sway left is the feedback's).
        let amplitude = start.sway.amplitude(self.grid.mode_at(0.0).omega);
        if b.v_eff.abs() < 1e-6 && amplitude < HOLD_SWAY {
            let x = self.rest_position(start, &b.release);
            if (x - target).abs() < POSITION_TOLERANCE {
                return Ok(self.finish_with_prediction(&b, b.release, PlanKind::Hold, 0.0, 0));
            }
        }

        // Speed range: two pulses of P/2 must fit in half a period.
        let fit =
            self.pulse_level() * (self.grid.min_period - 2.0 * self.pulse_ramp() - 2.0 * PULSE_GAP);
        if fit.is_nan() || fit <= 0.0 {
            return Err(PlanError::Infeasible {
                reason: "the sway period is too short for two pulses at this jerk limit",
            });
        }
        let vm = self.limits.max_speed.min(fit);
        let range = ((-vm).max(b.v_eff - fit), vm.min(b.v_eff + fit));
        if range.0 > range.1 {
            return Err(PlanError::Infeasible {
                reason: "the trolley is too fast to stop with two pulses at this rope length",
            });
        }
        let ve = b.v_eff;
        let t_mid = b.t_r + 0.5 * self.half_period(b.t_r);
        let r = self.residue(&b.release, b.state, t_mid);

        // Candidates: the stop alone (cruise on at the current speed, then stop), the
        // nominal route, and (only when that finds nothing) the scan.
        let stop_only = if ve.abs() >= 1e-6 && ve.abs() <= vm {
            let (m, _) = self.nominal_move(start, &b, ve);
            self.closed_form_stop(start, &b, target, m, &b.release, b.state)
        } else {
            None
        };
        let by_position = self.route_by_position(start, &b, &r, target, range);
        // With sway to cancel (a replan during a speed change), the nominal route may be
        // slow or find nothing: scan as well.
        let significant = r.y.norm() > RESIDUE_SCAN * self.pulse_level() / r.omega;
        let by_scan = if by_position.is_none() || significant {
            self.route_by_scan(start, &b, &r, target, range)
        } else {
            None
        };
        let mut candidates = [stop_only, by_position, by_scan];
        candidates.sort_by(|x, y| {
            let end = |m: &Option<Moves>| m.map_or(f64::INFINITY, |m| self.stop_end(&b, &m));
            end(x).total_cmp(&end(y))
        });
        let mut last_err = PlanError::Infeasible {
            reason: "no cruise speed brings the trolley to the target with the sway cancelled",
        };
        for m in candidates.into_iter().flatten() {
            match self.refine_with_newton(start, &b, target, m) {
                Ok(plan) => return Ok(plan),
                Err(e) => last_err = e,
            }
        }
        Err(last_err)
    }

    /// The nominal move at cruise speed `v` (p = P/2, d = T/2, the stop CRUISE_GAP after
    /// the speed change) and its rest position.
    pub(super) fn nominal_move(&self, start: &PlanStart, b: &Base, v: f64) -> (Moves, f64) {
        let a_ff = self.pulse_level();
        let dv = v - b.v_eff;
        let pa = dv.abs() / a_ff;
        let mut m = Moves {
            v,
            sa: dv.signum(),
            pa,
            s1: b.t_r,
            p1: 0.5 * pa,
            d: self.pair_half_period(b.t_r, pa),
            sd: -v.signum(),
            pd: v.abs() / a_ff,
            t2: 0.0,
            p3: 0.0,
            d2: 0.0,
        };
        m.t2 = self.speed_change_end(b, &m) + CRUISE_GAP;
        m.p3 = 0.5 * m.pd;
        m.d2 = self.pair_half_period(m.t2, m.pd);
        let x = self.rest_position(start, &self.move_plan(b, &m));
        (m, x)
    }

    /// The cruise speed on the side (lo, hi) of the speed range for which the nominal move
    /// ends at the target (bisection: the rest position grows with V on each side), or the
    /// end of the side with a cruise when the target is beyond it. `shift`: a correction of
    /// the nominal rest position (from the solved speed change).
    pub(super) fn nominal_cruise_speed(
        &self,
        start: &PlanStart,
        b: &Base,
        target: f64,
        (lo, hi): (f64, f64),
        shift: f64,
    ) -> Option<f64> {
        let g = |v: f64| target - (self.nominal_move(start, b, v).1 + shift);
        if hi > 0.0 && g(hi) >= 0.0 {
            return Some(hi);
        }
        if lo < 0.0 && g(lo) <= 0.0 {
            return Some(lo);
        }
        let (mut a, mut c) = (lo, hi);
        if !(g(a) > 0.0 && g(c) < 0.0) {
            return None;
        }
        for _ in 0..50 {
            let m = 0.5 * (a + c);
            if g(m) > 0.0 {
                a = m;
            } else {
                c = m;
            }
            if c - a < 1e-7 {
                break;
            }
        }
        Some(0.5 * (a + c))
    }

    /// The layout at cruise speed `v`: the speed change's pair in closed form from the
    /// start's residue `r`, a symmetric stop after it (the speed change leaves no sway),
    /// t2 from the rest position. `None` when no pair cancels the start sway at this
    /// speed change; otherwise the moves and whether the stop starts after the speed
    /// change (the layout is feasible).
    pub(super) fn closed_form_layout(
        &self,
        start: &PlanStart,
        b: &Base,
        r: &Residue,
        target: f64,
        v: f64,
    ) -> Option<(Moves, bool)> {
        let (mut m, _) = self.nominal_move(start, b, v);
        if m.pa >= EMPTY {
            let p = self.speed_change_pair(b, r, m.sa, m.pa)?;
            m.s1 = p.start;
            m.p1 = p.p1;
            m.d = p.d;
        }
        let plan_a = self.speed_change_plan(b, &m);
        if m.pd < EMPTY {
            let on_target =
                (self.rest_position(start, &plan_a) - target).abs() < POSITION_TOLERANCE;
            return Some((m, on_target));
        }
        let end_a = self.speed_change_end(b, &m);
        m.p3 = 0.5 * m.pd;
        m.d2 = self.pair_half_period(end_a, m.pd);
        for _ in 0..2 {
            m.t2 = self.stop_start_for(start, &plan_a, &m, target);
            m.d2 = self.pair_half_period(m.t2.max(end_a), m.pd);
        }
        m.t2 = self.stop_start_for(start, &plan_a, &m, target);
        // A stop that would have to start a fraction of a millimetre of travel too early
        // starts on time instead.
        let slack = 0.5 * POSITION_TOLERANCE / m.v.abs();
        let ok = m.t2 >= end_a - slack && m.t2 <= MAX_DURATION;
        if ok {
            m.t2 = m.t2.max(end_a);
        }
        Some((m, ok))
    }

    /// The nominal route: the cruise speed for which the nominal move ends at the target
    /// (on the side of the speed range the position calls for), corrected for what the
    /// solved speed change does to the position.
    pub(super) fn route_by_position(
        &self,
        start: &PlanStart,
        b: &Base,
        r: &Residue,
        target: f64,
        (lo, hi): (f64, f64),
    ) -> Option<Moves> {
        let ve = b.v_eff;
        let eps = 1e-6;
        let side = if ve.abs() < 1e-6 {
            (lo, hi)
        } else {
            // Beyond where stopping right away ends: faster; short of it: slower.
            let beyond = (target - self.nominal_move(start, b, ve).1) * ve.signum() >= 0.0;
            if beyond == (ve > 0.0) {
                ((ve + eps).min(hi), hi)
            } else {
                (lo, (ve - eps).max(lo))
            }
        };
        if side.0 >= side.1 {
            return None;
        }
        let mut shift = 0.0;
        for _ in 0..3 {
            let v = self.nominal_cruise_speed(start, b, target, side, shift)?;
            let (m, ok) = self.closed_form_layout(start, b, r, target, v)?;
            if ok {
                return Some(m);
            }
            // Where the solved speed change puts the rest position (stop CRUISE_GAP after
            // it) against the nominal.
            let end_a = self.speed_change_end(b, &m);
            let x_gap = target - v * (m.t2 - end_a - CRUISE_GAP);
            let delta = x_gap - self.nominal_move(start, b, v).1;
            if !(delta.is_finite() && (delta - shift).abs() > 1e-6) {
                return None;
            }
            shift = delta;
        }
        None
    }

    /// The scan route (a replan while the sway of a speed change is large): cruise speeds
    /// across the whole range, the earliest feasible end kept, then bisection toward the
    /// neighbouring infeasible speeds (the best lies at the feasibility edge).
    pub(super) fn route_by_scan(
        &self,
        start: &PlanStart,
        b: &Base,
        r: &Residue,
        target: f64,
        (lo, hi): (f64, f64),
    ) -> Option<Moves> {
        const N: usize = 12;
        let eval = |v: f64| match self.closed_form_layout(start, b, r, target, v) {
            Some((m, true)) if m.pd >= EMPTY => Some(m),
            _ => None,
        };
        let vs: [f64; N + 1] = std::array::from_fn(|i| lo + (hi - lo) * i as f64 / N as f64);
        let ms: [Option<Moves>; N + 1] = std::array::from_fn(|i| eval(vs[i]));
        let mut best: Option<(usize, Moves)> = None;
        for (i, m) in ms.iter().enumerate() {
            if let Some(m) = m {
                if best.is_none_or(|(_, bm)| self.stop_end(b, m) < self.stop_end(b, &bm)) {
                    best = Some((i, *m));
                }
            }
        }
        let (i, mut bm) = best?;
        for j in [i.wrapping_sub(1), i + 1] {
            if j > N || ms[j].is_some() {
                continue;
            }
            let (mut good, mut bad) = (vs[i], vs[j]);
            for _ in 0..8 {
                let mid = 0.5 * (good + bad);
                match eval(mid) {
                    Some(m) => {
                        good = mid;
                        if self.stop_end(b, &m) < self.stop_end(b, &bm) {
                            bm = m;
                        }
                    }
                    None => bad = mid,
                }
            }
        }
        Some(bm)
    }
}
