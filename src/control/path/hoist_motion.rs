//! The hoist's planned motion: rope length and speed against time, as pieces of constant
//! acceleration (the hoist drive ramps its speed at a set acceleration; its jerk is not
//! modelled: a hoist's speed loop settles in a fraction of the sway period).
//!
//! A path's hoist does three things: it raises from the start length to the clear length,
//! holds, and lowers to the target, the last `landing_height` at the landing speed.

use crate::control::feedforward::planner::{HoistPiece, HoistProfile};

/// One piece: from `t0` for `duration` [s], starting at length `x0` [m] and speed `v0`
/// [m/s] (+ = paying out, lowering), at constant acceleration `a` [m/s^2].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    t0: f64,
    duration: f64,
    x0: f64,
    v0: f64,
    a: f64,
}

impl Piece {
    fn at(&self, t: f64) -> (f64, f64) {
        let s = (t - self.t0).clamp(0.0, self.duration);
        (
            self.x0 + self.v0 * s + 0.5 * self.a * s * s,
            self.v0 + self.a * s,
        )
    }
    fn end(&self) -> f64 {
        self.t0 + self.duration
    }
}

/// Rope length against time: at rest at `start` before the first piece, at rest at the end
/// length after the last.
#[derive(Debug, Clone, PartialEq)]
pub struct HoistMotion {
    start: f64,
    pieces: Vec<Piece>,
}

impl HoistMotion {
    /// Held at `length` [m] for ever.
    pub fn hold(length: f64) -> Self {
        Self {
            start: length,
            pieces: Vec::new(),
        }
    }

    /// The length at the end of the motion [m].
    pub fn end_length(&self) -> f64 {
        self.pieces.last().map_or(self.start, |p| p.at(p.end()).0)
    }

    /// When the motion ends [s].
    pub fn end_time(&self) -> f64 {
        self.pieces.last().map_or(0.0, |p| p.end())
    }

    /// Length [m] and speed [m/s] at `t` [s].
    pub fn at(&self, t: f64) -> (f64, f64) {
        match self.pieces.iter().find(|p| t < p.end()) {
            Some(p) if t >= p.t0 => p.at(t),
            // Before a piece (a hold between pieces, or before the first): at rest where
            // the previous piece ended.
            Some(p) => (p.x0, 0.0),
            None => (self.end_length(), 0.0),
        }
    }

    /// The first time at or after `from` [s] at which the length reaches `length` [m]
    /// (`None`: it never does).
    pub fn time_at_length(&self, from: f64, length: f64) -> Option<f64> {
        let (x0, _) = self.at(from);
        let rising = length >= x0;
        let reached = |x: f64| {
            if rising {
                x >= length - 1e-9
            } else {
                x <= length + 1e-9
            }
        };
        if reached(x0) {
            return Some(from);
        }
        // The first piece after `from` that ends past the length, solved in closed form
        // (x0 + v0 s + a s^2 / 2 = length); holds between pieces do not move the rope.
        for p in self.pieces.iter().filter(|p| p.end() > from) {
            let (xe, _) = p.at(p.end());
            if !reached(xe) {
                continue;
            }
            let s0 = (from - p.t0).max(0.0);
            let (xs, vs) = p.at(p.t0 + s0);
            let d = length - xs;
            let s = if p.a == 0.0 {
                if vs == 0.0 {
                    0.0
                } else {
                    d / vs
                }
            } else {
                // The root of a s^2 / 2 + vs s - d = 0 within the piece.
                let disc = (vs * vs + 2.0 * p.a * d).max(0.0).sqrt();
                let r1 = (-vs + disc) / p.a;
                let r2 = (-vs - disc) / p.a;
                let span = p.duration - s0;
                [r1, r2]
                    .into_iter()
                    .filter(|r| *r >= -1e-12 && *r <= span + 1e-9)
                    .fold(span, f64::min)
            };
            return Some(p.t0 + s0 + s.clamp(0.0, p.duration - s0));
        }
        None
    }

    /// The mean speed [m/s] from `t` [s] until the length reaches `length` [m]: the speed
    /// of the ramp forecast that arrives when the hoist does (the hoist's own ramps make
    /// its top speed a poor forecast).
    pub fn mean_speed_to(&self, t: f64, length: f64) -> Option<f64> {
        let at = self.time_at_length(t, length)?;
        let d = (length - self.length(t)).abs();
        (at > t + 1e-6).then(|| d / (at - t))
    }

    /// The length at `t` [m].
    pub fn length(&self, t: f64) -> f64 {
        self.at(t).0
    }

    /// The motion from `t` [s] on, as the positioning planner's forecast profile (t = 0
    /// there is `t` here).
    pub fn profile_from(&self, t: f64) -> HoistProfile {
        let pieces = self.pieces.iter().map(|p| HoistPiece {
            t0: p.t0,
            duration: p.duration,
            x0: p.x0,
            v0: p.v0,
            a: p.a,
        });
        HoistProfile::new(self.start, pieces).from_time(t)
    }

