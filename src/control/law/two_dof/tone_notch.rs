//! The rotation-bounce difference tone, notched out of the sway reading while the crane is at
//! rest.
//!
//! Why: the payload's rotation mode (about 1.3 Hz at 50 t) rides on a rope tension that the
//! bounce mode (about 1.0 Hz) modulates, so a rotating payload moves the spreader at the
//! difference of the two, |w_r - w_b| (0.27 Hz at 50 t on 15 m of rope: two sway
//! frequencies). A sensor that sees the headblock sees that motion as sway; the observer
//! follows it (its bandwidth is twice the sway frequency) and the LQR moves the trolley at
//! it; the trolley's motion at the tone, times the bounce, forces the rotation again. On
//! ropes with no damping the three modes then trade energy through the loop for good: after
//! raising 35 -> 15 m the trolley kept moving at +-5 cm/s and the rotation grew from 59 to
//! 108 mrad in a minute (docs/tuning.md, "Lower then raise").
//!
//! A notch at the tone on the reading breaks that loop, but not during a move: the notch's
//! phase at the sway frequency (-12 degrees for a tone at 2 w and Q 3) and its response to the
//! move's broad sway left 187 mm after the stop. At rest the feedback only damps what is
//! left at w, where that phase costs little. So the notch is used only when the crane is
//! quiet ([`TwoDof::quiet_for_tone_notch`]: the operator, the reference and the hoist at
//! rest, the daemon driving, no planned move or return, the swing within [`QUIET_SWING`]):
//! it starts afresh then (a notch that ran through the move rings at the tone with the
//! move's sway: blended in, that moved the trolley after every 50 t stop), its output is
//! blended into the reading over [`BLEND_TIME`], and the raw reading is back the cycle the
//! crane is no longer quiet (blending out over 2 s perturbed the first seconds of every
//! move: a word-swapped position reading 6.5 s into one then ended 3.1 m past the end
//! point instead of 0.01 m). Only where the tone is at least [`SEPARATION`] sway
//! frequencies away: nearer, the notch would take the sway itself.

use crate::control::feedback::ssc::AT_REST_SPEED;
use crate::control::law::two_dof::{LawInputs, TwoDof, HOIST_RATE_DEADBAND};
use crate::control::sense::notch::Notch;
use crate::model::SwayMode;

/// The notch is used only where the tone is at least this many sway frequencies [1].
pub const SEPARATION: f64 = 1.6;

/// Time over which the notched reading is blended in [s].
pub const BLEND_TIME: f64 = 2.0;

/// The notch is used only while the observed swing is within this [m]: the pumped tone is
/// tens of millimetres; a larger swing is the feedback's to damp on the raw reading (with
/// the notch on a larger swing left after a fault near a move's end, the trolley still
/// moved at 2.4 cm/s a period after the operator stopped, against 2 cm/s asked).
pub const QUIET_SWING: f64 = 0.05;

impl TwoDof {
    /// Whether the crane is quiet enough for the tone notch: the operator, the reference
    /// and the hoist at rest, the command reaching the drive, no planned move or return,
    /// the swing within [`QUIET_SWING`].
    pub(super) fn quiet_for_tone_notch(&self, i: &LawInputs, mode: &SwayMode) -> bool {
        self.operator_at_rest(i)
            && self.reference.v.abs() < AT_REST_SPEED
            && i.hoist_rate.abs() < HOIST_RATE_DEADBAND
            && i.engaged
            && self.plan.is_none()
            && !self.return_plan
            && self.swing(mode) <= QUIET_SWING
    }
}

/// The notch, its blend and its quality (`controller.observer.tone_notch_q`, 0: off).
#[derive(Debug, Clone, Default)]
pub struct ToneNotch {
    q: f64,
    notch: Notch,
    /// 0: the raw reading, 1: the notched one.
    blend: f64,
}

impl ToneNotch {
    pub fn new(q: f64) -> Self {
        Self {
            q,
            ..Self::default()
        }
    }

    /// Whether the notch is switched on by its setting (the front computes the bounce
    /// frequency only then).
    pub fn enabled(&self) -> bool {
        self.q > 0.0
    }

    /// How much of the notched reading is used now [0, 1].
    #[cfg(test)]
    pub fn blend(&self) -> f64 {
        self.blend
    }

    /// Forget the history and the blend (a restart of the observer).
    pub fn reset(&mut self) {
        self.notch.reset();
        self.blend = 0.0;
    }

