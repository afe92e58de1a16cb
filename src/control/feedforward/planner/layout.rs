//! The layout of a move and the pieces it is built from: the start as the solves see it
//! ([`Base`]), the two speed changes' timings ([`Moves`]), the pulses and plans they make,
//! their ends, the exact rest position and the residue a pulse pair must cancel.

use super::closed;
use super::plan::{Plan, Pulse, MAX_PULSES};
use super::prediction::SimState;
use super::{PlanStart, Planner, EMPTY};

/// What every solve works from: the start as simulation state and as the release plan.
#[derive(Debug, Clone, Copy)]
pub(super) struct Base {
    pub(super) state: SimState,
    pub(super) release: Plan,
    /// Speed the trolley settles to with no more command after the release [m/s]:
    /// v0 + lag a0 + u0 t_r / 2.
    pub(super) v_eff: f64,
    /// End of the release ramp, the earliest pulse start [s].
    pub(super) t_r: f64,
}

/// Both speed changes of a move: to the cruise speed (A, may be empty) and the stop (D).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Moves {
    /// Cruise speed [m/s].
    pub(super) v: f64,
    /// A: sign, total width P [s], first pulse start, first width, second pulse delay.
    pub(super) sa: f64,
    pub(super) pa: f64,
    pub(super) s1: f64,
    pub(super) p1: f64,
    pub(super) d: f64,
    /// D: sign, total width, start t2, first width p3, second pulse delay d2.
    pub(super) sd: f64,
    pub(super) pd: f64,
    pub(super) t2: f64,
    pub(super) p3: f64,
    pub(super) d2: f64,
}

/// The residue a pulse pair must cancel (see `closed.rs`): transform, origin, frequency.
#[derive(Debug, Clone, Copy)]
pub(super) struct Residue {
    pub(super) y: closed::C,
    pub(super) t0: f64,
    pub(super) omega: f64,
}

impl Planner {
    /// The pulse level a_ff = feedforward_fraction x max acceleration [m/s^2]: every
    /// speed-change pulse runs at it, below the limit to leave the feedback headroom.
    pub(super) fn pulse_level(&self) -> f64 {
        self.settings.feedforward_fraction * self.limits.max_acceleration
    }

    /// The nominal drive lag the prediction and the rest position assume [s].
    pub(super) fn drive_lag(&self) -> f64 {
        self.settings.drive_lag
    }

    /// Ramp time of a full pulse, a_ff / j [s].
    pub(super) fn pulse_ramp(&self) -> f64 {
        self.pulse_level() / self.limits.max_jerk
    }

    /// A jerk-limited pulse of width `width` at a_ff: the brick every speed change is built of.
    pub(super) fn pulse(&self, start: f64, sign: f64, width: f64) -> Pulse {
        Pulse::jerk_limited(start, sign, self.pulse_level(), self.limits.max_jerk, width)
    }

    /// Duration of a jerk-limited pulse of width `p` at a_ff.
    pub(super) fn pulse_duration(&self, p: f64) -> f64 {
        self.pulse(0.0, 1.0, p).duration()
    }

    /// The two pulses of one speed change of total width `total`, split (p1, total - p1),
    /// the second `d` after the first.
    pub(super) fn pulse_pair(
        &self,
        start: f64,
        sign: f64,
        total: f64,
        p1: f64,
        d: f64,
    ) -> [Pulse; 2] {
        [
            self.pulse(start, sign, p1),
            self.pulse(start + d, sign, total - p1),
        ]
    }

    /// `base` with `pulses` appended (as many as fit in [`MAX_PULSES`]): plans are built
    /// by appending speed changes to the release.
    pub(super) fn with_pulses(&self, base: &Plan, pulses: &[Pulse]) -> Plan {
        let mut plan = *base;
        let mut all = [Pulse::default(); MAX_PULSES];
        let existing = plan.pulses().len();
        all[..existing].copy_from_slice(plan.pulses());
        let n = (existing + pulses.len()).min(MAX_PULSES);
        all[existing..n].copy_from_slice(&pulses[..n - existing]);
        plan.set_pulses(&all[..n]);
        plan
    }

    /// The release and the speed change to cruise of `m`: the fixed part the stop is solved after.
    pub(super) fn speed_change_plan(&self, b: &Base, m: &Moves) -> Plan {
        if m.pa < EMPTY {
            return b.release;
        }
        self.with_pulses(&b.release, &self.pulse_pair(m.s1, m.sa, m.pa, m.p1, m.d))
    }

    /// The whole move of `m`: release, speed change to cruise and stop.
    pub(super) fn move_plan(&self, b: &Base, m: &Moves) -> Plan {
        let a = self.speed_change_plan(b, m);
        if m.pd < EMPTY {
            return a;
        }
        self.with_pulses(&a, &self.pulse_pair(m.t2, m.sd, m.pd, m.p3, m.d2))
    }

