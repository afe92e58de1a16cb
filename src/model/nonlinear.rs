//! The full nonlinear planar model, Eq. 22-27 of the paper: a rigid payload hung from the
//! trolley by two elastic, tension-only cables (AC on the left, BD on the right).
//!
//! Coordinates: x to the right along the trolley rail, y up, the rail at y = `rail_height`.
//! The payload's generalised coordinates are its centre of mass (x, y) and rotation theta.
//! The trolley position u(t) and the unstretched cable length lo(t) are inputs: within one
//! integration step the trolley moves with constant acceleration and the hoist with constant
//! speed, so any trolley motion that is piecewise-quadratic at the step size is represented
//! exactly.
//!
//! Integration: classical 4th-order Runge-Kutta with a fixed step. [`DEFAULT_STEP`] = 1 ms
//! keeps omega*h <= 0.02 for the stiffest mode of the paper's crane (about 17 rad/s at 20 t),
//! where the RK4 local error is ~1e-10 of the state amplitude.

use super::error::{positive, ModelError};
use super::params::CraneParams;

/// The integration step used by the simulator and the study unless told otherwise [s].
pub const DEFAULT_STEP: f64 = 1.0e-3;

/// Payload state: position, rotation and their rates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Centre-of-mass x [m].
    pub x: f64,
    /// Centre-of-mass y [m] (negative: below the rail).
    pub y: f64,
    /// Payload rotation [rad], counter-clockwise positive.
    pub theta: f64,
    /// dx/dt [m/s].
    pub vx: f64,
    /// dy/dt [m/s].
    pub vy: f64,
    /// dtheta/dt [rad/s].
    pub omega: f64,
}

/// Trolley motion over one step: position and velocity at the start, constant acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Trolley {
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
}

impl Trolley {
    /// A trolley standing still at `position`.
    pub fn at_rest(position: f64) -> Self {
        Self {
            position,
            velocity: 0.0,
            acceleration: 0.0,
        }
    }

    fn position_after(&self, s: f64) -> f64 {
        self.position + self.velocity * s + 0.5 * self.acceleration * s * s
    }

    /// The trolley state after `dt` of this motion.
    pub fn advanced(&self, dt: f64) -> Self {
        Self {
            position: self.position_after(dt),
            velocity: self.velocity + self.acceleration * dt,
            acceleration: self.acceleration,
        }
    }
}

/// Hoist motion over one step: unstretched cable length at the start, constant rate
/// (positive = lowering, the cable gets longer).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Hoist {
    pub length: f64,
    pub rate: f64,
}

impl Hoist {
    /// A hoist holding `length`.
    pub fn fixed(length: f64) -> Self {
        Self { length, rate: 0.0 }
    }
}

/// The crane with one payload mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearModel {
    pub params: CraneParams,
    /// Suspended mass [kg]. May be changed between steps (a container picked up or set down).
    pub mass: f64,
    /// Height of the trolley sheave line [m].
    pub rail_height: f64,
}

/// Derivative of the state vector [x, y, theta, vx, vy, omega].
type Deriv = [f64; 6];

impl NonlinearModel {
    /// A model of crane `params` carrying `mass` [kg], rail at height 0.
    pub fn new(params: CraneParams, mass: f64) -> Result<Self, ModelError> {
        let params = params.validated()?;
        positive("mass", mass)?;
        Ok(Self {
            params,
            mass,
            rail_height: 0.0,
        })
    }

    /// Cable vectors (payload sheave -> trolley sheave) for AC and BD.
    #[inline]
    fn cables(&self, s: &State, u: f64) -> [([f64; 2], [f64; 2]); 2] {
        let p = &self.params;
        let (sn, cs) = s.theta.sin_cos();
        let hw = 0.5 * p.w;
        let hd = 0.5 * p.d;
        // body points C = [-w/2, R], D = [+w/2, R]; trolley points A = [u - d/2, h], B = [u + d/2, h]
        let mut out = [([0.0; 2], [0.0; 2]); 2];
        for (i, side) in [-1.0, 1.0].into_iter().enumerate() {
            let sx = side * hw;
            let sy = p.r;
            let ax = cs * sx - sn * sy;
            let ay = sn * sx + cs * sy;
            let d = [u + side * hd - s.x - ax, self.rail_height - s.y - ay];
            // B(theta) s = dA/dtheta s
            let bs = [-sn * sx - cs * sy, cs * sx - sn * sy];
            out[i] = (d, bs);
        }
        out
    }

    /// Cable tensions [N] of AC and BD (zero when slack).
    pub fn tensions(&self, s: &State, u: f64, lo: f64) -> [f64; 2] {
        let c = self.cables(s, u);
        c.map(|(d, _)| self.params.k * ((d[0] * d[0] + d[1] * d[1]).sqrt() - lo).max(0.0))
    }

