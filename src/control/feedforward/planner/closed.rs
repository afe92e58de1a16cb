//! Closed-form start values for the pulse solves: the single-mode model with the mode held
//! constant is linear time-invariant, so its residual after all input has ended is a sum of
//! Fourier-type transforms (exact for that model):
//!
//! ```text
//! w = phi' + i w phi        w' = i w w - b a       a' = (u - a) / lag
//! zero residual  <=>  sum_pieces U = Y,   U = integral of u(r) e^(-i w (r - t0)) dr,
//!                     Y = w(t0) (1 + i w lag) / b - a(t0) lag
//! ```
//!
//! (w(t0), a(t0): the state at t0 of the motion without the pulses being solved). A
//! jerk-limited pulse of amplitude A, ramps r, plateau f starting at s is a box of length
//! r + f convolved with a unit box of length r, so
//! U = A e^(-i w (s - t0)) (1 - e^(-i w (r + f))) / (i w) (1 - e^(-i w r)) / (i w r).
//!
//! The planner uses these with the mode of the pair's middle (hoisting makes them
//! approximate); Newton on the simulated models does the rest.

use nalgebra::Complex;

use super::plan::Pulse;

pub(crate) type C = Complex<f64>;

/// (1 - e^(-i w L)) / (i w L), -> 1 as w L -> 0.
fn unit_box(omega: f64, len: f64) -> C {
    let x = omega * len;
    if x.abs() < 1e-6 {
        return C::new(1.0, -0.5 * x);
    }
    let (s, c) = x.sin_cos();
    // 1 - e^(-ix) = (1 - cos x) + i sin x ; divided by i x
    C::new(1.0 - c, s) / C::new(0.0, x)
}

/// Transform of `p` with origin `t0` at frequency `omega`.
pub(crate) fn pulse_transform(p: &Pulse, omega: f64, t0: f64) -> C {
    if p.amplitude == 0.0 {
        return C::new(0.0, 0.0);
    }
    let len = p.rise + p.flat;
    let shift = C::from_polar(1.0, -omega * (p.start - t0));
    shift * (p.amplitude * len) * unit_box(omega, len) * unit_box(omega, p.rise)
}

/// Y: what the pulses still to come must produce, from the state at t0 of the motion
/// without them (w = phi' + i w phi, lagged acceleration `a`).
pub(crate) fn target_transform(
    phi: f64,
    rate: f64,
    a: f64,
    omega: f64,
    coupling: f64,
    lag: f64,
) -> C {
    C::new(rate, omega * phi) * C::new(1.0, omega * lag) / coupling - a * lag
}

/// One pulse pair: the first starts at `start`, widths p1 and total - p1, the second `d`
/// after the first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pair {
    pub start: f64,
    pub p1: f64,
    pub d: f64,
    /// When the second pulse ends [s].
    pub end: f64,
    /// An edge root: a pulse (almost) empty where that leaves a timing undetermined.
    pub degenerate: bool,
}

/// The pair family: pulses of sign `sign`, level `level`, jerk `jerk`, total width
/// `total`, at frequency `omega`.
pub(crate) struct PairShape {
    pub sign: f64,
    pub level: f64,
    pub jerk: f64,
    pub total: f64,
    pub omega: f64,
    /// Whether a first pulse of (almost) zero width is acceptable (a pair with a fixed
    /// start: the second pulse alone, delayed by d).
    pub empty_first_ok: bool,
}

const SCAN: usize = 24;

/// [`PairShape`] with what every transform of it shares.
struct Shape<'a> {
    s: &'a PairShape,
    ramp: f64,
    /// sign level (1 - e^(-i w ramp)) / (i w ramp) / (i w): G(p) for p >= ramp is this
    /// times (1 - e^(-i w p)).
    k: C,
}

impl<'a> Shape<'a> {
    fn new(s: &'a PairShape) -> Self {
        let ramp = if s.jerk.is_finite() {
            s.level / s.jerk
        } else {
            0.0
        };
        let k = unit_box(s.omega, ramp) * (s.sign * s.level) / C::new(0.0, s.omega);
        Self { s, ramp, k }
    }

    fn pulse(&self, width: f64) -> Pulse {
        Pulse::jerk_limited(0.0, self.s.sign, self.s.level, self.s.jerk, width)
    }

