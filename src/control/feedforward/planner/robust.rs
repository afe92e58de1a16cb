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
//! Solved in two phases, from the plain solution: Newton on the closed-form forecast
//! ([`Tone`]: the pulses' transforms carried to the end by the adiabatic solution of the
//! mode, microseconds per evaluation), then Broyden's method on the simulated forecasts
//! (`grid` and `detuned`, the same models at w (1 + r) and w (1 - r)) from the closed
//! form's Jacobian, for what the closed form leaves out. When either does not converge or
//! the result breaks a limit, the plain plan stands.

use super::closed::{self, C};
use super::layout::{Base, Moves};
use super::newton;
use super::plan::{Plan, PlanKind, Pulse};
use super::prediction::{Grid, SimState};
use super::{PlanStart, Planner, SwayMode, EMPTY, EVAL_MARGIN, SWAY_TOLERANCE};

/// Difference of the sway left at w (1 + r) and w (1 - r) accepted as zero [rad]: 1e-3
/// of what a plain move leaves there (a few mrad at r = 1 %).
const DETUNED_TOLERANCE: f64 = 1e-6;

/// Longest a robust move may take over the plain one, in periods of the forecast's mode
/// where the plain one ends: the transfer goal allows half a period (there) over the
/// rigid-body minimum and the plain move uses 0.1-0.35 of it.
pub(super) const ROBUST_PRICE: f64 = 0.3;

/// Most Newton updates on the closed form: it starts farther from its solution than a
/// pair's solve (a third of the width moves between the pulses) and takes shorter steps.
const CLOSED_ITERATIONS: u32 = 24;
/// Most Broyden updates on the simulated forecasts (the closed form starts them within
/// its small error: one or two are the rule).
const POLISH_ITERATIONS: u32 = 6;
/// Most updates of a robust solve that is used: both phases of the start that converged.
pub(super) const MAX_ITERATIONS: u32 = CLOSED_ITERATIONS + POLISH_ITERATIONS;

impl Planner {
    /// Builds the detuned forecast for a fresh plan when the robustness is on.
    pub(super) fn build_detuned(&mut self, start: &PlanStart, mode: &dyn Fn(f64) -> SwayMode) {
        let r = self.settings.frequency_robustness;
        self.robust_ready = false;
        if r <= 0.0 {
            return;
        }
        let hoist = start.hoist;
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
    /// plain plan. The five timings: the speed change's (p1, d) and the stop's
    /// (t2, d2, p3).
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
        let (pa, pd) = (m.pa, m.pd);
        let with = |x: &[f64; 5]| Moves {
            p1: x[0],
            d: x[1],
            t2: x[2],
            d2: x[3],
            p3: x[4],
            ..*m
        };
        let plan = |x: &[f64; 5]| self.move_plan(b, &with(x));
        let end = |x: &[f64; 5]| x[2] + x[3] + self.pulse_duration(pd - x[4]);
        let project = |x: &mut [f64; 5]| {
            x[0] = x[0].clamp(0.0, pa);
            x[1] = x[1].max(self.pulse_duration(x[0]));
            x[2] = x[2].max(m.s1 + x[1] + self.pulse_duration(pa - x[0]));
            x[4] = x[4].clamp(0.0, pd);
            x[3] = x[3].max(self.pulse_duration(x[4]));
        };
        let half_t = self.half_period(m.s1);
        // From the plain solution, then with a third of the width moved between the
        // pulses of both pairs either way (where the robust family lies from rest).
        let starts = [-1.0 / 6.0, 0.0, 1.0 / 6.0].map(|shift: f64| {
            [
                (m.p1 + shift * pa).clamp(0.0, pa),
                m.d,
                m.t2,
                m.d2,
                (m.p3 - shift * pd).clamp(0.0, pd),
            ]
        });
        let layout = Layout {
            plan: &plan,
            end: &end,
            project: &project,
            upper: [pa, f64::INFINITY, f64::INFINITY, f64::INFINITY, pd],
            max_step: [
                0.25 * pa.max(newton::FD_STEP),
                0.25 * half_t,
                0.5 * half_t,
                0.25 * half_t,
                0.25 * pd.max(newton::FD_STEP),
            ],
            starts: [starts[1], starts[0], starts[2]],
            plain_end: self.stop_end(b, m),
            stop_from: b.release.pulses().len() + 2,
            cruise: m.v,
        };
        self.solve_robust(start, b, target, &layout, iterations)
    }

