//! Newton's method with a forward-difference Jacobian, bounded, and Broyden's method from
//! a given Jacobian: the planner's solvers for the pulse timings.

/// Finite-difference step of the Jacobian [s].
pub(crate) const FD_STEP: f64 = 0.01;
/// Most Newton updates per solve.
pub(crate) const MAX_ITERATIONS: u32 = 8;

/// Result of one solve.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Outcome<const N: usize> {
    pub x: [f64; N],
    pub residual: [f64; N],
    pub iterations: u32,
    pub converged: bool,
}

/// The problem: `eval(x, key)` returns the residual; `key(x)` fixes per iteration what
/// the evaluations of that iteration share (the evaluation time), so the Jacobian is
/// consistent; `project` moves x into the feasible set; `upper[i]` is the bound a forward
/// difference must not cross (a backward difference is taken there); `max_step[i]` limits
/// one update (the whole step is scaled, keeping its direction); `max_iterations` bounds
/// the updates ([`MAX_ITERATIONS`] for a pulse pair).
pub(crate) struct Problem<'a, const N: usize, K> {
    pub eval: &'a mut dyn FnMut(&[f64; N], K) -> [f64; N],
    pub key: &'a dyn Fn(&[f64; N]) -> K,
    pub project: &'a dyn Fn(&mut [f64; N]),
    pub converged: &'a dyn Fn(&[f64; N]) -> bool,
    pub upper: [f64; N],
    pub max_step: [f64; N],
    pub max_iterations: u32,
}

pub(crate) fn solve<const N: usize, K: Copy>(
    problem: &mut Problem<'_, N, K>,
    start: [f64; N],
) -> Outcome<N> {
    let mut x = start;
    (problem.project)(&mut x);
    let mut iterations = 0;
    loop {
        let key = (problem.key)(&x);
        let r = (problem.eval)(&x, key);
        if let Some(done) = finished(problem, x, r, iterations) {
            return done;
        }
        iterations += 1;
        let jac = jacobian(problem, &x, &r, key);
        let Some(step) = bounded_step(jac, r, &problem.max_step) else {
            return Outcome {
                x,
                residual: r,
                iterations,
                converged: false,
            };
        };
        for i in 0..N {
            x[i] -= step[i];
        }
        (problem.project)(&mut x);
    }
}

/// Broyden's method from `start`, with `jac` the Jacobian of a cheaper model of the same
/// residual there: one evaluation per update instead of N + 1, each update correcting
/// the Jacobian along the step taken (the "good" rank-one update). The key is the start's
/// for the whole solve (the updates are small: the model is close).
pub(crate) fn broyden<const N: usize, K: Copy>(
    problem: &mut Problem<'_, N, K>,
    start: [f64; N],
    mut jac: [[f64; N]; N],
) -> Outcome<N> {
    let mut x = start;
    (problem.project)(&mut x);
    let key = (problem.key)(&x);
    let mut r = (problem.eval)(&x, key);
    let mut iterations = 0;
    loop {
        if let Some(done) = finished(problem, x, r, iterations) {
            return done;
        }
        iterations += 1;
        let Some(step) = bounded_step(jac, r, &problem.max_step) else {
            return Outcome {
                x,
                residual: r,
                iterations,
                converged: false,
            };
        };
        let mut next = x;
        for i in 0..N {
            next[i] -= step[i];
        }
        (problem.project)(&mut next);
        let r_next = (problem.eval)(&next, key);
        let mut dx = [0.0; N];
        for i in 0..N {
            dx[i] = next[i] - x[i];
        }
        let dx2: f64 = dx.iter().map(|v| v * v).sum();
        if dx2 > 0.0 && r_next.iter().all(|v| v.is_finite()) {
            for j in 0..N {
                let predicted: f64 = (0..N).map(|i| jac[j][i] * dx[i]).sum();
                let miss = (r_next[j] - r[j]) - predicted;
                for i in 0..N {
                    jac[j][i] += miss * dx[i] / dx2;
                }
            }
        }
        x = next;
        r = r_next;
    }
}

/// The outcome when the solve ends at `x` (converged, not finite, or out of updates).
fn finished<const N: usize, K: Copy>(
    problem: &Problem<'_, N, K>,
    x: [f64; N],
    r: [f64; N],
    iterations: u32,
) -> Option<Outcome<N>> {
    let finite = r.iter().all(|v| v.is_finite());
    let converged = finite && (problem.converged)(&r);
    (converged || !finite || iterations >= problem.max_iterations).then_some(Outcome {
        x,
        residual: r,
        iterations,
        converged,
    })
}