    /// Appends a move from rest at the current end, starting at `t0` [s] (not before the
    /// end of the motion so far), to `to` [m] at up to `speed` [m/s] with `accel` [m/s^2],
    /// arriving at speed `arrive` (<= speed; 0: at rest) and, when `arrive` > 0, running on
    /// at that speed to the end. Returns when the move reaches `to` [s].
    pub fn push_move(&mut self, t0: f64, to: f64, speed: f64, accel: f64, arrive: f64) -> f64 {
        let t0 = t0.max(self.end_time());
        let from = self.end_length();
        let d = (to - from).abs();
        let s = if to >= from { 1.0 } else { -1.0 };
        let ve = arrive.clamp(0.0, speed);
        if d <= 0.0 || speed <= 0.0 || accel <= 0.0 {
            return t0;
        }
        // Peak speed: accelerate from 0 to vp, decelerate to ve, within d.
        let vp = (accel * d + 0.5 * ve * ve).sqrt().min(speed);
        let ve = ve.min(vp);
        let t_up = vp / accel;
        let t_down = (vp - ve) / accel;
        let d_ramps = 0.5 * vp * t_up + 0.5 * (vp + ve) * t_down;
        let t_cruise = ((d - d_ramps) / vp).max(0.0);
        let mut t = t0;
        let mut x = from;
        let mut v = 0.0;
        for (duration, a) in [(t_up, s * accel), (t_cruise, 0.0), (t_down, -s * accel)] {
            if duration > 0.0 {
                let p = Piece {
                    t0: t,
                    duration,
                    x0: x,
                    v0: v,
                    a,
                };
                (x, v) = p.at(p.end());
                self.pieces.push(p);
                t += duration;
            }
        }
        // Land exactly on `to` (the ramps' rounding).
        if let Some(last) = self.pieces.last_mut() {
            let (xe, _) = last.at(last.end());
            last.x0 += to - xe;
        }
        t
    }

    /// Appends a run at constant speed `v` [m/s, signed] from the current end until `to`
    /// [m], then a stop at `accel` [m/s^2] that ends on `to`.
    pub fn push_landing(&mut self, to: f64, v: f64, accel: f64) -> f64 {
        let t0 = self.end_time();
        let from = self.end_length();
        let d = to - from;
        if d == 0.0 || v == 0.0 || d.signum() != v.signum() || accel <= 0.0 {
            return t0;
        }
        let brake = v * v / (2.0 * accel);
        let run = (d.abs() - brake).max(0.0);
        let mut t = t0;
        let mut x = from;
        if run > 0.0 {
            let p = Piece {
                t0: t,
                duration: run / v.abs(),
                x0: x,
                v0: v,
                a: 0.0,
            };
            x = p.at(p.end()).0;
            t = p.end();
            self.pieces.push(p);
        }
        let stop = v.abs() / accel;
        let p = Piece {
            t0: t,
            duration: stop,
            x0: x,
            v0: v,
            a: -v.signum() * accel,
        };
        let (xe, _) = p.at(p.end());
        self.pieces.push(Piece {
            x0: p.x0 + (to - xe),
            ..p
        });
        t + stop
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_raise_then_a_lowering_with_a_slow_landing_keeps_its_limits_and_ends_on_target() {
        let mut m = HoistMotion::hold(30.0);
        let up = m.push_move(0.0, 15.0, 2.0, 0.5, 0.0);
        // 15 m at 2 m/s with 4 s ramps: 4 + 3.5 + 4 = 11.5 s.
        assert!((up - 11.5).abs() < 1e-9, "{up}");
        let down = m.push_move(20.0, 27.0, 2.0, 0.5, 0.3);
        let end = m.push_landing(28.0, 0.3, 0.5);
        assert!(down > 20.0 && end > down);
        assert!((m.end_length() - 28.0).abs() < 1e-9);
        let mut t = 0.0;
        let mut last = m.length(0.0);
        while t < end + 1.0 {
            let (x, v) = m.at(t);
            assert!(v.abs() <= 2.0 + 1e-9, "{t}: {v}");
            assert!((x - last).abs() <= 2.0 * 0.01 + 1e-9, "{t}: a jump");
            if x > 27.0 + 1e-6 {
                assert!(v <= 0.3 + 1e-9, "{t}: landing at {v}");
            }
            if (up..20.0).contains(&t) {
                assert!((x - 15.0).abs() < 1e-9 && v == 0.0);
            }
            last = x;
            t += 0.01;
        }
        assert_eq!(m.at(end + 5.0), (28.0, 0.0));
        // When a length is reached, in closed form, against the motion itself.
        for (from, length) in [
            (0.0, 20.0),
            (0.0, 15.0),
            (15.0, 26.0),
            (20.0, 27.9),
            (3.0, 31.0),
        ] {
            match m.time_at_length(from, length) {
                Some(t) => {
                    assert!((m.length(t) - length).abs() < 1e-6, "{from} {length}: {t}");
                    assert!(m.length(t - 0.01) - length != 0.0 || t == from);
                }
                None => assert!(!(15.0..=30.0).contains(&length), "{length}"),
            }
        }
        assert_eq!(m.time_at_length(0.0, 30.0), Some(0.0));
        assert_eq!(m.time_at_length(0.0, 40.0), None);
    }
}
