//! The authority envelope: how far the daemon may take the trolley from where the operator's
//! own motion (joystick mode) or the plan (positioning mode) would have it.
//!
//! What the daemon adds to the operator has two parts (docs/safety.md, "The envelope"):
//! - **the shaper's**, bounded by construction: the reference path is the operator's own
//!   speed through the shaper and the nominal drive lag, so it lags the operator's path by
//!   at most `(shaper length + drive lag) x max_speed` and reaches exactly the operator's
//!   speeds and end point. Nothing measured enters it; it needs no check.
//! - **the feedback's**, which acts on measurements and is what a lying or broken input can
//!   drive: the trolley's distance `x - x_ref` and speed difference `v - v_ref` from the
//!   reference path. Every feedback term saturates (`controller.authority.position_error`,
//!   `speed_error`, the sway errors at `controller.observer.max_sensor_angle`), and this
//!   module bounds the result: a cycle whose deviation, now or one drive lag ahead with
//!   this cycle's feedback, lies outside the envelope is not written (FAULT
//!   `authority_exceeded`, bypass).
//!
//! Pure: no clock, no I/O.

use serde::Serialize;

use crate::control::feedforward::drive_model::LaggedTrolley;

/// The trolley's deviation from the reference path.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Deviation {
    /// `x - x_ref` [m].
    pub position: f64,
    /// `v - v_ref` [m/s].
    pub speed: f64,
}

impl Deviation {
    /// The deviation of the measured trolley (`x`, `v`) from the hull of the reference
    /// path and the operator's own path (`operator`: position, speed): 0 between them,
    /// the signed distance to the nearer one outside. Between the two is where the
    /// operator's motion and its shaped version put the trolley, the shaper's share that
    /// needs no check; in positioning mode and at rest the two coincide.
    pub fn from_paths(x: f64, v: f64, reference: &LaggedTrolley, operator: (f64, f64)) -> Self {
        Self {
            position: outside(x, reference.x, operator.0),
            speed: outside(v, reference.v, operator.1),
        }
    }

    /// Where the deviation goes within `horizon` [s] when the feedback adds `feedback`
    /// [m/s^2] to the reference's acceleration (the drive follows within its lag).
    pub fn ahead(&self, feedback: f64, horizon: f64) -> Self {
        Self {
            position: self.position + self.speed * horizon + 0.5 * feedback * horizon * horizon,
            speed: self.speed + feedback * horizon,
        }
    }
}

/// The signed distance of `x` from the interval between `a` and `b` (0 inside; NaN if any
/// is NaN).
fn outside(x: f64, a: f64, b: f64) -> f64 {
    let (lo, hi) = (a.min(b), a.max(b));
    if a.is_nan() || b.is_nan() || x.is_nan() {
        f64::NAN
    } else if x > hi {
        x - hi
    } else if x < lo {
        x - lo
    } else {
        0.0
    }
}

/// The bound on the feedback's deviation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Largest `|x - x_ref|` [m].
    pub position: f64,
    /// Largest `|v - v_ref|` [m/s].
    pub speed: f64,
}

impl Envelope {
    /// Whether `d` is inside (a NaN deviation is not).
    pub fn contains(&self, d: &Deviation) -> bool {
        d.position.abs() <= self.position && d.speed.abs() <= self.speed
    }

    /// Whether the cycle may be written: the deviation now and `horizon` ahead with the
    /// feedback `feedback` both inside. A deviation already outside but shrinking under
    /// the feedback is still refused: the envelope is where the daemon's authority ends,
    /// not a target it steers back to.
    pub fn admits(&self, now: &Deviation, feedback: f64, horizon: f64) -> bool {
        self.contains(now) && self.contains(&now.ahead(feedback, horizon))
    }
}

/// Share of `envelope.speed` the entry allowance may shrink to above the deviation (the
/// speed deviation's noise and the feedback's overshoot while it closes a gap).
pub const SPEED_SLACK: f64 = 0.25;

/// The envelope over a stretch of ACTIVE cycles. Entering ACTIVE mid-move (after a fault, a
/// SHADOW or OFF hand-over) the trolley moves at the operator's own speed, the reference at
/// the shaped one: the speed gap then is the shaper's, up to half a speed change, and the
/// feedback closes it. The allowance starts at that gap (plus [`SPEED_SLACK`]) and only
/// shrinks, down to `envelope.speed`: the feedback may close the entry gap, never widen it
/// or open another. The position gap at entry is at most `rejoin_distance`, inside the
/// envelope by `controller.authority`'s validation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AuthorityMonitor {
    envelope: Envelope,
    /// The speed allowance [m/s] of this stretch of ACTIVE; `None`: not engaged.
    speed: Option<f64>,
}

impl AuthorityMonitor {
    pub fn new(envelope: Envelope) -> Self {
        Self {
            envelope,
            speed: None,
        }
    }