/// Forward-difference Jacobian at `x` (residual `r`), backward where a forward step would
/// cross `upper`.
pub(crate) fn jacobian<const N: usize, K: Copy>(
    problem: &mut Problem<'_, N, K>,
    x: &[f64; N],
    r: &[f64; N],
    key: K,
) -> [[f64; N]; N] {
    let mut jac = [[0.0; N]; N];
    for i in 0..N {
        let h = if x[i] + FD_STEP > problem.upper[i] {
            -FD_STEP
        } else {
            FD_STEP
        };
        let mut xp = *x;
        xp[i] += h;
        let rp = (problem.eval)(&xp, key);
        for j in 0..N {
            jac[j][i] = (rp[j] - r[j]) / h;
        }
    }
    jac
}

/// The Newton step J s = r, scaled (direction kept) so no component exceeds its
/// `max_step`; `None` when J is singular or the step not finite.
fn bounded_step<const N: usize>(
    jac: [[f64; N]; N],
    r: [f64; N],
    max_step: &[f64; N],
) -> Option<[f64; N]> {
    let mut step = gauss(jac, r)?;
    let mut scale: f64 = 1.0;
    for (s, max) in step.iter().zip(max_step) {
        if s.abs() > *max {
            scale = scale.min(max / s.abs());
        }
    }
    if !scale.is_finite() || step.iter().any(|v| !v.is_finite()) {
        return None;
    }
    for s in &mut step {
        *s *= scale;
    }
    Some(step)
}

/// Solves J s = r by Gaussian elimination with partial pivoting; `None` when J is
/// (numerically) singular.
fn gauss<const N: usize>(mut j: [[f64; N]; N], mut r: [f64; N]) -> Option<[f64; N]> {
    let scale = j
        .iter()
        .flat_map(|row| row.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    for c in 0..N {
        let mut piv = c;
        for row in c + 1..N {
            if j[row][c].abs() > j[piv][c].abs() {
                piv = row;
            }
        }
        if j[piv][c].abs() <= 1e-14 * scale {
            return None;
        }
        j.swap(c, piv);
        r.swap(c, piv);
        let pivot_row = j[c];
        for row in c + 1..N {
            let f = j[row][c] / pivot_row[c];
            for (x, p) in j[row].iter_mut().zip(pivot_row).skip(c) {
                *x -= f * p;
            }
            r[row] -= f * r[c];
        }
    }
    let mut x = [0.0; N];
    for c in (0..N).rev() {
        let mut acc = r[c];
        for k in c + 1..N {
            acc -= j[c][k] * x[k];
        }
        x[c] = acc / j[c][c];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x^2 + y^2 = 4, x y = 1 (a root near (1.93, 0.52)): with a Jacobian 30 % off at the
    /// start, Broyden still converges, in fewer evaluations than Newton's N + 1 per update.
    #[test]
    fn broyden_converges_from_a_rough_jacobian() {
        let evals = std::cell::Cell::new(0u32);
        let mut eval = |x: &[f64; 2], _: ()| {
            evals.set(evals.get() + 1);
            [x[0] * x[0] + x[1] * x[1] - 4.0, x[0] * x[1] - 1.0]
        };
        let converged = |r: &[f64; 2]| r[0].hypot(r[1]) < 1e-12;
        let mut problem = Problem {
            eval: &mut eval,
            key: &|_: &[f64; 2]| (),
            project: &|_: &mut [f64; 2]| {},
            converged: &converged,
            upper: [f64::INFINITY; 2],
            max_step: [1.0; 2],
            max_iterations: 20,
        };
        let x0 = [2.0, 0.6];
        let exact = [[2.0 * x0[0], 2.0 * x0[1]], [x0[1], x0[0]]];
        let rough = exact.map(|row| row.map(|v| 1.3 * v));
        let out = broyden(&mut problem, x0, rough);
        let broyden_evals = evals.replace(0);
        assert!(out.converged, "{out:?}");
        assert!((out.x[0] * out.x[1] - 1.0).abs() < 1e-12);
        assert!(out.iterations <= 10, "{out:?}");
        let newton = solve(&mut problem, x0);
        let newton_evals = evals.get();
        assert!(newton.converged);
        assert!((newton.x[0] - out.x[0]).abs() < 1e-9);
        // One evaluation per update against Newton's N + 1.
        assert_eq!(broyden_evals, 1 + out.iterations);
        assert_eq!(newton_evals, 1 + 3 * newton.iterations);
        assert!(
            broyden_evals < newton_evals,
            "{broyden_evals} vs {newton_evals}"
        );
    }
}
