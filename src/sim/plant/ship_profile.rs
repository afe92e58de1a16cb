//! The ship and the quay under the trolley, for path mode: what the simulated PLC's
//! ship-profile system publishes, and the truth the simulator measures the load against.
//!
//! Heights are metres above the quay (the profile's datum); the trolley rail is at
//! `rail_height`. Obstacles are boxes from the ground up to their top: stacks, hatch
//! covers, the ship's rail. The load is a box `load_width` wide, from `load_bottom` below
//! its centre of mass up to the spreader sheaves (the crane's `r` above it), turned with
//! the payload.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::model::{CraneParams, NonlinearModel, State};

/// A bad value in a scenario's `[path]` section (the scenario reports it as its own).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("scenario setting `{key}`: {message}")]
pub struct PathSectionError {
    pub key: String,
    pub message: String,
}

/// One obstacle: everything from `from` to `to` along the trolley travel up to `top`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Left edge [m, trolley coordinate].
    pub from: f64,
    /// Right edge [m].
    pub to: f64,
    /// Top above the quay [m].
    pub top: f64,
    /// What it is (tables and plots).
    #[serde(default)]
    pub name: String,
}

/// `[path]` of a scenario: the profile, and the path move the operator requests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSection {
    /// Trolley rail above the quay [m].
    pub rail_height: f64,
    /// The ground (quay, or the hold's floor) above the quay datum [m]; default 0.
    #[serde(default)]
    pub ground: f64,
    /// The load's bottom below its centre of mass [m]; default 1.3 (a laden container).
    #[serde(default = "default_load_bottom")]
    pub load_bottom: f64,
    pub obstacles: Vec<Obstacle>,
    /// Trolley target of the path move [m].
    pub target: f64,
    /// When the operator requests the move [s]; default 1.
    #[serde(default = "default_request")]
    pub request_at: f64,
}

fn default_load_bottom() -> f64 {
    1.3
}
fn default_request() -> f64 {
    1.0
}

fn bad(key: &str, message: String) -> PathSectionError {
    PathSectionError {
        key: key.into(),
        message,
    }
}

impl PathSection {
    pub fn validate(&self) -> Result<(), PathSectionError> {
        for (key, v) in [
            ("path.rail_height", self.rail_height),
            ("path.ground", self.ground),
            ("path.load_bottom", self.load_bottom),
            ("path.target", self.target),
            ("path.request_at", self.request_at),
        ] {
            if !v.is_finite() {
                return Err(bad(key, format!("must be a finite number, got {v}")));
            }
        }
        if self.rail_height <= self.ground {
            return Err(bad("path.rail_height", "must be above the ground".into()));
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            if !(o.from.is_finite() && o.to.is_finite() && o.top.is_finite() && o.from < o.to) {
                return Err(bad(
                    "path.obstacles",
                    format!("obstacle {i} needs finite from < to and a finite top"),
                ));
            }
            if o.top >= self.rail_height {
                return Err(bad(
                    "path.obstacles",
                    format!("obstacle {i} reaches the trolley rail"),
                ));
            }
        }
        Ok(())
    }

    /// The highest top over `[lo, hi]` [m above the quay] (the ground where nothing is).
    pub fn top_over(&self, lo: f64, hi: f64) -> f64 {
        self.obstacles
            .iter()
            .filter(|o| o.from < hi && o.to > lo)
            .map(|o| o.top)
            .fold(self.ground, f64::max)
    }

    /// The profile as the PLC publishes it: per bin, the unstretched rope length at which
    /// the bottom of a load hanging still would touch the bin's highest top.
    pub fn bins(&self, params: &CraneParams, start: f64, width: f64, n: usize) -> Vec<f64> {
        let c = 0.5 * (params.d - params.w).abs();
        (0..n)
            .map(|i| {
                let l = start + width * i as f64;
                let depth = self.rail_height - self.top_over(l, l + width);
                let drop = depth - params.r - self.load_bottom;
                (drop.max(0.0).powi(2) + c * c).sqrt()
            })
            .collect()
    }

    /// Height of the load's bottom above the quay with `model` hanging at rest on rope
    /// `lo` [m].
    fn resting_bottom(&self, model: &NonlinearModel, lo: f64) -> f64 {
        let s = model.equilibrium(0.0, lo);
        self.rail_height + (s.y - model.rail_height) - self.load_bottom
    }