    /// The command does not reach the drive this cycle: the next engaged cycle is an entry.
    pub fn disengage(&mut self) {
        self.speed = None;
    }

    /// The speed allowance in force [m/s] (the envelope's when not engaged).
    pub fn speed_allowance(&self) -> f64 {
        self.speed.unwrap_or(self.envelope.speed)
    }

    /// One engaged cycle: whether its command may be written (see [`Envelope::admits`]).
    pub fn admits(&mut self, now: &Deviation, feedback: f64, horizon: f64) -> bool {
        let e = self.envelope;
        let slack = SPEED_SLACK * e.speed;
        let close = now.speed.abs() + slack;
        let allowance = match self.speed {
            None => close.max(e.speed),
            Some(a) => a.min(close).max(e.speed),
        };
        // NaN stays NaN and is refused below
        self.speed = Some(if allowance.is_nan() {
            e.speed
        } else {
            allowance
        });
        Envelope {
            position: e.position,
            speed: allowance,
        }
        .admits(now, feedback, horizon)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const E: Envelope = Envelope {
        position: 1.0,
        speed: 0.4,
    };

    #[test]
    fn inside_outside_and_nan() {
        let r = LaggedTrolley {
            x: 10.0,
            v: 1.0,
            a: 0.0,
        };
        assert!(E.contains(&Deviation::from_paths(10.9, 1.3, &r, (r.x, r.v))));
        assert!(!E.contains(&Deviation::from_paths(11.1, 1.0, &r, (r.x, r.v))));
        assert!(!E.contains(&Deviation::from_paths(10.0, 0.5, &r, (r.x, r.v))));
        assert!(!E.contains(&Deviation::from_paths(f64::NAN, 1.0, &r, (r.x, r.v))));
        assert!(!E.contains(&Deviation::from_paths(10.0, f64::INFINITY, &r, (r.x, r.v))));
    }

    #[test]
    fn between_the_shaped_and_the_operators_path_is_inside() {
        let r = LaggedTrolley {
            x: 10.0,
            v: 1.0,
            a: 0.0,
        };
        // operator ahead at 13 m, 2 m/s: a trolley anywhere between is at 0
        let d = Deviation::from_paths(12.0, 1.5, &r, (13.0, 2.0));
        assert_eq!((d.position, d.speed), (0.0, 0.0));
        let d = Deviation::from_paths(14.0, 0.5, &r, (13.0, 2.0));
        assert_eq!((d.position, d.speed), (1.0, -0.5));
        let d = Deviation::from_paths(9.0, 1.0, &r, (10.0, 1.0));
        assert_eq!(d.position, -1.0);
        assert!(Deviation::from_paths(9.0, 1.0, &r, (f64::NAN, 1.0))
            .position
            .is_nan());
    }

    #[test]
    fn a_command_that_would_leave_is_refused_before_it_is_written() {
        let d = Deviation {
            position: 0.9,
            speed: 0.3,
        };
        // 0.9 + 0.3 * 0.1 + 0.5 * 1.0 * 0.01 = 0.935: in; speed 0.4 at the edge: in
        assert!(E.admits(&d, 1.0, 0.1));
        // feedback 2 m/s^2 for 0.1 s: speed 0.5 > 0.4
        assert!(!E.admits(&d, 2.0, 0.1));
        // braking back inside is fine
        assert!(E.admits(&d, -3.0, 0.1));
        assert!(!E.admits(&d, f64::NAN, 0.1));
    }

    #[test]
    fn an_entry_gap_may_close_but_never_widen() {
        let mut m = AuthorityMonitor::new(E);
        let d = |speed: f64| Deviation {
            position: 0.5,
            speed,
        };
        // a hand-over with a 1.2 m/s gap: admitted, allowance 1.3
        assert!(m.admits(&d(1.2), 0.0, 0.06));
        assert!((m.speed_allowance() - 1.3).abs() < 1e-12);
        // closing
        assert!(m.admits(&d(0.8), 0.0, 0.06));
        assert!((m.speed_allowance() - 0.9).abs() < 1e-12);
        // widening again beyond the slack: refused
        assert!(!m.admits(&d(1.0), 0.0, 0.06));
        // a new entry starts from its own gap
        m.disengage();
        assert!(m.admits(&d(1.0), 0.0, 0.06));
        // in steady state the envelope itself
        for _ in 0..10 {
            assert!(m.admits(&d(0.05), 0.0, 0.06));
        }
        assert_eq!(m.speed_allowance(), E.speed);
        assert!(!m.admits(&d(0.41), 0.0, 0.06));
        assert!(!m.admits(&d(f64::NAN), 0.0, 0.06));
        assert_eq!(m.speed_allowance(), E.speed);
    }
}