    /// Accelerations [x'', y'', theta''] for the payload at `s`, trolley at `u`, cable `lo`.
    #[inline]
    pub fn accelerations(&self, s: &State, u: f64, lo: f64) -> [f64; 3] {
        let p = &self.params;
        let mut q = [0.0, -self.mass * p.g, 0.0];
        for (d, bs) in self.cables(s, u) {
            let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
            let t = p.k * (l - lo).max(0.0);
            // l cannot reach 0 while taut (t > 0 needs l > lo > 0); guard the slack case.
            let f = if t > 0.0 { t / l } else { 0.0 };
            q[0] += f * d[0];
            q[1] += f * d[1];
            q[2] += f * (d[0] * bs[0] + d[1] * bs[1]);
        }
        [
            q[0] / self.mass,
            q[1] / self.mass,
            q[2] / p.inertia(self.mass),
        ]
    }

    #[inline]
    fn deriv(&self, s: &State, u: f64, lo: f64) -> Deriv {
        let a = self.accelerations(s, u, lo);
        [s.vx, s.vy, s.omega, a[0], a[1], a[2]]
    }

    #[inline]
    fn offset(s: &State, k: &Deriv, h: f64) -> State {
        State {
            x: s.x + h * k[0],
            y: s.y + h * k[1],
            theta: s.theta + h * k[2],
            vx: s.vx + h * k[3],
            vy: s.vy + h * k[4],
            omega: s.omega + h * k[5],
        }
    }

    /// Advances `s` by `dt` (one RK4 step) with the trolley and hoist moving as given.
    #[inline]
    pub fn step(&self, s: &mut State, trolley: Trolley, hoist: Hoist, dt: f64) {
        let h2 = 0.5 * dt;
        let u0 = trolley.position;
        let um = trolley.position_after(h2);
        let u1 = trolley.position_after(dt);
        let l0 = hoist.length;
        let lm = hoist.length + hoist.rate * h2;
        let l1 = hoist.length + hoist.rate * dt;
        let k1 = self.deriv(s, u0, l0);
        let k2 = self.deriv(&Self::offset(s, &k1, h2), um, lm);
        let k3 = self.deriv(&Self::offset(s, &k2, h2), um, lm);
        let k4 = self.deriv(&Self::offset(s, &k3, dt), u1, l1);
        let w = dt / 6.0;
        s.x += w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
        s.y += w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
        s.theta += w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
        s.vx += w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]);
        s.vy += w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]);
        s.omega += w * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]);
    }

    /// Static equilibrium with the trolley at `u` and cable length `lo`: payload straight
    /// below the trolley, both cables stretched by the weight.
    pub fn equilibrium(&self, u: f64, lo: f64) -> State {
        let p = &self.params;
        let c = 0.5 * (p.d - p.w);
        let half_weight = 0.5 * self.mass * p.g;
        // Solve k (l - lo) z / l = m g / 2 for the vertical cable extent z, l = sqrt(c^2 + z^2).
        let mut z = (lo * lo - c * c).max(0.0).sqrt() + half_weight / p.k;
        for _ in 0..50 {
            let l = (c * c + z * z).sqrt();
            let f = p.k * (l - lo) * z / l - half_weight;
            // d/dz [k (l - lo) z / l] = k (z^2 / l^2 + (l - lo) c^2 / l^3)
            let df = p.k * (z * z / (l * l) + (l - lo) * c * c / (l * l * l));
            let dz = f / df;
            z -= dz;
            if dz.abs() < 1e-14 * z.abs() {
                break;
            }
        }
        State {
            x: u,
            y: self.rail_height - z - p.r,
            ..State::default()
        }
    }

    /// Total energy [J]: kinetic + gravity (zero at the rail) + cable strain.
    pub fn energy(&self, s: &State, u: f64, lo: f64) -> f64 {
        let p = &self.params;
        let kinetic = 0.5 * self.mass * (s.vx * s.vx + s.vy * s.vy)
            + 0.5 * p.inertia(self.mass) * s.omega * s.omega;
        let gravity = self.mass * p.g * (s.y - self.rail_height);
        let strain: f64 = self
            .cables(s, u)
            .iter()
            .map(|(d, _)| {
                let e = ((d[0] * d[0] + d[1] * d[1]).sqrt() - lo).max(0.0);
                0.5 * p.k * e * e
            })
            .sum();
        kinetic + gravity + strain
    }

    /// Angle of the centre line E-F (trolley midpoint to spreader midpoint) from the
    /// vertical [rad], positive when the spreader is ahead (+x) of the trolley: the phi of
    /// the linear model (Eq. 28-44).
    pub fn sway_angle(&self, s: &State, u: f64) -> f64 {
        let (sn, cs) = s.theta.sin_cos();
        let fx = s.x - self.params.r * sn;
        let fy = s.y + self.params.r * cs;
        (fx - u).atan2(self.rail_height - fy)
    }
}

/// The payload's lateral offset from the trolley, x - u [m]: the sway an operator sees.
pub fn lateral_offset(s: &State, u: f64) -> f64 {
    s.x - u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilibrium_balances_forces() {
        let m = NonlinearModel::new(CraneParams::default(), 50e3).unwrap();
        let s = m.equilibrium(3.0, 25.0);
        let a = m.accelerations(&s, 3.0, 25.0);
        assert!(a.iter().all(|v| v.abs() < 1e-9), "{a:?}");
    }
}