    /// The rope length [m] at which the load (the model's mass) hangs at rest with its
    /// bottom on the highest top under it at trolley position `x` (its support).
    pub fn resting_length(&self, model: &NonlinearModel, x: f64, half_width: f64) -> f64 {
        self.length_for_bottom(model, self.top_over(x - half_width, x + half_width))
    }

    /// The rope length [m] at which the load (the model's mass) hangs at rest with its
    /// bottom `bottom` [m] above the quay (what a driver reads off his rope-length display
    /// for a height he wants).
    pub fn length_for_bottom(&self, model: &NonlinearModel, bottom: f64) -> f64 {
        let (mut a, mut b) = (0.5, 2.0 * self.rail_height);
        for _ in 0..80 {
            let m = 0.5 * (a + b);
            if self.resting_bottom(model, m) > bottom {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    }

    /// The load's four corners [(x, height above the quay)] for payload state `s`.
    pub fn corners(&self, model: &NonlinearModel, s: &State, half_width: f64) -> [(f64, f64); 4] {
        let (sn, cs) = s.theta.sin_cos();
        let up = model.params.r;
        let body = [
            (-half_width, -self.load_bottom),
            (half_width, -self.load_bottom),
            (half_width, up),
            (-half_width, up),
        ];
        let y0 = self.rail_height + (s.y - model.rail_height);
        body.map(|(bx, by)| (s.x + bx * cs - by * sn, y0 + bx * sn + by * cs))
    }

    /// The true clearance [m]: the least distance from the load (corners `load`) to any
    /// obstacle or the ground, negative when it cuts into one. `skip`: obstacles not
    /// counted (the supports the load is picked up from or landed on while it is above
    /// them); index `obstacles.len()` is the ground.
    pub fn clearance(&self, load: &[(f64, f64); 4], skip: &[usize]) -> f64 {
        let mut least = f64::INFINITY;
        let lowest = load.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        if !skip.contains(&self.obstacles.len()) {
            least = least.min(lowest - self.ground);
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            if skip.contains(&i) {
                continue;
            }
            let rect = [
                (o.from, self.ground - 100.0),
                (o.to, self.ground - 100.0),
                (o.to, o.top),
                (o.from, o.top),
            ];
            least = least.min(polygon_distance(load, &rect));
        }
        least
    }

    /// The true clearance [m] of the load at `corners` ([`PathSection::corners`]): the
    /// least distance to any obstacle or the ground, the supports in `skip` left out while
    /// the load is wholly above them (the stack it is picked up from, the one it lands on).
    pub fn true_clearance(&self, corners: &[(f64, f64); 4], skip: &[usize]) -> f64 {
        let (xl, xr) = corners
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                (a.min(c.0), b.max(c.0))
            });
        let above: Vec<usize> = skip
            .iter()
            .copied()
            .filter(|i| {
                self.obstacles
                    .get(*i)
                    .is_none_or(|o| xl >= o.from && xr <= o.to)
            })
            .collect();
        self.clearance(corners, &above)
    }

    /// The obstacles that carry the load at trolley position `x`: those whose top is the
    /// highest under the load's width there (the ground when none is).
    pub fn supports(&self, x: f64, half_width: f64) -> Vec<usize> {
        let top = self.top_over(x - half_width, x + half_width);
        let mut v: Vec<usize> = self
            .obstacles
            .iter()
            .enumerate()
            .filter(|(_, o)| o.from < x + half_width && o.to > x - half_width && o.top >= top)
            .map(|(i, _)| i)
            .collect();
        if v.is_empty() {
            v.push(self.obstacles.len());
        }
        v
    }
}