    /// The reading the observer gets: `reading` [rad] (None: none this cycle, the history
    /// kept), with the tone between the rotation `rotation_omega` and the bounce
    /// `bounce_omega` [rad/s] notched out to the extent of the blend, which moves toward 1
    /// while `at_rest` and is 0 otherwise; `omega` the sway frequency [rad/s].
    pub fn filter(
        &mut self,
        reading: Option<f64>,
        rotation_omega: f64,
        bounce_omega: f64,
        omega: f64,
        at_rest: bool,
        dt: f64,
    ) -> Option<f64> {
        let tone = (rotation_omega - bounce_omega).abs();
        // A NaN frequency or step is not a usable one (every comparison false).
        let usable = self.q > 0.0 && tone >= SEPARATION * omega && dt > 0.0;
        if !usable || !at_rest {
            // Not used: the notch starts afresh at rest, not ringing with the move's sway.
            self.reset();
            return reading;
        }
        let y = reading?;
        let notched = self.notch.filter(y, tone, self.q, dt);
        self.blend = (self.blend + dt / BLEND_TIME).min(1.0);
        Some(y + self.blend * (notched - y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;
    /// 50 t on 15 m: the sway, the bounce and the rotation [rad/s].
    const W: f64 = 0.83;
    const WB: f64 = 6.33;
    const WR: f64 = 8.01;

    /// The amplitudes of the sway and the tone left in the filtered reading over the last
    /// 40 s of 120 s, `at_rest` throughout (quadrature sums, exact for whole cycles within a
    /// few percent).
    fn run(q: f64, at_rest: bool) -> (f64, f64) {
        let mut n = ToneNotch::new(q);
        let tone = WR - WB;
        let (mut sw, mut sw_q, mut to, mut to_q, mut k) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..12_000 {
            let t = f64::from(i) * DT;
            let y = 0.002 * (W * t).sin() + 0.003 * (tone * t).sin();
            let f = n
                .filter(Some(y), WR, WB, W, at_rest, DT)
                .unwrap_or(f64::NAN);
            if t >= 80.0 {
                sw += f * (W * t).sin();
                sw_q += f * (W * t).cos();
                to += f * (tone * t).sin();
                to_q += f * (tone * t).cos();
                k += 1.0;
            }
        }
        let amp = |a: f64, b: f64| 2.0 * (a * a + b * b).sqrt() / k;
        (amp(sw, sw_q), amp(to, to_q))
    }

    #[test]
    fn at_rest_the_tone_goes_and_the_sway_stays() {
        let (sway, tone) = run(3.0, true);
        eprintln!(
            "at rest: sway {:.3} mrad, tone {:.3} mrad",
            sway * 1e3,
            tone * 1e3
        );
        // 3 mrad in: at least 95 % of it gone (the rest is the quadrature sum's leakage)
        assert!(tone <= 0.15e-3, "tone {tone}");
        assert!((sway - 0.002).abs() <= 0.1e-3, "sway {sway}");
    }

    #[test]
    fn moving_or_switched_off_the_reading_is_untouched() {
        for (q, at_rest) in [(3.0, false), (0.0, true)] {
            let mut n = ToneNotch::new(q);
            for i in 0..2_000 {
                let y = 0.003 * (f64::from(i) * 0.017).sin();
                let f = n.filter(Some(y), WR, WB, W, at_rest, DT);
                assert_eq!(f, Some(y), "q {q}, at rest {at_rest}");
            }
            assert!(n.blend() <= 0.0);
        }
    }

    #[test]
    fn a_tone_near_the_sway_is_not_notched() {
        let mut n = ToneNotch::new(3.0);
        for i in 0..1_000 {
            let y = 0.003 * (f64::from(i) * 0.011).sin();
            // 20 t: the rotation within 1 w of the bounce
            let f = n.filter(Some(y), WB + 0.9 * W, WB, W, true, DT);
            assert_eq!(f, Some(y));
            let f = n.filter(Some(y), f64::NAN, WB, W, true, DT);
            assert_eq!(f, Some(y));
        }
    }

    #[test]
    fn the_blend_comes_in_over_its_time_and_goes_at_once() {
        let mut n = ToneNotch::new(3.0);
        let cycles = (BLEND_TIME / DT).round() as usize;
        for _ in 0..cycles / 2 {
            n.filter(Some(0.0), WR, WB, W, true, DT);
        }
        assert!((n.blend() - 0.5).abs() <= 0.01, "{}", n.blend());
        // A cycle without a reading changes nothing.
        n.filter(None, WR, WB, W, true, DT);
        assert!((n.blend() - 0.5).abs() <= 0.01, "{}", n.blend());
        // The first cycle that is not quiet has the raw reading.
        assert_eq!(n.filter(Some(0.003), WR, WB, W, false, DT), Some(0.003));
        assert!(n.blend() <= 0.0, "{}", n.blend());
    }

    #[test]
    fn the_notch_starts_afresh_at_rest_not_ringing_with_the_move() {
        // A 50 mrad swing at w while moving, then at rest a still reading: a notch that ran
        // through the move rings at the tone; this one starts at the first quiet cycle.
        let mut n = ToneNotch::new(3.0);
        for i in 0..3_000 {
            let t = f64::from(i) * DT;
            n.filter(Some(0.05 * (W * t).sin()), WR, WB, W, false, DT);
        }
        let mut worst = 0.0_f64;
        for _ in 0..3_000 {
            let f = n
                .filter(Some(0.001), WR, WB, W, true, DT)
                .unwrap_or(f64::NAN);
            worst = worst.max((f - 0.001).abs());
        }
        assert!(worst <= 1e-9, "rings by {worst} rad");
    }
}
