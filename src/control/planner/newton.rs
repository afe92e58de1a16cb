//! Newton's method with a forward-difference Jacobian, bounded: the planner's solver for
//! the pulse timings.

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
        let finite = r.iter().all(|v| v.is_finite());
        if finite && (problem.converged)(&r) {
            return Outcome {
                x,
                residual: r,
                iterations,
                converged: true,
            };
        }
        if !finite || iterations >= problem.max_iterations {
            return Outcome {
                x,
                residual: r,
                iterations,
                converged: false,
            };
        }
        iterations += 1;
        let mut jac = [[0.0; N]; N];
        for i in 0..N {
            let h = if x[i] + FD_STEP > problem.upper[i] {
                -FD_STEP
            } else {
                FD_STEP
            };
            let mut xp = x;
            xp[i] += h;
            let rp = (problem.eval)(&xp, key);
            for j in 0..N {
                jac[j][i] = (rp[j] - r[j]) / h;
            }
        }
        let Some(step) = gauss(jac, r) else {
            return Outcome {
                x,
                residual: r,
                iterations,
                converged: false,
            };
        };
        let mut scale: f64 = 1.0;
        for (s, max) in step.iter().zip(problem.max_step) {
            if s.abs() > max {
                scale = scale.min(max / s.abs());
            }
        }
        if !scale.is_finite() || step.iter().any(|v| !v.is_finite()) {
            return Outcome {
                x,
                residual: r,
                iterations,
                converged: false,
            };
        }
        for i in 0..N {
            x[i] -= scale * step[i];
        }
        (problem.project)(&mut x);
    }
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
