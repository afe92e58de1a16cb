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
//! Integration: classical 4th-order Runge-Kutta with a fixed step. The fastest modes of the
//! paper's crane are the stretch mode (sqrt(2k/m): 10 rad/s at 20 t) and the payload-rotation
//! mode (10.3 rad/s at 20 t / 35 m, 7.4 rad/s at 80 t), so [`DEFAULT_STEP`] = 1 ms gives
//! omega*h <= 0.011 and the study's 5 ms gives omega*h <= 0.052, both far inside RK4's
//! stability limit (2.8). Measured step error: docs/model.md (5 ms: 1.7e-9 m over 100 s).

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

    /// `ax`: an extra horizontal acceleration of the payload (external force / mass).
    #[inline]
    fn deriv(&self, s: &State, u: f64, lo: f64, ax: f64) -> Deriv {
        let a = self.accelerations(s, u, lo);
        [s.vx, s.vy, s.omega, a[0] + ax, a[1], a[2]]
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
        self.step_with_force(s, trolley, hoist, 0.0, dt);
    }

    /// [`NonlinearModel::step`] with an external horizontal force `force` [N] on the
    /// payload (a wind gust), constant over the step. `force = 0` is exactly `step`.
    #[inline]
    pub fn step_with_force(
        &self,
        s: &mut State,
        trolley: Trolley,
        hoist: Hoist,
        force: f64,
        dt: f64,
    ) {
        let ax = force / self.mass;
        let h2 = 0.5 * dt;
        let u0 = trolley.position;
        let um = trolley.position_after(h2);
        let u1 = trolley.position_after(dt);
        let l0 = hoist.length;
        let lm = hoist.length + hoist.rate * h2;
        let l1 = hoist.length + hoist.rate * dt;
        let k1 = self.deriv(s, u0, l0, ax);
        let k2 = self.deriv(&Self::offset(s, &k1, h2), um, lm, ax);
        let k3 = self.deriv(&Self::offset(s, &k2, h2), um, lm, ax);
        let k4 = self.deriv(&Self::offset(s, &k3, dt), u1, l1, ax);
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

    /// A payload at rest in the shape of the linear model's coordinates: the centre line E-F
    /// (of its static-equilibrium length at `lo`) turned by `phi` from the vertical, the
    /// payload turned by `theta`. Used to start free-sway runs and tests.
    pub fn displaced(&self, u: f64, lo: f64, phi: f64, theta: f64) -> State {
        let eq = self.equilibrium(u, lo);
        let line = self.rail_height - (eq.y + self.params.r);
        let (sp, cp) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        let fx = u + line * sp;
        let fy = self.rail_height - line * cp;
        State {
            x: fx + self.params.r * st,
            y: fy - self.params.r * ct,
            theta,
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
    use crate::model::linear::mass_stiffness;
    use crate::model::{elastic_omega_sq, stretched_elastic_omega_sq, Frequencies};

    fn paper_crane(mass: f64) -> NonlinearModel {
        NonlinearModel::new(CraneParams::default(), mass).unwrap()
    }

    fn finite(s: &State) -> bool {
        [s.x, s.y, s.theta, s.vx, s.vy, s.omega]
            .iter()
            .all(|v| v.is_finite())
    }

    /// theta / phi of the linear sway mode (the smaller eigenvector of the Eq. 44 block).
    fn sway_mode_ratio(p: &CraneParams, lo: f64, m: f64) -> f64 {
        let (mm, kk) = mass_stiffness(p, lo, m);
        let lam = elastic_omega_sq(p, lo, m);
        -(kk[(1, 1)] - lam * mm[(1, 1)]) / (kk[(1, 2)] - lam * mm[(1, 2)])
    }

    /// Times of upward zero crossings of `signal` sampled every `dt`, linearly interpolated.
    fn up_crossings(signal: &[f64], dt: f64) -> Vec<f64> {
        signal
            .windows(2)
            .enumerate()
            .filter(|(_, w)| w[0] < 0.0 && w[1] >= 0.0)
            .map(|(i, w)| (i as f64 + w[0] / (w[0] - w[1])) * dt)
            .collect()
    }

    #[test]
    fn equilibrium_balances_forces() {
        let m = paper_crane(50e3);
        let s = m.equilibrium(3.0, 25.0);
        let a = m.accelerations(&s, 3.0, 25.0);
        assert!(a.iter().all(|v| v.abs() < 1e-9), "{a:?}");
    }

    #[test]
    fn static_equilibrium_stays_put_for_100_s() {
        for (mass, lo) in [(20e3, 15.0), (50e3, 25.0), (80e3, 35.0)] {
            let m = paper_crane(mass);
            let s0 = m.equilibrium(0.0, lo);
            let mut s = s0;
            let mut worst = 0.0f64;
            for _ in 0..100_000 {
                m.step(
                    &mut s,
                    Trolley::at_rest(0.0),
                    Hoist::fixed(lo),
                    DEFAULT_STEP,
                );
                worst = worst
                    .max((s.x - s0.x).abs())
                    .max((s.y - s0.y).abs())
                    .max((s.theta * m.params.r).abs());
            }
            println!("equilibrium {mass} kg {lo} m: max drift {worst:.2e} m over 100 s");
            assert!(worst < 1e-9, "{mass} kg at {lo} m drifted {worst:e} m");
        }
    }

    /// With the trolley fixed and the hoist holding, kinetic + gravity + strain energy is a
    /// constant of the motion. The absolute total is dominated by the gravity term of the
    /// hanging payload (about 1e7 J), so a relative error against it would be meaningless;
    /// the test measures the drift relative to the energy ABOVE static equilibrium, i.e.
    /// the energy of the sway actually being integrated (here about 1e4 J), over 600 s.
    #[test]
    fn energy_above_equilibrium_is_conserved_over_600_s() {
        let (mass, lo) = (30e3, 25.0);
        let m = paper_crane(mass);
        let e_static = m.energy(&m.equilibrium(0.0, lo), 0.0, lo);
        // A sway of about 1 m plus a 2 cm vertical offset (excites the stretch mode too).
        let mut s = m.displaced(0.0, lo, 0.04, 0.0);
        s.y += 0.02;
        let e0 = m.energy(&s, 0.0, lo) - e_static;
        assert!(e0 > 1e3, "perturbation energy {e0}");
        let mut worst = 0.0f64;
        for i in 0..600_000 {
            m.step(
                &mut s,
                Trolley::at_rest(0.0),
                Hoist::fixed(lo),
                DEFAULT_STEP,
            );
            if i % 100 == 0 {
                let e = m.energy(&s, 0.0, lo) - e_static;
                worst = worst.max((e - e0).abs() / e0);
            }
        }
        println!("perturbation energy {e0:.1} J, max relative drift {worst:.2e} over 600 s");
        assert!(worst < 1e-6, "relative perturbation-energy drift {worst:e}");
    }

    #[test]
    fn small_free_sway_has_the_eq47_period() {
        let p = CraneParams::default();
        for (mass, lo) in [(30e3, 25.0), (80e3, 25.0), (50e3, 15.0), (50e3, 35.0)] {
            let m = paper_crane(mass);
            let phi = 0.005;
            let mut s = m.displaced(0.0, lo, phi, phi * sway_mode_ratio(&p, lo, mass));
            let dt = 0.005;
            let n = (300.0 / dt) as usize;
            let mut xs = Vec::with_capacity(n);
            for _ in 0..n {
                m.step(&mut s, Trolley::at_rest(0.0), Hoist::fixed(lo), dt);
                xs.push(lateral_offset(&s, 0.0));
            }
            let c = up_crossings(&xs, dt);
            let simulated = (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
            let eq47 = Frequencies::from_omega_sq(elastic_omega_sq(&p, lo, mass)).period;
            let err = (simulated - eq47).abs() / eq47;
            println!(
                "free sway {mass} kg {lo} m: {simulated:.5} s vs Eq. 47 {eq47:.5} s ({:.3} %)",
                err * 100.0
            );
            assert!(
                err < 0.01,
                "{mass} kg {lo} m: simulated {simulated} s vs Eq. 47 {eq47} s"
            );
            // Eq. 47 on the statically stretched ropes closes most of that gap.
            let stretched =
                Frequencies::from_omega_sq(stretched_elastic_omega_sq(&p, lo, mass)).period;
            let err_s = (simulated - stretched).abs() / stretched;
            println!(
                "free sway {mass} kg {lo} m: stretched Eq. 47 {stretched:.5} s ({:.3} %)",
                err_s * 100.0
            );
            assert!(
                err_s < 0.001 && err_s < err / 4.0,
                "{mass} kg {lo} m: simulated {simulated} s vs stretched Eq. 47 {stretched} s"
            );
        }
    }

    /// The step-size error figure of docs/model.md: a 100 s pulse run (0.5 m/s^2 for 1 s,
    /// 30 t, 25 m) at steps h against the same run at 0.25 ms; RK4 is 4th order, so the
    /// error must fall ~h^4 (x16 from 10 ms to 5 ms).
    #[test]
    fn rk4_step_error_against_a_finer_step() {
        fn run(h: f64) -> Vec<(f64, f64)> {
            let m = paper_crane(30e3);
            let lo = 25.0;
            let mut s = m.equilibrium(0.0, lo);
            let mut tr = Trolley::at_rest(0.0);
            let n = (100.0 / h).round() as usize;
            let pulse = (1.0 / h).round() as usize;
            let every = (0.05 / h).round() as usize;
            let mut out = Vec::new();
            for i in 0..n {
                tr.acceleration = if i < pulse { 0.5 } else { 0.0 };
                m.step(&mut s, tr, Hoist::fixed(lo), h);
                tr = tr.advanced(h);
                if (i + 1) % every == 0 {
                    out.push((s.x - tr.position, s.y));
                }
            }
            out
        }
        let reference = run(0.00025);
        let err = |h: f64| {
            run(h)
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a.0 - b.0).abs().max((a.1 - b.1).abs()))
                .fold(0.0f64, f64::max)
        };
        let e10 = err(0.01);
        let e5 = err(0.005);
        let e1 = err(0.001);
        println!(
            "max position error over 100 s: 10 ms {e10:.3e} m, 5 ms {e5:.3e} m, 1 ms {e1:.3e} m"
        );
        assert!(e5 < 1e-8, "5 ms: {e5:e} m");
        // 1 ms is at the rounding floor of summing 1e5..4e5 steps on a ~28 m coordinate.
        assert!(e1 < 1e-10, "1 ms: {e1:e} m");
        // 4th order: halving the step divides the error by ~16 (2nd order would give 4).
        assert!(e10 / e5 > 10.0, "not 4th order: {e10:e} / {e5:e}");
    }

    #[test]
    fn payload_thrown_upward_goes_slack_without_nan() {
        let lo = 25.0;
        let m = paper_crane(30e3);
        let mut s = m.equilibrium(0.0, lo);
        s.vy = 4.0;
        s.vx = 1.0;
        s.omega = 0.3;
        let mut slack_steps = 0;
        for _ in 0..30_000 {
            m.step(
                &mut s,
                Trolley::at_rest(0.0),
                Hoist::fixed(lo),
                DEFAULT_STEP,
            );
            assert!(finite(&s), "{s:?}");
            let t = m.tensions(&s, 0.0, lo);
            assert!(t.iter().all(|v| v.is_finite() && *v >= 0.0), "{t:?}");
            if t == [0.0, 0.0] {
                slack_steps += 1;
                let a = m.accelerations(&s, 0.0, lo);
                assert_eq!(
                    a,
                    [0.0, -m.params.g, 0.0],
                    "free flight while both cables slack"
                );
            }
        }
        println!("thrown payload: both cables slack for {slack_steps} steps of 1 ms");
        // 4 m/s upward: about 0.8 s of free flight per throw.
        assert!(slack_steps > 300, "slack for only {slack_steps} steps");
    }

    #[test]
    fn hoisting_changes_the_cable_length_and_settles_at_the_new_equilibrium() {
        let m = paper_crane(40e3);
        let (l_start, l_end, rate): (f64, f64, f64) = (30.0, 20.0, -0.5);
        let dt = DEFAULT_STEP;
        let mut s = m.equilibrium(0.0, l_start);
        let mut lo = l_start;
        let mut max_tension_dev = 0.0f64;
        while lo > l_end {
            let r = rate.max((l_end - lo) / dt);
            m.step(
                &mut s,
                Trolley::at_rest(0.0),
                Hoist {
                    length: lo,
                    rate: r,
                },
                dt,
            );
            lo += r * dt;
            let t = m.tensions(&s, 0.0, lo);
            let weight = m.mass * m.params.g;
            max_tension_dev = max_tension_dev.max(((t[0] + t[1]) - weight).abs() / weight);
        }
        assert!((lo - l_end).abs() < 1e-9);
        // Starting to hoist at speed v with no ramp excites the stretch mode: the spring-mass
        // bounce adds v sqrt(2 k m) to the weight (two cables in parallel: stiffness 2k).
        let bounce = rate.abs() * (2.0 * m.params.k * m.mass).sqrt() / (m.mass * m.params.g);
        assert!(
            (max_tension_dev - bounce).abs() < 0.1 * bounce,
            "tension deviation {max_tension_dev} vs spring-mass bounce {bounce}"
        );
        // Mean vertical position over the next 60 s (the stop leaves a ~7 cm bounce) equals
        // the static equilibrium at 20 m.
        let eq = m.equilibrium(0.0, l_end);
        let mut sum = 0.0;
        let n = 60_000;
        for _ in 0..n {
            m.step(&mut s, Trolley::at_rest(0.0), Hoist::fixed(l_end), dt);
            sum += s.y;
        }
        let mean = sum / n as f64;
        println!(
            "hoisting: tension overshoot {max_tension_dev:.4} (bounce {bounce:.4}), mean y off by {:.2e} m",
            mean - eq.y
        );
        assert!((mean - eq.y).abs() < 1e-3, "mean y {mean} vs {}", eq.y);
        assert!((eq.y - m.equilibrium(0.0, l_start).y - 10.0).abs() < 0.01);
    }
}