    /// The robust stop when there is no speed change to reshape (the trolley cruises, or a
    /// replan continues the previous speed change): three pulses instead of two, their
    /// five timings the start t2, the first two widths w1, w2 (the third is the rest of
    /// the stop's width) and the two delays, from the zero-vibration-and-derivative layout
    /// (widths 1 : 2 : 1, delays half a period) around the plain stop `m`.
    pub(super) fn robust_stop(
        &self,
        start: &PlanStart,
        b: &Base,
        target: f64,
        m: &Moves,
        iterations: u32,
    ) -> Option<Plan> {
        if !self.robust_ready || m.pa >= EMPTY || m.pd < EMPTY {
            return None;
        }
        let (sd, pd) = (m.sd, m.pd);
        let pulses = |x: &[f64; 5]| {
            let w3 = (pd - x[1] - x[2]).max(0.0);
            [
                self.pulse(x[0], sd, x[1]),
                self.pulse(x[0] + x[3], sd, x[2]),
                self.pulse(x[0] + x[3] + x[4], sd, w3),
            ]
        };
        let plan = |x: &[f64; 5]| self.with_pulses(&b.release, &pulses(x));
        let end = |x: &[f64; 5]| pulses(x)[2].end();
        let end_a = self.speed_change_end(b, m);
        let project = |x: &mut [f64; 5]| {
            x[0] = x[0].max(end_a);
            x[1] = x[1].clamp(0.0, pd);
            x[2] = x[2].clamp(0.0, pd - x[1]);
            x[3] = x[3].max(self.pulse_duration(x[1]));
            x[4] = x[4].max(self.pulse_duration(x[2]));
        };
        let half_t = self.half_period(m.t2);
        let layout = Layout {
            plan: &plan,
            end: &end,
            project: &project,
            upper: [f64::INFINITY, pd, pd, f64::INFINITY, f64::INFINITY],
            max_step: [
                0.5 * half_t,
                0.25 * pd.max(newton::FD_STEP),
                0.25 * pd.max(newton::FD_STEP),
                0.25 * half_t,
                0.25 * half_t,
            ],
            starts: [
                [m.t2 - 0.5 * m.d2, 0.5 * m.p3, 0.5 * pd, m.d2, m.d2],
                [m.t2 - 0.5 * half_t, 0.25 * pd, 0.5 * pd, half_t, half_t],
                [m.t2, 0.5 * m.p3, 0.5 * pd, m.d2, m.d2],
            ],
            plain_end: self.stop_end(b, m),
            stop_from: b.release.pulses().len(),
            cruise: m.v,
        };
        self.solve_robust(start, b, target, &layout, iterations)
    }

