//! What the nonlinear two-rope model (Eq. 22-27, `model::nonlinear`) adds to the linear
//! periods at a measured segment's amplitude: a large swing swings slower (the pendulum's
//! `T(A) = T_0 (1 + A^2 / 16 + ...)`; on the two-rope suspension the coefficient is
//! 0.07..0.11 over 15..35 m and 20..65 t, docs/commissioning.md), the rotation mode
//! shifts with the sway's amplitude (-1.3 % at 0.12 rad, 15 m, 65 t), and stretched Eq. 47
//! itself is up to 0.1 % short of the nonlinear model at small amplitude.
//!
//! The correction is measured, not approximated: the nonlinear model is released from rest
//! in the sway's mode shape at the segment's amplitude, its centre-line angle is sampled
//! like a sensor, and the same estimator that timed the recording ([`super::period::measure`])
//! times it. The factors `T_nonlinear / T_linear` multiply the linear model's periods in the
//! fit; they depend on k and J only weakly, so they are computed at the configured crane
//! and once more at the first fit's.

use super::fit::{predicted_period, predicted_rotation_period};
use super::period::{measure, PeriodOptions};
use crate::model::{sway_mode, CraneParams, FrequencyModel, Hoist, NonlinearModel, Trolley};

/// Integration step of the reference run [s] (RK4; 1 ms gives the same periods to 1e-6).
pub const STEP: f64 = 2e-3;
/// Sampling of the reference run's angle [s].
pub const SAMPLE: f64 = 0.01;
/// Rotation-mode amplitude the reference run starts with [rad of payload rotation].
pub const ROTATION_KICK: f64 = 3e-3;
/// Longest reference run [s].
pub const MAX_DURATION: f64 = 90.0;

/// Period factors (nonlinear / linear) at one operating point and amplitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Factors {
    pub sway: f64,
    /// NaN when the reference run's rotation mode could not be timed.
    pub rotation: f64,
}

impl Factors {
    pub const ONE: Factors = Factors {
        sway: 1.0,
        rotation: 1.0,
    };
}

/// The factors for a free sway of envelope `amplitude` [rad] at encoder reading
/// `cable_length` (true length `cable_length - offset`) with `mass`, timed over `duration`.
/// `None` when the nonlinear model cannot run there (invalid crane, rope too short) or its
/// sway cannot be timed.
pub fn factors(
    crane: &CraneParams,
    offset: f64,
    cable_length: f64,
    mass: f64,
    amplitude: f64,
    duration: f64,
) -> Option<Factors> {
    let lo = cable_length - offset;
    let model = NonlinearModel::new(*crane, mass).ok()?;
    let modal = sway_mode(crane, FrequencyModel::Elastic, lo, mass);
    let sway_linear = predicted_period(crane, offset, cable_length, mass);
    let rotation_linear = predicted_rotation_period(crane, offset, cable_length, mass);
    if !(sway_linear.is_finite() && rotation_linear.is_finite() && modal.v_theta.is_finite()) {
        return None;
    }
    // At least 6 sway periods; at most MAX_DURATION.
    let duration = duration.max(6.0 * sway_linear).min(MAX_DURATION);
    let a = amplitude.clamp(1e-3, 0.5);
    let mut s = model.displaced(0.0, lo, a, modal.v_theta * a + ROTATION_KICK);
    let every = (SAMPLE / STEP).round().max(1.0) as usize;
    let steps = (duration / STEP).ceil() as usize;
    let mut t = Vec::with_capacity(steps / every + 1);
    let mut y = Vec::with_capacity(steps / every + 1);
    for i in 0..=steps {
        if i % every == 0 {
            t.push(i as f64 * STEP);
            y.push(model.sway_angle(&s, 0.0));
        }
        model.step(&mut s, Trolley::at_rest(0.0), Hoist::fixed(lo), STEP);
    }
    if y.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let opts = PeriodOptions {
        expected_period: sway_linear,
        min_amplitude: 0.0,
        expected_rotation_period: rotation_linear,
        ..PeriodOptions::default()
    };
    let sway = measure(&t, &y, &opts).ok()?;
    Some(Factors {
        sway: sway.period / sway_linear,
        rotation: sway
            .rotation
            .map_or(f64::NAN, |r| r.period / rotation_linear),
    })
}
