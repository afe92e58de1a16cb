//! The physical limit of a path: the same search as [`PathPlanner::plan`] with a rigid
//! load (no sway, no allowance) and the trolley's time-optimal move at its acceleration and
//! speed limits, the baseline the measured path moves are compared with (docs/path.md).

use super::{earliest, Outcome, PathPlanner, PathRefusal, PathRequest, STEP};
use crate::control::path::clearance::{self, Columns, LoadGeometry};
use crate::control::path::profile::Profile;

impl PathPlanner {
    /// The physical limit of this path: a rigid load (no sway, no allowance), the trolley
    /// at its acceleration and speed limits without jerk limit or shaping, the hoist as in
    /// path mode; the earliest release and lowering by the same search [s].
    pub fn rigid_limit(
        &mut self,
        req: &PathRequest,
        profile: &Profile,
    ) -> Result<f64, PathRefusal> {
        self.check(req, profile)?;
        let geometry = LoadGeometry::new(&self.params, &self.settings, req.mass);
        let columns = Columns::new(profile, &geometry, req.start, req.target);
        let clear = self.clear_length(req, profile, &geometry, &columns, 0.0)?;
        let speed = self.settings.hoist_speed(req.mass);
        let (_, raised) = self.hoist(req, clear, speed, None);
        let lim = self.controller.limits;
        let travel = Bang::new(req.target - req.start, lim.max_acceleration, lim.max_speed);
        let vertical = self.settings.clearance;
        let run = |release: f64, lowering: Option<f64>| -> Outcome {
            let (hoist, _) = self.hoist(req, clear, speed, lowering);
            let end = (release + travel.duration).max(hoist.end_time());
            let mut least = f64::INFINITY;
            let mut t = 0.0;
            while t <= end + STEP {
                let x = req.start + travel.distance(t - release);
                let m = clearance::margin(
                    profile,
                    &geometry,
                    &columns,
                    x,
                    0.0,
                    hoist.length(t),
                    0.0,
                    vertical,
                );
                if m.is_nan() || m < 0.0 {
                    return Outcome {
                        least: m,
                        trolley_end: f64::NAN,
                        end: t,
                        hoist,
                        first_plan: None,
                        track: Vec::new(),
                    };
                }
                least = least.min(m);
                t += STEP;
            }
            Outcome {
                least,
                trolley_end: release + travel.duration,
                end,
                hoist,
                first_plan: None,
                track: Vec::new(),
            }
        };
        let release = earliest(0.0, raised, |t| Ok(run(t, None).clear()))?
            .ok_or(PathRefusal::NoClearPath("no rigid path leaves clear"))?;
        let lowering = earliest(raised.max(release), release + travel.duration, |t| {
            Ok(run(release, Some(t)).clear())
        })?
        .ok_or(PathRefusal::NoClearPath("no rigid path lands clear"))?;
        Ok(run(release, Some(lowering)).end)
    }
}

/// A time-optimal rest-to-rest move at an acceleration and a speed limit (no jerk limit).
#[derive(Debug, Clone, Copy)]
struct Bang {
    d: f64,
    a: f64,
    v: f64,
    ramp: f64,
    duration: f64,
}

impl Bang {
    fn new(d: f64, a: f64, vmax: f64) -> Self {
        let dist = d.abs();
        let v = (a * dist).sqrt().min(vmax);
        let ramp = v / a;
        let cruise = if v > 0.0 { (dist - v * ramp) / v } else { 0.0 };
        Self {
            d,
            a,
            v,
            ramp,
            duration: 2.0 * ramp + cruise.max(0.0),
        }
    }

    /// Distance covered `t` [s] after the start (signed).
    fn distance(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration);
        let s = self.d.signum();
        let up = self.ramp.min(t);
        let mut x = 0.5 * self.a * up * up;
        let cruise_end = self.duration - self.ramp;
        if t > self.ramp {
            x += self.v * (t.min(cruise_end) - self.ramp);
        }
        if t > cruise_end {
            let r = t - cruise_end;
            x += self.v * r - 0.5 * self.a * r * r;
        }
        s * x
    }
}