    /// Solves one robust problem in two phases. Newton on the closed-form forecast
    /// ([`Tone`], microseconds per evaluation) finds the timings; Broyden's method on the
    /// simulated forecasts, from the closed form's Jacobian, then corrects what the closed
    /// form leaves out (the grid's step means; while hoisting, the second-order terms of
    /// the changing mode): one simulation per update at constant length, three while
    /// hoisting.
    fn solve_robust(
        &self,
        start: &PlanStart,
        b: &Base,
        target: f64,
        layout: &Layout<'_>,
        iterations: u32,
    ) -> Option<Plan> {
        let window = 10.0 * self.drive_lag() + EVAL_MARGIN + 2.0 * newton::FD_STEP;
        // One evaluation time for both phases, late enough for any move worth its price.
        let k_end = self
            .grid
            .ceil_k(layout.plain_end + self.robust_price(layout.plain_end) + window + 0.5);
        let t_end = k_end as f64 * self.grid.h;
        let detuned_start = self
            .detuned
            .each_ref()
            .map(|g| g.start_state(start.trolley, start.sway));
        let k0 = self.grid.ceil_k(b.t_r);
        let lag = self.drive_lag();
        let tones = [
            Tone::new(&self.grid, b.release, b.state, k0, lag),
            Tone::new(&self.detuned[0], b.release, detuned_start[0], k0, lag),
            Tone::new(&self.detuned[1], b.release, detuned_start[1], k0, lag),
        ];
        // The pulses after the release's (which the tones hold as free motion).
        let fixed = b.release.pulses().len();
        let closed_form = |x: &[f64; 5], _: ()| {
            let plan = (layout.plan)(x);
            let new = plan.pulses().get(fixed..).unwrap_or(&[]);
            let [n, up, down] = tones.each_ref().map(|t| t.end_sway(new, t_end));
            let x_rest = self.rest_position(start, &plan);
            [n.0, n.1, up.0 - down.0, up.1 - down.1, x_rest - target]
        };
        let hoists = self.grid.hoists();
        let mut simulated = |x: &[f64; 5], k: u64| {
            let plan = (layout.plan)(x);
            let (s, _) = self.grid.run(&plan, b.state, k, None);
            let w = self.grid.mode_at(t_end).omega;
            let (d_phi, d_rate) = if hoists {
                // The sway left at w (1 + r) and at w (1 - r), in the same units.
                let left = |i: usize| {
                    let (q, _) = self.detuned[i].run(&plan, detuned_start[i], k, None);
                    let wq = self.detuned[i].mode_at(t_end).omega;
                    (q.osc.phi, q.osc.rate / wq)
                };
                let (up, down) = (left(0), left(1));
                (up.0 - down.0, up.1 - down.1)
            } else {
                // At constant length the closed form is exact but for the step means, which
                // shift both detuned forecasts alike.
                let new = plan.pulses().get(fixed..).unwrap_or(&[]);
                let (up, down) = (tones[1].end_sway(new, t_end), tones[2].end_sway(new, t_end));
                (up.0 - down.0, up.1 - down.1)
            };
            [
                s.osc.phi,
                s.osc.rate / w,
                d_phi,
                d_rate,
                s.trolley.x - target,
            ]
        };
        let converged = |r: &[f64; 5]| {
            r[0].hypot(r[1]) < SWAY_TOLERANCE
                && r[2].hypot(r[3]) < DETUNED_TOLERANCE
                && r[4].abs() < super::POSITION_TOLERANCE
        };
        let mut closed_eval = closed_form;
        let mut model = newton::Problem {
            eval: &mut closed_eval,
            key: &|_: &[f64; 5]| (),
            project: layout.project,
            converged: &converged,
            upper: layout.upper,
            max_step: layout.max_step,
            max_iterations: CLOSED_ITERATIONS,
        };
        let mut out = newton::solve(&mut model, layout.starts[0]);
        for x0 in &layout.starts[1..] {
            if out.converged {
                break;
            }
            out = newton::solve(&mut model, *x0);
        }
        // The move must be over (its lag settled) by the evaluation time.
        if !out.converged || (layout.end)(&out.x) + window > t_end {
            return None;
        }
        let jac = newton::jacobian(&mut model, &out.x, &out.residual, ());
        let mut sim = newton::Problem {
            eval: &mut simulated,
            key: &|_: &[f64; 5]| k_end,
            project: layout.project,
            converged: &converged,
            upper: layout.upper,
            max_step: layout.max_step,
            max_iterations: POLISH_ITERATIONS,
        };
        let polished = newton::broyden(&mut sim, out.x, jac);
        if !polished.converged {
            return None;
        }
        let mut plan = (layout.plan)(&polished.x);
        plan.stop_from = layout.stop_from;
        let mut plan = self.finish_with_prediction(
            b,
            plan,
            PlanKind::Target,
            layout.cruise,
            iterations + out.iterations + polished.iterations,
        );
        plan.robust = true;
        self.accept_target(plan, target).ok()
    }

    /// Whether `robust` (a robust move) is worth its time against `plain` (a plain one):
    /// it ends at most [`ROBUST_PRICE`] periods later (of the forecast's mode where the
    /// plain one ends, as the transfer goal's half period).
    pub(super) fn worth_it(&self, robust: &Plan, plain: &Plan) -> bool {
        robust.is_robust()
            && robust.duration() <= plain.duration() + self.robust_price(plain.duration())
    }

    /// How much later than a plain move ending at `plain_end` a robust one may end [s]
    /// (nothing when robust moves are not wanted at a price).
    fn robust_price(&self, plain_end: f64) -> f64 {
        if self.robust_moves {
            ROBUST_PRICE * self.grid.mode_at(plain_end).period
        } else {
            0.0
        }
    }
}

/// One robust problem: what its five timings make and where Newton starts.
struct Layout<'a> {
    /// The whole plan (the release's part and the pulses the timings place).
    plan: &'a dyn Fn(&[f64; 5]) -> Plan,
    /// When its command ends [s].
    end: &'a dyn Fn(&[f64; 5]) -> f64,
    project: &'a dyn Fn(&mut [f64; 5]),
    upper: [f64; 5],
    max_step: [f64; 5],
    /// Newton's starts, in order, the next tried when one does not converge.
    starts: [[f64; 5]; 3],
    /// When the plain plan's command ends [s].
    plain_end: f64,
    /// Index of the stop's first pulse in the plan.
    stop_from: usize,
    cruise: f64,
}

