//! The SSC delayed position-feedback law, realised as a trolley acceleration command.
//!
//! Law (the delayed position feedback; derivation in docs/control.md, "The SSC law as an
//! acceleration command"): x_ref(t) = x_op(t) + kc L_e phi(t - tau), tau = c T.
//!
//! A drive that takes an acceleration command cannot be handed a position. Differentiating
//! the law twice gives its acceleration form
//!
//! ```text
//! a_ref = a_op + kc L_e phi''(t - tau)
//! ```
//!
//! which on its own drifts: every modelling error, drive lag or limited cycle integrates
//! twice into a position error that nothing removes (metres over a move). So the command is
//! the acceleration form PLUS tracking of the position and velocity reference:
//!
//! ```text
//! a_cmd = a_ref + kv (v_ref - v) + kp (x_ref - x)
//! v_ref = v_op + kc L_e phi'(t - tau),   x_ref = x_op + kc L_e phi(t - tau)
//! ```
//!
//! With ideal tracking the trolley IS at x_ref (the law); with a real drive the error obeys
//! e'' + kv e' + kp e = (disturbance) and returns to zero, so once the sway is gone
//! (phi -> 0) the trolley stands at x_op: where the operator's own (shaped) motion puts it.
//!
//! phi'' is never obtained by differentiating a measurement: the observer's model gives
//! phi'' = -w^2 phi - b a_trolley, with a_trolley the filtered derivative of the measured
//! velocity. L_e and tau vary slowly (hoisting); their rates are left out of v_ref and a_ref
//! and the tracking terms absorb the difference.

/// The operator's own motion, integrated inside the controller from the (shaped) demand.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OperatorMotion {
    /// Position [m].
    pub position: f64,
    /// Velocity [m/s].
    pub velocity: f64,
}

impl OperatorMotion {
    /// Advances by `dt` with acceleration `a` held over the step (the same motion a drive
    /// following `a` performs), the speed kept within +-`max_speed` (a demand that would
    /// overspeed is what the drive cannot follow either).
    pub fn advance(&mut self, a: f64, dt: f64, max_speed: f64) {
        let v0 = self.velocity;
        let v1 = (v0 + a * dt).clamp(-max_speed, max_speed);
        self.position += 0.5 * (v0 + v1) * dt;
        self.velocity = v1;
    }

    /// Bleeds a residual speed below `rest_speed` to zero (time constant
    /// [`REST_BLEED_TIME`]) while there is no demand. The demand is sampled once per cycle,
    /// so each of its edges can leave up to a_max x cycle of speed that the operator never
    /// asked for; integrated for ever it would make the trolley creep after every move.
    pub fn bleed_residue(&mut self, demand: f64, dt: f64, rest_speed: f64) {
        if demand.abs() > REST_DEMAND_DEADBAND
            || self.velocity.abs() >= rest_speed
            || dt.is_nan()
            || dt <= 0.0
        {
            return;
        }
        let v0 = self.velocity;
        let v1 = v0 * (-dt / REST_BLEED_TIME).exp();
        self.position += 0.5 * (v0 + v1) * dt;
        self.velocity = v1;
    }
}

/// Below this trolley speed [m/s] a (re)start assumes the trolley has been at rest, and an
/// operator's speed or a reference path counts as at rest.
pub const AT_REST_SPEED: f64 = 0.01;

/// Time constant of [`OperatorMotion::bleed_residue`] [s].
pub const REST_BLEED_TIME: f64 = 0.5;

/// A demand this small [m/s^2] counts as "no demand" for the residue bleed (joystick
/// zero noise on an analogue channel).
pub const REST_DEMAND_DEADBAND: f64 = 1e-3;

/// The correction kc L_e phi(t - tau) and its first two derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Correction {
    /// [m]
    pub position: f64,
    /// [m/s]
    pub velocity: f64,
    /// [m/s^2]
    pub acceleration: f64,
    /// The position was clamped to +-max_correction.
    pub clamped: bool,
}