    /// End of the speed change to cruise (of its command) [s].
    pub(super) fn speed_change_end(&self, b: &Base, m: &Moves) -> f64 {
        if m.pa < EMPTY {
            b.t_r
        } else {
            m.s1 + m.d + self.pulse_duration(m.pa - m.p1)
        }
    }

    /// End of the stop's command [s].
    pub(super) fn stop_end(&self, b: &Base, m: &Moves) -> f64 {
        if m.pd < EMPTY {
            self.speed_change_end(b, m)
        } else {
            m.t2 + m.d2 + self.pulse_duration(m.pd - m.p3)
        }
    }

    /// What every solve from `start` works from: its simulation state and its release plan.
    pub(super) fn release_base(&self, start: &PlanStart) -> Base {
        let release = Plan::releasing(
            start.command,
            self.limits.max_jerk,
            self.limits.max_acceleration,
        );
        let (u0, t_r) = release.release();
        Base {
            state: self.grid.start_state(start.trolley, start.sway),
            release,
            v_eff: start.trolley.v + self.drive_lag() * start.trolley.a + 0.5 * u0 * t_r,
            t_r,
        }
    }

    /// Exact rest position of the lagged trolley under `plan` when the plan brings the speed
    /// to zero: with a' = (u - a) / lag and v0 + lag a0 + integral u = 0,
    /// x_rest = x0 - lag^2 a0 - integral of u(t) (t + lag) over t >= 0.
    pub(super) fn rest_position(&self, start: &PlanStart, plan: &Plan) -> f64 {
        let lag = self.drive_lag();
        let (m0, m1) = plan.moments();
        start.trolley.x - lag * lag * start.trolley.a - (m1 + lag * m0)
    }

    /// Half the forecast sway period at plan time `t` [s]: the nominal gap between two pulses.
    pub(super) fn half_period(&self, t: f64) -> f64 {
        0.5 * self.grid.mode_at(t).period
    }

    /// Half the period expected while a pulse pair of total width `p` starting at `t0` runs.
    pub(super) fn pair_half_period(&self, t0: f64, p: f64) -> f64 {
        let first = self.half_period(t0);
        self.half_period(t0 + 0.5 * (first + 0.5 * p))
    }

    /// What the pulses still to come must cancel: the transform Y (see `closed.rs`) of the
    /// motion `without` them, simulated from `from` to the grid point at or after `t_mid`
    /// (and after `without` has ended), with the mode there.
    pub(super) fn residue(&self, without: &Plan, from: SimState, t_mid: f64) -> Residue {
        let t_mid = t_mid.max(without.duration());
        let k = self.grid.ceil_k(t_mid).max(from.k);
        let (s, _) = self.grid.run(without, from, k, None);
        let t0 = k as f64 * self.grid.h;
        let mode = self.grid.mode_at(t0);
        Residue {
            y: closed::target_transform(
                s.osc.phi,
                s.osc.rate,
                s.trolley.a,
                mode.omega,
                mode.coupling,
                self.drive_lag(),
            ),
            t0,
            omega: mode.omega,
        }
    }

    /// The closed-form description of a pulse pair at this planner's level and jerk.
    pub(super) fn pair_shape(
        &self,
        sign: f64,
        total: f64,
        omega: f64,
        empty_first_ok: bool,
    ) -> closed::PairShape {
        closed::PairShape {
            sign,
            level: self.pulse_level(),
            jerk: self.limits.max_jerk,
            total,
            omega,
            empty_first_ok,
        }
    }

    /// The speed change's pair from the start's residue: at the release end or up to a
    /// period later; `None` when no (non-degenerate) pair of this total width cancels it.
    pub(super) fn speed_change_pair(
        &self,
        b: &Base,
        r: &Residue,
        sa: f64,
        pa: f64,
    ) -> Option<closed::Pair> {
        // Roots at an edge (a pulse almost empty) are badly conditioned for Newton: a
        // delayed start with a proper split is preferred (a replan that simply continues
        // the previous speed change is `Planner::replan`'s business).
        self.pair_shape(sa, pa, r.omega, false)
            .solve(r.y, r.t0, b.t_r, true)
            .filter(|p| !p.degenerate)
    }

    /// Simulation state at the end of the speed change to cruise (grid point at or before
    /// it), where the stop's simulations start.
    pub(super) fn state_after_speed_change(&self, b: &Base, m: &Moves, plan_a: &Plan) -> SimState {
        let k = self.grid.floor_k(self.speed_change_end(b, m));
        if k == 0 {
            return b.state;
        }
        let (s, snap) = self.grid.run(plan_a, b.state, k, Some(k));
        snap.unwrap_or(s)
    }
}
