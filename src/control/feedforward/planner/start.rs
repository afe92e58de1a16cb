//! Where a plan starts: the state at t = 0 ([`PlanStart`]) and the hoist forecast
//! ([`HoistForecast`]) the rope length follows during the move.

use super::PlanError;
use crate::control::feedforward::drive_model::LaggedTrolley;
use crate::control::modal::Oscillator;

/// Where the hoist is going: the forecast of the rope length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoistForecast {
    /// Target (unstretched) rope length [m].
    pub target: f64,
    /// Hoist speed toward it, magnitude [m/s].
    pub speed: f64,
    /// The hoist's whole planned motion, when the caller commands the hoist (path mode);
    /// it then overrides the ramp to `target` at `speed`. A PLC's hoist target is a single
    /// ramp (`None`).
    pub profile: Option<HoistProfile>,
}

/// Most pieces of a [`HoistProfile`] (a path's raise, lowering and landing take 9).
pub const MAX_HOIST_PIECES: usize = 12;

/// A piece of constant hoist acceleration: from `t0` [s] for `duration` [s], from length
/// `x0` [m] at speed `v0` [m/s] (+ = paying out), at `a` [m/s^2].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HoistPiece {
    pub t0: f64,
    pub duration: f64,
    pub x0: f64,
    pub v0: f64,
    pub a: f64,
}

impl HoistPiece {
    fn at(&self, t: f64) -> f64 {
        let s = (t - self.t0).clamp(0.0, self.duration);
        self.x0 + self.v0 * s + 0.5 * self.a * s * s
    }

    fn end(&self) -> f64 {
        self.t0 + self.duration
    }

    fn finite(&self) -> bool {
        [self.t0, self.duration, self.x0, self.v0, self.a]
            .iter()
            .all(|v| v.is_finite())
            && self.duration >= 0.0
    }
}

/// The rope length against time from the forecast's start (t = 0): pieces of constant
/// acceleration in time order, at rest between them and after the last. Fixed size, so a
/// plan's start stays a plain value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoistProfile {
    start: f64,
    pieces: [HoistPiece; MAX_HOIST_PIECES],
    len: usize,
}

impl HoistProfile {
    /// At `start` [m] at t = 0, then `pieces` (the first [`MAX_HOIST_PIECES`]; a motion
    /// with more is taken to end there).
    pub fn new(start: f64, pieces: impl IntoIterator<Item = HoistPiece>) -> Self {
        let mut out = [HoistPiece::default(); MAX_HOIST_PIECES];
        let mut len = 0;
        for (slot, p) in out.iter_mut().zip(pieces) {
            *slot = p;
            len += 1;
        }
        Self {
            start,
            pieces: out,
            len,
        }
    }

    fn pieces(&self) -> &[HoistPiece] {
        &self.pieces[..self.len]
    }

    /// The length at `t` [s] [m].
    pub fn length(&self, t: f64) -> f64 {
        let pieces = self.pieces();
        match pieces.iter().position(|p| t < p.end()) {
            Some(i) if t >= pieces[i].t0 => pieces[i].at(t),
            Some(0) => self.start,
            Some(i) => pieces[i - 1].at(pieces[i - 1].end()),
            None => self.end_length(),
        }
    }

    /// When the motion ends [s].
    pub fn end_time(&self) -> f64 {
        self.pieces().last().map_or(0.0, |p| p.end().max(0.0))
    }

    /// Where the rope ends [m].
    pub fn end_length(&self) -> f64 {
        self.pieces().last().map_or(self.start, |p| p.at(p.end()))
    }

    fn finite(&self) -> bool {
        self.start.is_finite() && self.pieces().iter().all(HoistPiece::finite)
    }

    /// The motion from `dt` [s] on, with `dt` as its t = 0: the pieces that end later, a
    /// piece under way at `dt` starting there.
    pub fn from_time(&self, dt: f64) -> Self {
        let pieces = self.pieces().iter().filter(|q| q.end() > dt).map(|q| {
            let s = (dt - q.t0).max(0.0);
            HoistPiece {
                t0: q.t0 + s - dt,
                duration: q.duration - s,
                x0: q.at(q.t0 + s),
                v0: q.v0 + q.a * s,
                a: q.a,
            }
        });
        Self::new(self.length(dt), pieces)
    }
}