/// The correction for gain `kc`, effective length `le` and the delayed
/// [phi, phi', phi''], clamped to +-`max_correction` (its rate terms are dropped while
/// clamped: the clamp is a flat reference).
pub fn correction(kc: f64, le: f64, delayed: [f64; 3], max_correction: f64) -> Correction {
    let g = kc * le;
    let position = g * delayed[0];
    if position.abs() > max_correction {
        return Correction {
            position: max_correction.copysign(position),
            velocity: 0.0,
            acceleration: 0.0,
            clamped: true,
        };
    }
    Correction {
        position,
        velocity: g * delayed[1],
        acceleration: g * delayed[2],
        clamped: false,
    }
}

/// Position/velocity tracking gains kp = w_t^2, kv = 2 zeta_t w_t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracking {
    pub kp: f64,
    pub kv: f64,
}

impl Tracking {
    pub fn new(bandwidth: f64, damping: f64) -> Self {
        Self {
            kp: bandwidth * bandwidth,
            kv: 2.0 * damping * bandwidth,
        }
    }

    /// a_ref + kv (v_ref - v) + kp (x_ref - x).
    pub fn command(&self, x_ref: f64, v_ref: f64, a_ref: f64, x: f64, v: f64) -> f64 {
        a_ref + self.kv * (v_ref - v) + self.kp * (x_ref - x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn residual_operator_speed_is_bled_but_a_real_move_is_not() {
        // 0.01 m/s left by a sampled demand edge: gone within a few seconds, position bounded.
        let mut m = OperatorMotion {
            position: 40.0,
            velocity: 0.01,
        };
        for _ in 0..500 {
            m.bleed_residue(0.0, 0.01, 0.02);
        }
        assert!(m.velocity.abs() < 1e-6, "{}", m.velocity);
        assert!((m.position - 40.005).abs() < 1e-3, "{}", m.position);
        // A deliberate coast at 3 m/s with no demand, or any speed while accelerating, stays.
        let mut m = OperatorMotion {
            position: 0.0,
            velocity: 3.0,
        };
        m.bleed_residue(0.0, 0.01, 0.02);
        assert_eq!(m.velocity, 3.0);
        let mut m = OperatorMotion {
            position: 0.0,
            velocity: 0.01,
        };
        m.bleed_residue(0.5, 0.01, 0.02);
        assert_eq!(m.velocity, 0.01);
    }

    #[test]
    fn operator_motion_integrates_a_move_exactly() {
        // 0.5 m/s^2 for 6 s, cruise 3 m/s, brake: trapezoid area.
        let mut m = OperatorMotion::default();
        for k in 0..2000 {
            let t = k as f64 * 0.01;
            let a = if t < 6.0 {
                0.5
            } else if (14.0..20.0).contains(&t) {
                -0.5
            } else {
                0.0
            };
            m.advance(a, 0.01, 3.5);
        }
        assert!(
            (m.position - (9.0 + 24.0 + 9.0)).abs() < 1e-9,
            "{}",
            m.position
        );
        assert!(m.velocity.abs() < 1e-12);
        let mut m = OperatorMotion::default();
        for _ in 0..1000 {
            m.advance(1.0, 0.01, 3.5);
        }
        assert_eq!(m.velocity, 3.5);
    }

    #[test]
    fn correction_clamps_and_drops_rates() {
        let c = correction(0.5, 20.0, [0.01, 0.02, 0.03], 1.0);
        assert!((c.position - 0.1).abs() < 1e-12 && (c.velocity - 0.2).abs() < 1e-12);
        assert!((c.acceleration - 0.3).abs() < 1e-12 && !c.clamped);
        let c = correction(0.5, 20.0, [-0.3, 0.02, 0.03], 1.0);
        assert_eq!(
            (c.position, c.velocity, c.acceleration, c.clamped),
            (-1.0, 0.0, 0.0, true)
        );
    }

    #[test]
    fn tracking_removes_a_position_error_without_overshoot() {
        let t = Tracking::new(1.0, 1.0);
        let (mut x, mut v) = (1.0, 0.0);
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            let a = t.command(0.0, 0.0, 0.0, x, v);
            v += a * 0.01;
            x += v * 0.01;
            worst = worst.min(x);
        }
        assert!(x.abs() < 1e-3, "{x}");
        assert!(worst > -0.01, "overshoot {worst}");
    }
}
