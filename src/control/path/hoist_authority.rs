//! The hoist's authority envelope: how far the rope may be from the running plan's.
//!
//! The plan's clearance over the stacks assumes the plan's rope length `lo_plan(t)`. The
//! executor corrects the length error (`execute::LENGTH_TIME_CONSTANT`), but nothing in it
//! bounds that error: a hoist drive that is slow, stuck or running away, or a rope-length
//! reading that stops following the rope, leaves the load where the plan never sent it. The
//! trolley has its envelope (`control::feedback::authority`); this is the hoist's:
//!
//! - the **length deviation** `lo - lo_plan` [m], the measured rope against the plan's at
//!   the hoist's own clock (the clock the executor commands from, held while the landing
//!   waits for the trolley);
//! - the **speed deviation**: the rate of the length deviation [m/s], low-passed over
//!   [`SPEED_FILTER`] (a rope encoder's resolution, 1 mm in a 10 ms cycle, reads as 0.1 m/s
//!   on one cycle).
//!
//! A cycle whose deviation, now or one [`SPEED_FILTER`] plus a cycle ahead at its speed
//! deviation, lies outside `path.hoist_envelope_length` / `path.hoist_envelope_speed` is not
//! written: the daemon reports FAULT `authority_exceeded` and clears status bit 14, so the
//! PLC's own hoist control has the hoist from that write on.
//!
//! Pure: the caller passes the time; no clock, no I/O.

/// Time constant of the speed deviation's low-pass [s].
pub const SPEED_FILTER: f64 = 0.1;

/// The rope's deviation from the plan.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HoistDeviation {
    /// `lo - lo_plan` [m] (+ = the load lower than planned).
    pub length: f64,
    /// The rate of `length` [m/s], low-passed.
    pub speed: f64,
}

impl HoistDeviation {
    /// Where the length deviation goes within `horizon` [s] at this speed deviation.
    pub fn ahead(&self, horizon: f64) -> f64 {
        self.length + self.speed * horizon
    }
}

/// The bound on the rope's deviation from its plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoistEnvelope {
    /// Largest `|lo - lo_plan|` [m].
    pub length: f64,
    /// Largest speed deviation [m/s].
    pub speed: f64,
}

impl HoistEnvelope {
    /// Whether `d` is inside, now and `horizon` [s] ahead (a NaN deviation is not).
    pub fn admits(&self, d: &HoistDeviation, horizon: f64) -> bool {
        d.length.abs() <= self.length
            && d.speed.abs() <= self.speed
            && d.ahead(horizon).abs() <= self.length
    }
}

/// The envelope over one running path move: the deviation's history between cycles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoistAuthority {
    envelope: HoistEnvelope,
    /// (time [s], length deviation [m]) of the last measured cycle.
    last: Option<(f64, f64)>,
    speed: f64,
    /// The largest deviations seen (what the defaults are sized on).
    largest: HoistDeviation,
}

impl HoistAuthority {
    pub fn new(envelope: HoistEnvelope) -> Self {
        Self {
            envelope,
            last: None,
            speed: 0.0,
            largest: HoistDeviation::default(),
        }
    }

    /// One measured cycle at `t` [s]: the rope `lo` against the plan's `lo_plan` [m].
    /// `Err` with the deviation when the command must not be written.
    pub fn check(
        &mut self,
        t: f64,
        lo: f64,
        lo_plan: f64,
    ) -> Result<HoistDeviation, HoistDeviation> {
        let length = lo - lo_plan;
        match self.last {
            Some((t_last, e_last)) if t > t_last => {
                let dt = t - t_last;
                let rate = (length - e_last) / dt;
                self.speed += (rate - self.speed) * dt / (SPEED_FILTER + dt);
            }
            // The first cycle, or time that did not advance: no rate yet.
            _ => {}
        }
        self.last = Some((t, length));
        let d = HoistDeviation {
            length,
            speed: self.speed,
        };
        // NaN stays in `d` (and fails below); the record keeps finite values only.
        self.largest.length = self.largest.length.max(length.abs());
        self.largest.speed = self.largest.speed.max(self.speed.abs());
        if self.envelope.admits(&d, SPEED_FILTER) {
            Ok(d)
        } else {
            Err(d)
        }
    }

    /// The largest `|length|` and `|speed|` deviations seen so far.
    pub fn largest(&self) -> HoistDeviation {
        self.largest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const E: HoistEnvelope = HoistEnvelope {
        length: 0.3,
        speed: 0.3,
    };

    #[test]
    fn a_rope_that_follows_its_plan_is_inside() {
        let mut a = HoistAuthority::new(E);
        // The rope 50 mm behind a 3 m/s plan, steadily.
        for k in 0..500 {
            let t = f64::from(k) * 0.01;
            let plan = 20.0 - 3.0 * t;
            assert!(a.check(t, plan + 0.05, plan).is_ok(), "{t}");
        }
        assert!(a.largest().speed < 1e-9);
    }

    #[test]
    fn a_stuck_hoist_is_refused_on_its_speed_before_its_length() {
        let mut a = HoistAuthority::new(E);
        // The plan raises at 1 m/s^2 from rest; the rope does not move.
        let mut refused = None;
        for k in 0..200 {
            let t = f64::from(k) * 0.01;
            let plan = 30.0 - 0.5 * t * t;
            if let Err(d) = a.check(t, 30.0, plan) {
                refused = Some((t, d));
                break;
            }
        }
        let (t, d) = refused.expect("never refused");
        // The length alone would wait for 0.77 s (0.3 m at 1 m/s^2).
        assert!(t <= 0.5, "{t} {d:?}");
        assert!(d.length <= 0.3, "{d:?}");
    }

    #[test]
    fn nan_is_refused() {
        let mut a = HoistAuthority::new(E);
        assert!(a.check(0.0, 20.0, 20.0).is_ok());
        assert!(a.check(0.01, f64::NAN, 20.0).is_err());
        let mut a = HoistAuthority::new(E);
        assert!(a.check(0.0, 20.0, f64::NAN).is_err());
    }

    #[test]
    fn one_encoder_count_is_no_speed() {
        let mut a = HoistAuthority::new(E);
        // A still rope on a 1 mm encoder flickering between two counts.
        for k in 0..300 {
            let t = f64::from(k) * 0.01;
            let lo = 20.0 + 0.001 * f64::from(k % 2);
            assert!(a.check(t, lo, 20.0).is_ok());
        }
        assert!(a.largest().speed <= 0.06, "{:?}", a.largest());
    }
}