    /// Transform of the pulse of `width` starting at 0.
    #[inline]
    fn g(&self, width: f64) -> C {
        if width >= self.ramp {
            let (sn, cs) = (self.s.omega * width).sin_cos();
            self.k * C::new(1.0 - cs, sn)
        } else {
            pulse_transform(&self.pulse(width), self.s.omega, 0.0)
        }
    }
}

impl PairShape {
    /// Solves G(p1) + e^(-i w d) G(total - p1) = z for (p1, d), d >= duration of the first
    /// pulse; of all roots, the one whose pair ends first. `None`: no root.
    fn roots(
        &self,
        sh: &Shape<'_>,
        z: C,
        table: &[(C, C); SCAN + 1],
    ) -> Option<(f64, f64, f64, bool)> {
        let period = std::f64::consts::TAU / self.omega;
        let h = |g1: C, g2: C| (z - g1).norm_sqr() - g2.norm_sqr();
        let mut best: Option<(f64, f64, f64, bool)> = None;
        let step = self.total / SCAN as f64;
        let mut prev = h(table[0].0, table[0].1);
        for (i, &(g1, g2)) in table.iter().enumerate().skip(1) {
            let cur = h(g1, g2);
            if prev == 0.0 || prev.signum() != cur.signum() {
                // Illinois (regula falsi that halves the stale end) in [p_{i-1}, p_i].
                let (mut a, mut b) = ((i - 1) as f64 * step, i as f64 * step);
                let (mut fa, mut fb) = (prev, cur);
                let mut side = 0;
                for _ in 0..40 {
                    if fa == fb || (b - a).abs() <= 1e-12 * self.total {
                        break;
                    }
                    let m = (a * fb - b * fa) / (fb - fa);
                    let fm = h(sh.g(m), sh.g(self.total - m));
                    if fm == 0.0 {
                        a = m;
                        b = m;
                        break;
                    }
                    if (fm < 0.0) == (fb < 0.0) {
                        b = m;
                        fb = fm;
                        if side == -1 {
                            fa *= 0.5;
                        }
                        side = -1;
                    } else {
                        a = m;
                        fa = fm;
                        if side == 1 {
                            fb *= 0.5;
                        }
                        side = 1;
                    }
                }
                let p1 = if fa.abs() < fb.abs() { a } else { b };
                let g2 = sh.g(self.total - p1);
                let dmin = sh.pulse(p1).duration();
                let d = if g2.norm() < 1e-12 * z.norm().max(1e-300) {
                    dmin
                } else {
                    let ratio = (z - sh.g(p1)) / g2;
                    let d0 = (-ratio.arg() / self.omega).rem_euclid(period);
                    d0 + ((dmin - d0) / period).ceil().max(0.0) * period
                };
                let end = d + sh.pulse(self.total - p1).duration();
                // An (almost) empty second pulse leaves d undetermined, an empty first one
                // makes a free start redundant with d: such roots only when nothing else.
                let edge = 0.02 * self.total;
                let degenerate = p1 > self.total - edge || (!self.empty_first_ok && p1 < edge);
                let better = match best {
                    None => true,
                    Some((_, _, e, deg)) => (deg && !degenerate) || (deg == degenerate && end < e),
                };
                if better {
                    best = Some((p1, d, end, degenerate));
                }
            }
            prev = cur;
        }
        best
    }

    fn table(&self, sh: &Shape<'_>) -> [(C, C); SCAN + 1] {
        let step = self.total / SCAN as f64;
        let mut t = [(C::new(0.0, 0.0), C::new(0.0, 0.0)); SCAN + 1];
        for (i, e) in t.iter_mut().enumerate() {
            e.0 = sh.g(i as f64 * step);
        }
        for i in 0..=SCAN {
            t[i].1 = t[SCAN - i].0;
        }
        t
    }

    /// Whether |z - G(p)|^2 - |G(total - p)|^2 has one sign with margin at every table
    /// point for every z of norm `r` (each delay only rotates z): then no delay has a root.
    /// By the triangle inequality, |z - g1| >= r - |g1| and <= r + |g1|; the margins
    /// (relative 1e-9 plus 1e-12 r) are far above the rounding of the scan's own values.
    fn no_root(r: f64, table: &[(C, C); SCAN + 1]) -> bool {
        let tiny = 1e-12 * r;
        let above = table
            .iter()
            .all(|(g1, g2)| r - g1.norm() > g2.norm() * (1.0 + 1e-9) + tiny);
        let below = table
            .iter()
            .all(|(g1, g2)| r + g1.norm() < g2.norm() * (1.0 - 1e-9) - tiny);
        r.is_finite() && (above || below)
    }

