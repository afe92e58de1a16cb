//! The nominal trolley drive: a first-order lag from the acceleration command to the
//! trolley's acceleration, a' = (u - a) / tau_d. The reference (what the feedforward should
//! do) and the planner run the commanded feedforward through it, so the sway they predict is
//! the sway the real (lagging) trolley excites.

/// Trolley position, velocity and acceleration behind the nominal drive lag.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaggedTrolley {
    /// Position [m].
    pub x: f64,
    /// Velocity [m/s].
    pub v: f64,
    /// Acceleration [m/s^2] (the drive's output).
    pub a: f64,
}

impl LaggedTrolley {
    /// At rest at `x`.
    pub fn at_rest(x: f64) -> Self {
        Self { x, v: 0.0, a: 0.0 }
    }

    /// Advances by `dt` [s] with the command `u` [m/s^2] held over the step and the lag
    /// time constant `lag` [s] (0: an ideal drive). Exact. Returns the step's mean
    /// acceleration (what drives the sway oscillator over the step).
    pub fn step(&mut self, u: f64, lag: f64, dt: f64) -> f64 {
        if lag <= 0.0 {
            let a0 = self.a;
            self.x += self.v * dt + 0.5 * u * dt * dt;
            self.v += u * dt;
            self.a = u;
            return if dt > 0.0 { u } else { a0 };
        }
        // a(t) = u + (a0 - u) e^(-t/lag)
        let d = self.a - u;
        let e = (-dt / lag).exp();
        let int1 = lag * (1.0 - e); // integral of e^(-t/lag) over [0, dt]
        let dv = u * dt + d * int1;
        // integral of v: v0 dt + u dt^2/2 + d lag (dt - int1)
        self.x += self.v * dt + 0.5 * u * dt * dt + d * lag * (dt - int1);
        self.v += dv;
        self.a = u + d * e;
        if dt > 0.0 {
            dv / dt
        } else {
            self.a
        }
    }

    /// [`LaggedTrolley::step`] with the decay factor e^(-dt/lag) supplied by the caller
    /// (`decay`), for loops that step many times with the same dt: the same arithmetic, so
    /// the same result as `step` bit for bit (for lag <= 0 `decay` is unused).
    #[inline]
    pub fn step_decayed(&mut self, u: f64, lag: f64, dt: f64, decay: f64) -> f64 {
        if lag <= 0.0 {
            return self.step(u, lag, dt);
        }
        let d = self.a - u;
        let e = decay;
        let int1 = lag * (1.0 - e);
        let dv = u * dt + d * int1;
        self.x += self.v * dt + 0.5 * u * dt * dt + d * lag * (dt - int1);
        self.v += dv;
        self.a = u + d * e;
        if dt > 0.0 {
            dv / dt
        } else {
            self.a
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_any_step_and_settles_on_the_command() {
        let mut one = LaggedTrolley::at_rest(2.0);
        let mut many = one;
        one.step(0.5, 0.1, 1.0);
        for _ in 0..1000 {
            many.step(0.5, 0.1, 1e-3);
        }
        assert!((one.x - many.x).abs() < 1e-12 && (one.v - many.v).abs() < 1e-12);
        assert!((one.a - 0.5).abs() < 1e-4);
        // v = u (t - lag (1 - e^(-t/lag))) from rest.
        let expect_v = 0.5 * (1.0 - 0.1 * (1.0 - (-10.0f64).exp()));
        assert!((one.v - expect_v).abs() < 1e-12, "{}", one.v);
    }

    #[test]
    fn step_decayed_is_step_bit_for_bit() {
        let mut a = LaggedTrolley {
            x: 1.0,
            v: 0.3,
            a: -0.2,
        };
        let mut b = a;
        let e = (-0.025f64 / 0.1).exp();
        for k in 0..100 {
            let u = 0.45 * (k as f64 * 0.1).cos();
            assert_eq!(a.step(u, 0.1, 0.025), b.step_decayed(u, 0.1, 0.025, e));
        }
        assert_eq!(a, b);
    }

    #[test]
    fn zero_lag_is_an_ideal_drive() {
        let mut t = LaggedTrolley::at_rest(0.0);
        let mean = t.step(0.4, 0.0, 2.0);
        assert_eq!(mean, 0.4);
        assert!((t.x - 0.8).abs() < 1e-12 && (t.v - 0.8).abs() < 1e-12);
    }
}
