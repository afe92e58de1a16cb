//! The LQR's swing terms held within the acceleration limit while the operator is at rest
//! (docs/control.md, "A large swing with the operator at rest").

/// Share of the acceleration limit the swing terms of the LQR may ask for at the swing's
/// peak (the rest is the trolley terms' and the margin's).
const SWING_SHARE: f64 = 1.0;

/// While the joystick drives, the swing terms are held the same way once the command has
/// asked for more than the acceleration limit for this share of the sway period (net of
/// the time it has not). A fault's bypass can hand the loop a swing of metres with the
/// operator at speed; the saturated loop then pumped it: a 1.86 s NaN rope length as the
/// trolley reached 1.88 m/s left 2.4 m of swing, which grew to 4.4 m with the command at
/// +-1 m/s^2 for 25 s, and the crane came to rest 4.28 m short of the operator's end point
/// (6.79 m in a second case). Held, the swing is damped on the way and the crane ends
/// 4 mm from it. Not from the first saturated cycle (nor after a tenth of a period): a
/// joystick taking over a path move then followed its speed 0.09-0.14 m/s off, and a 2 s
/// fault 15 s into the standard move came to rest 48.7 s into it, against 45 s.
pub(super) const SATURATION_HOLD: f64 = 0.25;

/// The hold of [`SATURATION_HOLD`] ends once the observed swing is within this [m] (or the
/// operator is at rest, where the swing terms are held anyway).
pub(super) const HOLD_RELEASE_SWING: f64 = 0.2;

/// Whether the swing terms are held while the joystick drives ([`SATURATION_HOLD`]).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct SaturationHold {
    /// How long the command has asked for more than the limit, net of the time it has
    /// not [s].
    saturated_for: f64,
    held: bool,
}

impl SaturationHold {
    /// Whether to hold the swing terms this cycle: set after [`SATURATION_HOLD`] of the
    /// sway `period` [s] saturated, cleared at `at_rest` or with the `swing` [m] within
    /// [`HOLD_RELEASE_SWING`].
    pub(super) fn held(&mut self, at_rest: bool, swing: f64, period: f64) -> bool {
        if self.saturated_for >= SATURATION_HOLD * period {
            self.held = true;
        }
        if at_rest || swing <= HOLD_RELEASE_SWING {
            self.held = false;
        }
        self.held
    }

    /// The command of this cycle `acceleration` [m/s^2] against the limit `amax`; not
    /// counted while the command does not reach the drive (`engaged` false).
    pub(super) fn note(&mut self, acceleration: f64, amax: f64, engaged: bool, dt: f64) {
        self.saturated_for = if !engaged {
            0.0
        } else if acceleration.abs() > amax {
            self.saturated_for + dt
        } else {
            (self.saturated_for - dt).max(0.0)
        };
    }
}

/// The LQR's swing terms scaled down, as one, when the swing they see would ask for more
/// than [`SWING_SHARE`] of the acceleration limit at its peak. The LQR damps the swing
/// through its speed loop (the trolley's speed follows the sway); saturated at the
/// acceleration limit, the trolley's speed lags the sway by more than a quarter period and
/// the loop pumps the swing instead of damping it (a 2.2 m swing handed back on a
/// positioning target grew to 9.8 m). Scaled, the loop stays linear and dissipative, and
/// damps a large swing more slowly.
pub(super) fn swing_within_authority(k: &[f64; 4], w: f64, xi: [f64; 4], amax: f64) -> [f64; 4] {
    // the swing's amplitude in the LQR's units, and the peak its terms ask for
    let amplitude = xi[2].hypot(xi[3] / w);
    let peak = k[2].hypot(k[3] * w) * amplitude;
    let allowed = SWING_SHARE * amax;
    if !(peak.is_finite() && peak > allowed && allowed > 0.0) {
        return xi;
    }
    let s = allowed / peak;
    [xi[0], xi[1], xi[2] * s, xi[3] * s]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::feedback::lqr::{GainTable, LqrWeights};

    #[test]
    fn a_small_swing_is_left_alone_and_a_large_one_asks_for_the_limit_at_its_peak() {
        let t = GainTable::new(LqrWeights::default()).unwrap();
        let m = 0.53;
        let k = t.gain(m);
        let small = [0.3, -0.1, 0.2, 0.05];
        assert_eq!(swing_within_authority(&k, m, small, 1.0), small);
        // 4 m of swing, at its zero crossing: the rate term carries it
        let large = [0.4, 0.2, 0.0, -4.0 * 0.53];
        let out = swing_within_authority(&k, m, large, 1.0);
        assert_eq!((out[0], out[1]), (0.4, 0.2), "the trolley terms are kept");
        let peak = k[2].hypot(k[3] * 0.53) * out[2].hypot(out[3] / 0.53);
        assert!((peak - 1.0).abs() <= 1e-9, "{peak}");
        assert!(
            out[3] < 0.0 && out[3] > large[3],
            "scaled, same sign: {}",
            out[3]
        );
    }

    #[test]
    fn a_swing_that_is_not_finite_is_passed_on_unscaled() {
        let t = GainTable::new(LqrWeights::default()).unwrap();
        let xi = [0.0, 0.0, f64::NAN, 1.0];
        let out = swing_within_authority(&t.gain(0.53), 0.53, xi, 1.0);
        assert!(out[2].is_nan() && out[3] == 1.0);
    }
}