    /// The pair that makes the transforms sum to `y` (origin `t0`), starting at `start`,
    /// or (`allow_delay`) as soon after it as a pair can: the start is delayed in steps of
    /// T/32 up to one period.
    pub fn solve(&self, y: C, t0: f64, start: f64, allow_delay: bool) -> Option<Pair> {
        if !(self.total > 0.0 && self.omega > 0.0 && y.re.is_finite() && y.im.is_finite()) {
            return None;
        }
        let sh = Shape::new(self);
        let table = self.table(&sh);
        if Self::no_root(y.norm(), &table) {
            return None;
        }
        let period = std::f64::consts::TAU / self.omega;
        let steps = if allow_delay { 32 } else { 0 };
        for j in 0..=steps {
            let s = start + period * j as f64 / 32.0;
            let z = y * C::from_polar(1.0, self.omega * (s - t0));
            if let Some((p1, d, end, degenerate)) = self.roots(&sh, z, &table) {
                if degenerate && j < steps {
                    continue;
                }
                return Some(Pair {
                    start: s,
                    p1,
                    d,
                    end: s + end,
                    degenerate,
                });
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_of_a_pulse_matches_numerical_integration() {
        let p = Pulse::jerk_limited(1.3, -1.0, 0.45, 4.0, 2.0);
        let (omega, t0) = (0.7, 0.4);
        let n = 200_000;
        let dt = (p.end() - p.start) / n as f64;
        let mut num = C::new(0.0, 0.0);
        for k in 0..n {
            let t = p.start + (k as f64 + 0.5) * dt;
            num += C::from_polar(p.value(t) * dt, -omega * (t - t0));
        }
        let exact = pulse_transform(&p, omega, t0);
        assert!((num - exact).norm() < 1e-8, "{num} vs {exact}");
    }

    #[test]
    fn fast_transform_matches_the_general_one() {
        let shape = PairShape {
            sign: -1.0,
            level: 0.45,
            jerk: 4.0,
            total: 5.0,
            omega: 0.6,
            empty_first_ok: true,
        };
        let sh = Shape::new(&shape);
        for w in [0.05, 0.1, 0.2, 1.0, 3.3] {
            let general = pulse_transform(&sh.pulse(w), 0.6, 0.0);
            assert!((sh.g(w) - general).norm() < 1e-12, "{w}");
        }
    }

    #[test]
    fn symmetric_pair_for_no_sway_to_cancel() {
        let shape = PairShape {
            sign: 1.0,
            level: 0.45,
            jerk: 4.0,
            total: 5.0,
            omega: 0.6,
            empty_first_ok: true,
        };
        let pair = shape.solve(C::new(0.0, 0.0), 0.0, 0.0, false).unwrap();
        let half = std::f64::consts::PI / 0.6;
        assert!((pair.p1 - 2.5).abs() < 1e-6, "{pair:?}");
        assert!((pair.d - half).abs() < 1e-6, "{pair:?}");
    }

    #[test]
    fn the_quick_rejection_only_rejects_residues_no_delay_solves() {
        let shape = PairShape {
            sign: -1.0,
            level: 0.45,
            jerk: 4.0,
            total: 3.0,
            omega: 0.6,
            empty_first_ok: false,
        };
        let sh = Shape::new(&shape);
        let table = shape.table(&sh);
        let (mut rejected, mut kept) = (0, 0);
        for i in 0..60 {
            let r = 0.05 * 1.1f64.powi(i);
            for k in 0..16 {
                let y = C::from_polar(r, k as f64 * 0.4);
                if PairShape::no_root(r, &table) {
                    rejected += 1;
                    for j in 0..=32 {
                        let z = y * C::from_polar(1.0, 0.6 * 10.472 * j as f64 / 32.0);
                        assert!(shape.roots(&sh, z, &table).is_none(), "r {r} k {k} j {j}");
                    }
                } else {
                    kept += 1;
                }
            }
        }
        // Both sides occur: large residues are rejected, small ones solved.
        assert!(rejected > 100 && kept > 100, "{rejected} {kept}");
        assert!(shape.solve(C::new(0.05, 0.0), 0.0, 0.0, true).is_some());
    }
}