/// The closed-form forecast (see `closed.rs`) of the sway a move leaves, on one of the
/// planner's forecasts: the state after the release as its free motion, each pulse's
/// transform at the mode of its middle, carried to the end by the adiabatic (WKB)
/// solution of the mode as the rope length changes. Exact at constant length; while
/// hoisting its error is second order in the rate of change of the mode (the simulated
/// phase corrects it).
///
/// While the mode changes, q = phi' + g phi + i w phi (g = d/dt ln(mu w) / 2) rotates with
/// the phase (the integral of w) and scales as 1 / [`SwayMode::action_scale`]; phi and
/// phi' are continuous, so where g jumps (the hoist's end) q jumps by the change of g phi.
struct Tone<'a> {
    grid: &'a Grid,
    /// The release's sway at t0 as q, carried to the phase origin (t = 0).
    free: C,
    lag: f64,
}

impl<'a> Tone<'a> {
    /// From the start state `from` (on `grid`), the release run to grid point `k0`.
    fn new(grid: &'a Grid, release: Plan, from: SimState, k0: u64, lag: f64) -> Self {
        let (s, _) = grid.run(&release, from, k0.max(from.k), None);
        let t0 = s.k as f64 * grid.h;
        let mode = grid.mode_at(t0);
        let y = closed::target_transform(
            s.osc.phi,
            s.osc.rate,
            s.trolley.a,
            mode.omega,
            mode.coupling,
            lag,
        );
        // c Y with c = b / (1 + i w lag): the complex sway phi' + i w phi the release
        // alone leaves (the lag's acceleration still to come included).
        let c = C::new(mode.coupling, 0.0) / C::new(1.0, mode.omega * lag);
        let q = c * y + grid.half_log_rate(t0) * s.osc.phi;
        let free = q * C::from_polar(mode.action_scale(), -grid.phase_at(t0));
        Self { grid, free, lag }
    }

