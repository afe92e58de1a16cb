//! One prediction of a path: the hoist's motion, the trolley's plan run through the
//! nominal drive lag as the controller's positioning mode would run it (its plan at the
//! release on the scheduled hoist motion, its replans when the rope strays),
//! the sway mode's oscillator on the rope length, and the clearance margin every step.
//! Both searches of [`PathPlanner::plan`] ask it whether a release or a lowering time is
//! clear.

use super::{
    scheduled_forecast, Context, Outcome, PathPlanner, PathRefusal, TrackPoint, ARRIVED_DISTANCE,
    ARRIVED_SPEED, LANDING_LEAD, MAX_DURATION, STEP,
};
use crate::control::feedforward::drive_model::LaggedTrolley;
use crate::control::feedforward::planner::{HoistForecast, Plan, PlanStart};
use crate::control::law::two_dof::{MAX_REPLANS, REPLAN_LENGTH};
use crate::control::modal::Oscillator;
use crate::control::path::clearance;

impl PathPlanner {
    /// Predicts the path with the trolley released at `release` and the hoist lowering
    /// from `lowering` (held at the clear length when `None`); stops at the first bin
    /// the load comes too close to.
    pub(super) fn predict(
        &mut self,
        ctx: &Context,
        release: f64,
        lowering: Option<f64>,
    ) -> Result<Outcome, PathRefusal> {
        let s = &self.settings;
        let req = &ctx.req;
        // The whole hoist motion: raise now, lower from `lowering`.
        let (hoist, _) = self.hoist(req, ctx.clear, ctx.speed, lowering);
        let mode_at = self.mode_fn(req.mass);
        let lag = self.controller.drive_lag;
        let vertical = s.clearance + s.height_allowance;
        let mut trolley = LaggedTrolley::at_rest(req.start);
        let mut sway = Oscillator::REST;
        let mut mode = mode_at(hoist.length(0.0));
        let mut plan: Option<Running> = None;
        let mut trolley_end = f64::NAN;
        let mut least = f64::INFINITY;
        let mut first_plan = None;
        let mut track = Vec::with_capacity(1024);
        let landing_from = (req.target_length - s.landing_height - LANDING_LEAD).max(ctx.clear);
        let mut t = 0.0;
        loop {
            let (lo, rate) = hoist.at(t);
            // The forecast the executor schedules for the controller now: the whole hoist
            // motion, the lowering included, so the plan made at the release is solved
            // for it and is not made again when the hoist starts down.
            let forecast = Some(scheduled_forecast(&hoist, t, ctx.speed));
            // The controller's positioning mode, mirrored: a plan when the trolley is
            // released, and a replan whenever the rope strays from the plan's forecast by
            // more than its threshold.
            if plan.is_none() && trolley_end.is_nan() && t >= release - 1e-9 {
                let start = PlanStart {
                    trolley,
                    command: 0.0,
                    sway,
                    rope_length: lo,
                    hoist: forecast,
                };
                let p = self.trolley.plan(&start, req.target, &mode_at)?;
                first_plan = Some(p);
                plan = Some(Running::new(p, t, lo, forecast));
            }
            if let Some(r) = plan.as_mut() {
                let strayed = (lo - r.expected_length(t)).abs() > REPLAN_LENGTH;
                if strayed && r.replans < MAX_REPLANS && t - r.t0 + 1.0 < r.plan.duration() {
                    let start = PlanStart {
                        trolley,
                        command: r.plan.command(t - r.t0),
                        sway,
                        rope_length: lo,
                        hoist: forecast,
                    };
                    r.replans += 1;
                    r.rope = lo;
                    r.forecast = forecast;
                    if let Ok(next) =
                        self.trolley
                            .replan(&r.plan, t - r.t0, &start, req.target, &mode_at)
                    {
                        r.plan = next;
                        r.t0 = t;
                    }
                }
            }
            // The tube around the prediction: what the axes cover in the timing allowance
            // (the controller runs its own plans, the hoist its own drive).
            let m = clearance::margin(
                ctx.profile,
                &ctx.geometry,
                &ctx.columns,
                trolley.x,
                sway.phi,
                lo,
                s.sway_allowance + trolley.v.abs() * s.timing_allowance,
                vertical + rate.abs() * s.timing_allowance,
            );
            if m.is_nan() || m < 0.0 {
                return Ok(Outcome {
                    least: m,
                    trolley_end: f64::NAN,
                    end: t,
                    hoist,
                    first_plan,
                    track,
                });
            }
            least = least.min(m);
            track.push(TrackPoint {
                t,
                x: trolley.x,
                phi: sway.phi,
                lo,
            });
            let u = match &plan {
                Some(r) => {
                    let (p, t0) = (&r.plan, &r.t0);
                    // At rest on the target: the command over and the lagging drive settled
                    // (the plan's own duration adds ten lags of margin).
                    let commanded = p.pulses().iter().map(|q| q.end()).fold(0.0, f64::max);
                    let arrived = t - t0 >= commanded
                        && trolley.v.abs() <= ARRIVED_SPEED
                        && (trolley.x - req.target).abs() <= ARRIVED_DISTANCE;
                    if arrived || t - t0 >= p.duration() {
                        trolley_end = t;
                        plan = None;
                        0.0
                    } else {
                        p.command_mean(t - t0, STEP)
                    }
                }
                None => 0.0,
            };
            // The landing waits for the trolley: a load set down while the trolley still
            // arrives lands swinging, so a lowering that reaches the landing before the
            // trolley is at rest is not feasible.
            if lowering.is_some_and(|l| t >= l)
                && trolley_end.is_nan()
                && lo >= landing_from - 1e-9
                && req.target_length > landing_from
            {
                return Ok(Outcome {
                    least: f64::NEG_INFINITY,
                    trolley_end: f64::NAN,
                    end: t,
                    hoist,
                    first_plan,
                    track,
                });
            }
            let done = !trolley_end.is_nan() && t >= hoist.end_time();
            if done {
                return Ok(Outcome {
                    least,
                    trolley_end,
                    end: t,
                    hoist,
                    first_plan,
                    track,
                });
            }
            if t > MAX_DURATION {
                return Err(PathRefusal::NoClearPath("the predicted move does not end"));
            }
            let a = trolley.step(u, lag, STEP);
            let next = mode_at(hoist.length(t + 0.5 * STEP));
            if next != mode {
                sway.remode(&mode, &next);
                mode = next;
            }
            sway.step(&mode, a, STEP);
            t += STEP;
        }
    }
}

/// A trolley plan being run in the prediction, as the controller keeps it.
struct Running {
    plan: Plan,
    /// When it started [s].
    t0: f64,
    /// The rope length it was made at [m], and its hoist forecast.
    rope: f64,
    forecast: Option<HoistForecast>,
    replans: u32,
}

impl Running {
    fn new(plan: Plan, t0: f64, rope: f64, forecast: Option<HoistForecast>) -> Self {
        Self {
            plan,
            t0,
            rope,
            forecast,
            replans: 0,
        }
    }

    /// Where the plan's forecast puts the rope at `t` [m].
    fn expected_length(&self, t: f64) -> f64 {
        self.forecast
            .map_or(self.rope, |f| f.length_after(self.rope, t - self.t0))
    }
}