impl HoistForecast {
    /// A single ramp toward `target` at `speed`.
    pub const fn ramp(target: f64, speed: f64) -> Self {
        Self {
            target,
            speed,
            profile: None,
        }
    }

    /// The hoist's whole planned motion; `speed` is its top speed.
    pub fn planned(profile: HoistProfile, speed: f64) -> Self {
        Self {
            target: profile.end_length(),
            speed,
            profile: Some(profile),
        }
    }

    /// The rope length `t` [s] after it was `from` [m]: toward the target at the speed,
    /// held there once reached; with a profile, along it (offset so that it starts at
    /// `from`: the rope's error from the plan is carried along).
    pub fn length_after(&self, from: f64, t: f64) -> f64 {
        match self.profile {
            Some(p) => from - p.length(0.0) + p.length(t),
            None => {
                let span = self.target - from;
                from + (self.speed * t.max(0.0)).min(span.abs()).copysign(span)
            }
        }
    }

    /// When the forecast's motion ends, from `from` [m] [s].
    pub fn duration_from(&self, from: f64) -> f64 {
        match self.profile {
            Some(p) => p.end_time(),
            None if self.speed > 0.0 => (self.target - from).abs() / self.speed,
            None => 0.0,
        }
    }

    /// Where the rope ends [m] (a profile's end; the offset of `length_after` aside).
    pub fn final_target(&self) -> f64 {
        self.profile.map_or(self.target, |p| p.end_length())
    }

    /// The same forecast `dt` [s] later, for a plan that starts then.
    pub fn advanced(&self, dt: f64) -> Self {
        Self {
            profile: self.profile.map(|p| p.from_time(dt)),
            ..*self
        }
    }
}

/// The state a plan starts from (t = 0 of the plan).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStart {
    /// Trolley position, velocity and drive acceleration (the model behind the lag).
    pub trolley: LaggedTrolley,
    /// The acceleration command being sent now [m/s^2]; the plan ramps it to zero at the
    /// jerk limit first.
    pub command: f64,
    /// Model sway now (phi, phi') [rad, rad/s]; the plan cancels it.
    pub sway: Oscillator,
    /// Rope (unstretched cable) length now [m].
    pub rope_length: f64,
    /// Where the hoist is going; `None`: the length stays.
    pub hoist: Option<HoistForecast>,
}

impl PlanStart {
    /// At rest at `x`, no sway, rope length `lo`, no hoisting.
    pub fn at_rest(x: f64, lo: f64) -> Self {
        Self {
            trolley: LaggedTrolley::at_rest(x),
            command: 0.0,
            sway: Oscillator::REST,
            rope_length: lo,
            hoist: None,
        }
    }

    /// Every input finite and in its domain: a PLC value that is not is an error, not a panic.
    pub(super) fn validate(&self) -> Result<(), PlanError> {
        let bad = |name, value: f64| Err(PlanError::InvalidInput { name, value });
        for (name, v) in [
            ("trolley position", self.trolley.x),
            ("trolley velocity", self.trolley.v),
            ("trolley acceleration", self.trolley.a),
            ("command", self.command),
            ("sway angle", self.sway.phi),
            ("sway rate", self.sway.rate),
        ] {
            if !v.is_finite() {
                return bad(name, v);
            }
        }
        if !(self.rope_length.is_finite() && self.rope_length > 0.0) {
            return bad("rope length", self.rope_length);
        }
        if let Some(h) = self.hoist {
            if !(h.target.is_finite() && h.target > 0.0) {
                return bad("hoist target", h.target);
            }
            if !(h.speed.is_finite() && h.speed >= 0.0) {
                return bad("hoist speed", h.speed);
            }
            if h.profile.is_some_and(|p| !p.finite()) {
                return bad("hoist profile", f64::NAN);
            }
        }
        Ok(())
    }
}