/// Distance between two convex quadrilaterals; negative (the least separating-axis
/// overlap) when they intersect.
fn polygon_distance(a: &[(f64, f64); 4], b: &[(f64, f64); 4]) -> f64 {
    let mut overlap = f64::INFINITY;
    for poly in [a, b] {
        for i in 0..4 {
            let (p, q) = (poly[i], poly[(i + 1) % 4]);
            let (nx, ny) = (q.1 - p.1, p.0 - q.0);
            let len = nx.hypot(ny);
            if len == 0.0 {
                continue;
            }
            let proj = |pts: &[(f64, f64); 4]| {
                pts.iter()
                    .map(|r| (r.0 * nx + r.1 * ny) / len)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        (lo.min(v), hi.max(v))
                    })
            };
            let (a0, a1) = proj(a);
            let (b0, b1) = proj(b);
            let o = a1.min(b1) - a0.max(b0);
            if o <= 0.0 {
                overlap = f64::NAN;
                break;
            }
            overlap = overlap.min(o);
        }
        if overlap.is_nan() {
            break;
        }
    }
    if !overlap.is_nan() {
        return -overlap;
    }
    let mut d = f64::INFINITY;
    for (pts, poly) in [(a, b), (b, a)] {
        for p in pts {
            for i in 0..4 {
                d = d.min(point_segment(*p, poly[i], poly[(i + 1) % 4]));
            }
        }
    }
    d
}

fn point_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section() -> PathSection {
        PathSection {
            rail_height: 45.0,
            ground: 0.0,
            load_bottom: 1.3,
            obstacles: vec![Obstacle {
                from: 10.0,
                to: 20.0,
                top: 20.0,
                name: "stack".into(),
            }],
            target: 30.0,
            request_at: 1.0,
        }
    }

    #[test]
    fn a_load_resting_on_its_support_touches_it_and_the_bins_say_so() {
        let s = section();
        let p = CraneParams::default();
        let model = NonlinearModel::new(p, 40_000.0).unwrap();
        let lo = s.resting_length(&model, 15.0, 1.22);
        let st = model.equilibrium(15.0, lo);
        let c = s.corners(&model, &st, 1.22);
        assert!((c[0].1 - 20.0).abs() < 1e-9, "{c:?}");
        // Its support skipped, the ground is far below; counted, it touches.
        assert!(s.clearance(&c, &[0]) > 19.0);
        assert!(s.clearance(&c, &[]).abs() < 1e-6);
        // The published bin: the same rope without the stretch (40 t on 1e6 N/m: 0.196 m).
        let bins = s.bins(&p, 14.0, 2.0, 1);
        assert!((bins[0] - lo - 0.1962).abs() < 2e-3, "{} {lo}", bins[0]);
        assert_eq!(s.supports(15.0, 1.22), vec![0]);
        assert_eq!(s.supports(5.0, 1.22), vec![1]);
    }

    #[test]
    fn the_distance_to_a_stack_beside_the_load_is_the_gap_between_them() {
        let s = section();
        let model = NonlinearModel::new(CraneParams::default(), 40_000.0).unwrap();
        let mut st = model.equilibrium(8.0, 30.0);
        let c = s.corners(&model, &st, 1.22);
        // Beside the stack, below its top: the horizontal gap 10 - (8 + 1.22).
        assert!(c[1].1 < 20.0);
        assert!((s.clearance(&c, &[1]) - 0.78).abs() < 1e-9);
        // Into it: negative.
        st.x = 9.5;
        let c = s.corners(&model, &st, 1.22);
        assert!(s.clearance(&c, &[1]) < 0.0);
    }

    #[test]
    fn a_bad_path_section_names_its_key() {
        let text = |obstacles: &str| {
            format!(
                "name = \"t\"\n[payload]\nmass = 20000.0\n[hoist]\ninitial_length = 20.0\n\
                 [[operator.steps]]\nwait = 1.0\n[path]\nrail_height = 45.0\ntarget = 10.0\n\
                 obstacles = [{obstacles}]\n"
            )
        };
        let ok = text("{ from = 1.0, to = 2.0, top = 5.0 }");
        assert!(crate::sim::Scenario::from_toml_str(&ok, "t").is_ok());
        let e =
            crate::sim::Scenario::from_toml_str(&text("{ from = 2.0, to = 1.0, top = 5.0 }"), "t")
                .unwrap_err()
                .to_string();
        assert!(
            e.contains("path.obstacles") && e.contains("from < to"),
            "{e}"
        );
        let e =
            crate::sim::Scenario::from_toml_str(&text("{ from = 1.0, to = 2.0, top = 50.0 }"), "t")
                .unwrap_err()
                .to_string();
        assert!(e.contains("reaches the trolley rail"), "{e}");
    }
}
