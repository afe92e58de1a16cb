//! The residual a hoisting move's feedforward leaves, predicted and taken out: when the
//! operator's demand comes to rest after a speed change during which the rope moved, the
//! pending impulses, jerk limit, drive lag and sway model are run forward on a scratch copy
//! of the shaper along the rope-length forecast, and the sway they would leave is removed
//! from the reference. Methods of [`TwoDof`]; docs/tuning.md ("Joystick mode while hoisting").

use super::*;

/// Longest run [periods] of the residual prediction at the end of a speed change.
const RESIDUAL_HORIZON: f64 = 1.5;

/// Shortest step of the residual prediction [s] (a fast cycle predicts on this grid).
const RESIDUAL_STEP: f64 = 0.01;

/// The rope-length forecast of the residual prediction holds the mode this long [s].
const RESIDUAL_CELL: f64 = 0.1;

impl TwoDof {
    /// The residual the reference will carry after a speed change while hoisting, taken
    /// out when the operator's demand comes to rest (see below).
    pub(super) fn residual_step(&mut self, i: &LawInputs, mode: &SwayMode) {
        // While the rope moves the shaper's impulses do not cancel exactly (changes made
        // before the hoist was seen moving keep equal amplitudes; the forecast is linear):
        // when the operator's demand comes to rest, the residual the reference will carry
        // is taken out of it, so that the feedback removes it now (in the cruise) rather
        // than after the stop. At the operator's stop only without a sensor reading: with
        // one, the feedback then acts in the shaper's last third and made the trolley run
        // back at 5.5 cm/s raising 35 -> 15 m; without one, the estimate's phase drifts by
        // the model's frequency error the longer the feedback waits.
        let demand_at_rest = i.demand.abs() <= REST_DEMAND_DEADBAND;
        if i.hoist_rate.abs() > HOIST_MOVING {
            self.hoisted = true;
        } else if self.fade <= 0.0 {
            self.hoisted = false;
        }
        if demand_at_rest
            && !self.demand_was_at_rest
            && self.fade > 0.0
            && self.hoisted
            && (self.operator.velocity != 0.0 || i.measurement.is_none())
        {
            let r = self.predict_residual(i, mode);
            self.reference_sway.phi -= r.phi;
            self.reference_sway.rate -= r.rate;
        }
        self.demand_was_at_rest = demand_at_rest;
    }

    /// The free sway the reference is left with once the pending impulses are all out,
    /// as it is now: the reference (drive lag, jerk limit, sway) run forward on a copy of
    /// the shaper with the mode along the rope-length forecast (held over
    /// `RESIDUAL_CELL`), the free response to the start state run alongside; the residual
    /// is the start state whose free response ends where the run ends. At most
    /// `RESIDUAL_HORIZON` periods are run.
    pub(super) fn predict_residual(&mut self, i: &LawInputs, mode: &SwayMode) -> Oscillator {
        let dt = i.dt.max(RESIDUAL_STEP);
        if !(dt.is_finite() && dt > 0.0 && mode.is_valid()) {
            return Oscillator::REST;
        }
        let lo = i.rope_length;
        let rate = i.hoist_rate;
        let moving = rate.abs() > HOIST_MOVING;
        let length_at = |t: f64| match i.hoist {
            Some(h) if moving => h.length_after(lo, t),
            _ if moving => lo + rate * t.min(mode.period),
            _ => lo,
        };
        self.scratch.copy_from(&self.shaper);
        let forecast = SwayForecast::constant(mode);
        let mut reference = self.reference;
        let mut sway = self.reference_sway;
        let mut free = [
            Oscillator {
                phi: 1.0,
                rate: 0.0,
            },
            Oscillator {
                phi: 0.0,
                rate: mode.omega,
            },
        ];
        let mut feedforward = self.feedforward;
        let mut debt = self.speed_debt;
        let limit = (RESIDUAL_HORIZON * mode.period / dt).ceil().min(1e6) as usize;
        let cell = (RESIDUAL_CELL / dt).round().max(1.0) as usize;
        let mut m = *mode;
        let mut n = 0usize;
        while n < limit
            && (self.scratch.pending()
                || debt.abs() > 1e-9
                || feedforward.abs() > REST_ACCELERATION
                || reference.a.abs() > REST_ACCELERATION)
        {
            if n > 0 && n % cell == 0 && moving {
                let next = (i.mode_at)(length_at(n as f64 * dt));
                if next.is_valid() && next != m {
                    sway.remode(&m, &next);
                    free.iter_mut().for_each(|f| f.remode(&m, &next));
                    m = next;
                }
            }
            let shaped = self
                .scratch
                .step(0.0, dt, m.omega, &forecast, self.mean_delay);
            let (u, d) = limit_feedforward(shaped, feedforward, debt, self.max_jerk, dt);
            debt = d;
            feedforward = u;
            let mean = reference.step(u, self.drive_lag, dt);
            sway.step(&m, mean, dt);
            free.iter_mut().for_each(|f| f.step(&m, 0.0, dt));
            n += 1;
        }
        // sway_end = M r, M's columns the free responses to (1, 0) and (0, w).
        let [a, b] = free;
        let det = a.phi * b.rate - b.phi * a.rate;
        let x = (sway.phi * b.rate - b.phi * sway.rate) / det;
        let y = (a.phi * sway.rate - sway.phi * a.rate) / det;
        let r = Oscillator {
            phi: x,
            rate: y * mode.omega,
        };
        if r.phi.is_finite() && r.rate.is_finite() {
            r
        } else {
            Oscillator::REST
        }
    }
}