    /// (phi, phi' / w) at `t_end`, after all of `pulses` and the lag have ended.
    fn end_sway(&self, pulses: &[Pulse], t_end: f64) -> (f64, f64) {
        let g = self.grid;
        let hoist_end = if g.hoists() { g.hoist_end() } else { 0.0 };
        // Normalised q (times the action scale, phase removed) before and after the hoist's end.
        let (mut during, mut after) = (self.free, C::new(0.0, 0.0));
        for p in pulses {
            if p.amplitude == 0.0 {
                continue;
            }
            // About its middle: the phase there exact, its change across the pulse
            // linearised (an error of w' D^2 / 8 for a pulse of duration D).
            let mid = p.start + 0.5 * p.duration();
            let mode = g.mode_at(mid);
            let c = C::new(mode.coupling, 0.0) / C::new(1.0, mode.omega * self.lag);
            let kick = c * closed::pulse_transform(p, mode.omega, mid);
            let z = kick * C::from_polar(mode.action_scale(), -g.phase_at(mid));
            if mid < hoist_end {
                during -= z;
            } else {
                after -= z;
            }
        }
        let q_at = |z: C, t: f64, mode: &SwayMode| {
            z * C::from_polar(1.0 / mode.action_scale(), g.phase_at(t))
        };
        let z = if hoist_end > 0.0 && hoist_end < t_end {
            // q just before the hoist ends, then its jump as g drops to 0.
            let t = hoist_end - 0.5 * g.h;
            let mode = g.mode_at(t);
            let q = q_at(during, hoist_end, &mode);
            let q = q - g.half_log_rate(t) * q.im / mode.omega;
            let tail = g.mode_at(hoist_end + g.h);
            after + q * C::from_polar(tail.action_scale(), -g.phase_at(hoist_end))
        } else {
            during + after
        };
        let end = g.mode_at(t_end);
        let q = q_at(z, t_end, &end);
        let phi = q.im / end.omega;
        let rate = q.re - g.half_log_rate(t_end) * phi;
        (phi, rate / end.omega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::feedforward::drive_model::LaggedTrolley;
    use crate::control::feedforward::planner::{HoistForecast, PlanLimits, PlannerSettings};
    use crate::control::modal::Oscillator;
    use crate::model::sway_mode;
    use crate::model::{CraneParams, FrequencyModel};

    fn mode(lo: f64) -> SwayMode {
        let p = CraneParams::default();
        sway_mode(&p, FrequencyModel::Elastic, lo, 50e3)
    }

    /// The sway a plain 40 m move (its first `pulses` pulses) leaves 1 % off its
    /// frequency, by the closed form and by the simulated forecast: (closed, simulated)
    /// as (phi, phi' / w) [rad].
    fn detuned_sway(start: &PlanStart, pulses: usize) -> ((f64, f64), (f64, f64)) {
        let mut planner = Planner::new(PlannerSettings::default(), PlanLimits::default()).unwrap();
        let mut plan = planner.plan(start, 40.0, &mode).unwrap();
        assert!(!plan.is_robust());
        assert_eq!(plan.pulses().len(), 4);
        let first = plan.pulses()[..pulses].to_vec();
        plan.set_pulses(&first);
        let detuned = |lo: f64| {
            let mut m = mode(lo);
            m.omega *= 1.01;
            m
        };
        let hoist = start.hoist;
        let mut grid = Grid::new(planner.grid.h, planner.drive_lag());
        grid.build(start.rope_length, hoist, &detuned).unwrap();
        let from = grid.start_state(start.trolley, start.sway);
        let k_end = grid.ceil_k(plan.duration() + 3.0);
        let t_end = k_end as f64 * grid.h;
        let (s, _) = grid.run(&plan, from, k_end, None);
        let w = grid.mode_at(t_end).omega;
        let tone = Tone::new(&grid, Plan::default(), from, 0, planner.drive_lag());
        (
            tone.end_sway(plan.pulses(), t_end),
            (s.osc.phi, s.osc.rate / w),
        )
    }

    #[test]
    fn the_closed_form_is_the_simulation_at_constant_length() {
        let (closed, sim) = detuned_sway(&PlanStart::at_rest(0.0, 25.0), 4);
        let size = sim.0.hypot(sim.1);
        let miss = (closed.0 - sim.0).hypot(closed.1 - sim.1);
        // A plain move 1 % off leaves a few mrad; the grid's step means differ from the
        // exact transforms by (w h)^2 / 24 of a pulse's response.
        assert!(size > 1e-3, "{sim:?}");
        assert!(miss < 1e-3 * size, "closed {closed:?} sim {sim:?}");
    }

    #[test]
    fn while_hoisting_the_closed_form_follows_the_phase_and_the_amplitude() {
        let start = PlanStart {
            hoist: Some(HoistForecast {
                target: 35.0,
                speed: 1.0,
                profile: None,
            }),
            ..PlanStart::at_rest(0.0, 15.0)
        };
        // The first pulse alone, at 15 m, seen 25 s later at 35 m: the amplitude has gone
        // up by the action's (mu / w)^(1/2) ratio, the phase by the integral of w.
        let (closed, sim) = detuned_sway(&start, 1);
        let size = sim.0.hypot(sim.1);
        let miss = (closed.0 - sim.0).hypot(closed.1 - sim.1);
        assert!(size > 1e-2, "{sim:?}");
        // Measured 0.9 % (5 % with the phase taken at the pulse's start, 15 % with no
        // amplitude change either).
        assert!(miss < 0.02 * size, "closed {closed:?} sim {sim:?}");
    }

    /// A free sway of 50 mrad carried through a hoist 15 -> 35 m and past its end.
    #[test]
    fn a_free_sway_follows_the_hoist_and_its_end() {
        for (speed, t_end) in [(1.0, 15.0), (1.0, 25.0), (0.5, 45.0)] {
            let mut grid = Grid::new(0.025, 0.1);
            grid.build(15.0, Some(HoistForecast::ramp(35.0, speed)), &mode)
                .unwrap();
            let sway = Oscillator {
                phi: 0.05,
                rate: 0.0,
            };
            let from = grid.start_state(LaggedTrolley::default(), sway);
            let tone = Tone::new(&grid, Plan::default(), from, 0, 0.1);
            let k = grid.ceil_k(t_end);
            let t = k as f64 * grid.h;
            let (s, _) = grid.run(&Plan::default(), from, k, None);
            let sim = (s.osc.phi, s.osc.rate / grid.mode_at(t).omega);
            let closed = tone.end_sway(&[], t);
            let miss = (closed.0 - sim.0).hypot(closed.1 - sim.1);
            // Measured 0.4 % of the amplitude at most.
            assert!(
                miss < 0.01 * 0.05,
                "{speed} m/s, {t_end} s: closed {closed:?} sim {sim:?}"
            );
        }
    }

    #[test]
    fn the_phase_is_the_integral_of_the_frequency() {
        let mut grid = Grid::new(0.025, 0.1);
        grid.build(15.0, Some(HoistForecast::ramp(35.0, 1.0)), &mode)
            .unwrap();
        let n = 40_000;
        let t_end = 30.0;
        let dt = t_end / n as f64;
        let sum: f64 = (0..n)
            .map(|i| grid.mode_at((i as f64 + 0.5) * dt).omega * dt)
            .sum();
        assert!(
            (grid.phase_at(t_end) - sum).abs() < 1e-3,
            "{} vs {sum}",
            grid.phase_at(t_end)
        );
        assert_eq!(grid.phase_at(0.0), 0.0);
    }
}
