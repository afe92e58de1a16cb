//! A delay line on a uniform time grid with linear interpolation, for the SSC delay
//! tau = c T and the shaper impulse times, both of which change every cycle.
//!
//! Samples arrive every `dt` (normally the cycle period, but not necessarily). They are
//! resampled onto a grid of spacing `h` (the configured cycle period) so that a read at any
//! delay is two index computations and one interpolation. Storage is allocated once in
//! [`DelayLine::new`]; pushing and reading never allocate.

/// K channels delayed together (e.g. phi, phi', phi'').
#[derive(Debug, Clone)]
pub struct DelayLine<const K: usize> {
    buf: Vec<[f64; K]>,
    /// Index of the newest grid sample.
    head: usize,
    /// Grid spacing [s].
    h: f64,
    /// Time from the newest grid sample to now [s], in [0, h).
    since: f64,
    /// The newest (current, off-grid) value.
    current: [f64; K],
}

impl<const K: usize> DelayLine<K> {
    /// A line holding at least `max_delay` [s] of history at spacing `h` [s], filled with
    /// `initial`. Both must be finite and positive (checked by the caller's settings).
    pub fn new(max_delay: f64, h: f64, initial: [f64; K]) -> Self {
        let n = (max_delay / h).ceil();
        // +3: the off-grid part and both interpolation neighbours of the oldest read.
        let cap = if n.is_finite() && n >= 0.0 {
            (n as usize).saturating_add(3)
        } else {
            3
        };
        Self {
            buf: vec![initial; cap],
            head: 0,
            h,
            since: 0.0,
            current: initial,
        }
    }

    /// The longest delay that can be read exactly [s].
    pub fn max_delay(&self) -> f64 {
        (self.buf.len().saturating_sub(2)) as f64 * self.h
    }

    /// Refills the whole history with `value`.
    pub fn fill(&mut self, value: [f64; K]) {
        self.buf.iter_mut().for_each(|s| *s = value);
        self.current = value;
        self.since = 0.0;
    }

    fn lerp(a: &[f64; K], b: &[f64; K], t: f64) -> [f64; K] {
        let mut out = [0.0; K];
        for (o, (x, y)) in out.iter_mut().zip(a.iter().zip(b.iter())) {
            *o = x + (y - x) * t;
        }
        out
    }

    /// Appends `value` observed `dt` [s] after the previous one. Non-finite or negative
    /// `dt` is treated as 0 (the value replaces the current one).
    pub fn push(&mut self, value: [f64; K], dt: f64) {
        let cap = self.buf.len();
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        let s = self.since + dt;
        let n_new = (s / self.h).floor();
        if n_new >= 1.0 && dt > 0.0 {
            let n = if n_new < cap as f64 {
                n_new as usize
            } else {
                cap
            };
            let first = if n_new > cap as f64 {
                n_new - cap as f64
            } else {
                0.0
            };
            let prev = self.current;
            for k in 1..=n {
                // Age (time before now) of the k-th new grid point.
                let age = s - (first + k as f64) * self.h;
                let w = (age / dt).clamp(0.0, 1.0);
                self.head = (self.head + 1) % cap;
                if let Some(slot) = self.buf.get_mut(self.head) {
                    *slot = Self::lerp(&value, &prev, w);
                }
            }
            self.since = (s - n_new * self.h).clamp(0.0, self.h);
        } else {
            self.since = s.min(self.h);
        }
        self.current = value;
    }

    /// The value `delay` [s] ago, linearly interpolated. Delays beyond the history return the
    /// oldest sample; negative or non-finite delays return the current value.
    pub fn read(&self, delay: f64) -> [f64; K] {
        if !(delay.is_finite() && delay > 0.0) {
            return self.current;
        }
        let cap = self.buf.len();
        let newest = self.buf.get(self.head).copied().unwrap_or(self.current);
        if delay <= self.since {
            let t = if self.since > 0.0 {
                delay / self.since
            } else {
                0.0
            };
            return Self::lerp(&self.current, &newest, t);
        }
        let j = (delay - self.since) / self.h;
        let max_j = (cap - 2) as f64;
        let j = j.min(max_j);
        let i = j.floor();
        let frac = j - i;
        let i = i as usize;
        let a = self
            .buf
            .get((self.head + cap - i) % cap)
            .copied()
            .unwrap_or(newest);
        let b = self
            .buf
            .get((self.head + cap - i - 1) % cap)
            .copied()
            .unwrap_or(a);
        Self::lerp(&a, &b, frac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_a_ramp_exactly_at_any_delay() {
        let h = 0.01;
        let mut d = DelayLine::<1>::new(3.0, h, [0.0]);
        let mut t = 0.0;
        for _ in 0..500 {
            t += h;
            d.push([t], h);
        }
        for delay in [0.0, 0.004, 0.01, 0.0137, 1.0, 2.5, 2.999] {
            let v = d.read(delay)[0];
            assert!(
                (v - (t - delay)).abs() < 1e-9,
                "delay {delay}: {v} vs {}",
                t - delay
            );
        }
        // Beyond the history: the oldest sample, not garbage.
        let oldest = d.read(100.0)[0];
        assert!(oldest > t - 3.1 && oldest < t - 2.9, "{oldest}");
    }

    #[test]
    fn irregular_steps_are_resampled() {
        let mut d = DelayLine::<2>::new(2.0, 0.01, [0.0, 0.0]);
        let mut t = 0.0;
        let steps = [0.003, 0.017, 0.01, 0.025, 0.001, 0.0099];
        for i in 0..600 {
            let dt = steps[i % steps.len()];
            t += dt;
            d.push([t, 2.0 * t], dt);
        }
        for delay in [0.002, 0.05, 0.333, 1.5] {
            let v = d.read(delay);
            assert!((v[0] - (t - delay)).abs() < 1e-9, "{delay}: {v:?}");
            assert!((v[1] - 2.0 * (t - delay)).abs() < 1e-9);
        }
    }

    #[test]
    fn huge_step_does_not_loop_forever_or_panic() {
        let mut d = DelayLine::<1>::new(1.0, 0.01, [0.0]);
        d.push([1.0], 1e12);
        d.push([2.0], f64::NAN);
        d.push([3.0], f64::INFINITY);
        assert_eq!(d.read(0.0)[0], 3.0);
        assert!(d.read(0.5)[0].is_finite());
        assert!(d.max_delay() >= 1.0);
    }
}
