//! Cross-checks between sections that each pass on their own but cannot work together:
//!
//! - every numeric output's encoding (`plc.map.<output>.type`, `scale`, `offset`) must
//!   carry the whole range the daemon writes, at a resolution fit for the signal
//!   ([`OUTPUT_RANGES`]); otherwise the write fails every cycle (the daemon sits in FAULT,
//!   the only trace a decode error count) or the PLC gets a coarse value;
//! - the crane id register (`plc.crane_id_address`, a holding u16 on the map's unit) must
//!   not sit on a register of the map: it would never hold the crane id.
//!
//! Each problem names the key to change and says what would fit.

use super::error::Issues;
use super::Settings;
use crate::plc::map::Placed;
use crate::plc::{RegisterKind, Signal, ValueType};

/// Resolution the acceleration command needs [m/s^2].
pub const COMMAND_RESOLUTION: f64 = 1e-3;
/// Resolution of the sway frequency written to the PLC [Hz] (0.1 % of a 0.1 Hz sway).
pub const FREQUENCY_RESOLUTION: f64 = 1e-4;
/// Resolution of the sway angle written to the PLC [rad] (1 mrad: 2.5 cm at 25 m).
pub const SWAY_RESOLUTION: f64 = 1e-3;

/// What one numeric output must carry: (low, high) [engineering units] and the coarsest
/// acceptable step, with the unit and where the range comes from (for messages).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputRange {
    pub signal: Signal,
    pub low: f64,
    pub high: f64,
    pub resolution: f64,
    pub unit: &'static str,
    pub why: &'static str,
}

/// The ranges the daemon writes, for these settings:
/// - `acceleration_command`: +-`controller.limits.max_acceleration`, 1e-3 m/s^2;
/// - `frequency_hz`: 0 (unknown) up to twice the rigid-pendulum frequency at
///   `controller.cable_length_min` (faster sways fault the controller; the factor covers
///   every frequency model), 1e-4 Hz;
/// - `sway_angle_out`: +-1 rad (the largest sway a sensor may report, the input validator's
///   bound), 1e-3 rad.
///
/// The heartbeat and status word are 16-bit words the map already forces to `u16` or one
/// bit, unscaled.
pub fn output_ranges(s: &Settings) -> [OutputRange; 3] {
    let a = s.controller.limits.max_acceleration;
    let l_min = s.controller.cable_length_min;
    let f_max = 2.0 * (s.crane.g / l_min).sqrt() / (2.0 * std::f64::consts::PI);
    let sway = crate::plc::contract::MAX_SWAY_ANGLE;
    [
        OutputRange {
            signal: Signal::AccelerationCommand,
            low: -a,
            high: a,
            resolution: COMMAND_RESOLUTION,
            unit: "m/s^2",
            why: "+-controller.limits.max_acceleration",
        },
        OutputRange {
            signal: Signal::FrequencyHz,
            low: 0.0,
            high: f_max,
            resolution: FREQUENCY_RESOLUTION,
            unit: "Hz",
            why: "0 .. 2 x the pendulum frequency at controller.cable_length_min",
        },
        OutputRange {
            signal: Signal::SwayAngleOut,
            low: -sway,
            high: sway,
            resolution: SWAY_RESOLUTION,
            unit: "rad",
            why: "+-1 rad, the largest sway a sensor may report",
        },
    ]
}

/// The raw interval of an integer type.
fn int_span(t: ValueType) -> Option<(f64, f64)> {
    match t {
        ValueType::U16 => Some((0.0, f64::from(u16::MAX))),
        ValueType::I16 => Some((f64::from(i16::MIN), f64::from(i16::MAX))),
        ValueType::U32 => Some((0.0, f64::from(u32::MAX))),
        ValueType::I32 => Some((f64::from(i32::MIN), f64::from(i32::MAX))),
        ValueType::F32 | ValueType::Bool => None,
    }
}

/// The gap between `x` (as an f32) and the next f32 away from zero, or None when `x` is
/// not a finite f32.
fn f32_step(x: f64) -> Option<f64> {
    let f = (x as f32).abs();
    if !f.is_finite() {
        return None;
    }
    let next = f32::from_bits(f.to_bits() + 1);
    if !next.is_finite() {
        return Some(f64::from(f) - f64::from(f32::from_bits(f.to_bits() - 1)));
    }
    Some(f64::from(next) - f64::from(f))
}

/// A number as written in a message: plain when readable, else in exponent notation.
fn num(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || (1e-4..1e7).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Why `p` cannot carry `r`, if it cannot: (what it carries, what would fit).
fn encoding_problem(p: &Placed, r: &OutputRange) -> Option<String> {
    let raw = |v: f64| (v - p.offset) / p.scale;
    let (lo, hi) = (raw(r.low), raw(r.high));
    let t = p.value_type.name();
    let need = format!(
        "must carry {} .. {} {} ({}) at a resolution of {} {} or finer",
        r.low, r.high, r.unit, r.why, r.resolution, r.unit
    );
    // Relative slack for decimal scales (0.001 is not exact in binary).
    let fine = |step: f64| step <= r.resolution * (1.0 + 1e-9);
    match int_span(p.value_type) {
        Some((min, max)) => {
            let carried = (min * p.scale + p.offset, max * p.scale + p.offset);
            let (c_lo, c_hi) = (carried.0.min(carried.1), carried.0.max(carried.1));
            let fits = lo.is_finite()
                && hi.is_finite()
                && lo.round() >= min
                && lo.round() <= max
                && hi.round() >= min
                && hi.round() <= max;
            let step = p.scale.abs();
            if fits && fine(step) {
                return None;
            }
            // The scales that would fit this type: wide enough, fine enough.
            let widest = (r.high - r.low) / (max - min);
            let hint = if widest <= r.resolution {
                format!(
                    "with type = \"{t}\" use |scale| between {} and {} (and an offset that centres the range)",
                    num(widest),
                    num(r.resolution)
                )
            } else {
                format!("type = \"{t}\" has too few steps for this; use \"i32\" or \"f32\"")
            };
            Some(format!(
                "{need}; type = \"{t}\" with scale = {} and offset = {} carries {} .. {} {} in steps of {}: {hint}",
                num(p.scale),
                num(p.offset),
                num(c_lo),
                num(c_hi),
                r.unit,
                num(step)
            ))
        }
        None => {
            let steps = [f32_step(lo), f32_step(hi)];
            let worst = match steps {
                [Some(a), Some(b)] => Some(a.max(b) * p.scale.abs()),
                _ => None,
            };
            match worst {
                Some(step) if fine(step) => None,
                Some(step) => Some(format!(
                    "{need}; type = \"f32\" with scale = {} steps by {} {} at the ends of the range: use a scale near 1",
                    num(p.scale),
                    num(step),
                    r.unit
                )),
                None => Some(format!(
                    "{need}; with scale = {} the raw value {:.3e} is beyond any f32: use a scale near 1",
                    num(p.scale),
                    if lo.abs() > hi.abs() { lo } else { hi }
                )),
            }
        }
    }
}

/// Every cross-check, on settings whose sections passed their own checks.
pub(crate) fn check(s: &Settings, issues: &mut Issues) {
    let Ok(placed) = s.plc.map.placed() else {
        return; // the map's own error is already reported
    };
    for r in output_ranges(s) {
        if !(r.low.is_finite() && r.high.is_finite()) {
            continue; // the limits' own checks report it
        }
        let Some(p) = placed.iter().find(|p| p.signal == r.signal) else {
            continue;
        };
        if let Some(problem) = encoding_problem(p, &r) {
            issues.push(format!("plc.map.{}.scale", r.signal.name()), problem);
        }
    }
    let id = u32::from(s.plc.crane_id_address);
    let unit = s.plc.map.unit_id;
    for p in &placed {
        let holding = p.kind == RegisterKind::Holding && p.unit_id == unit;
        if holding && u32::from(p.address) <= id && id <= p.last() {
            issues.push(
                "plc.crane_id_address",
                format!(
                    "{id} is a register of plc.map.{} (holding {}..={} on unit {unit}): the crane id needs a holding register of its own",
                    p.signal.name(),
                    p.address,
                    p.last()
                ),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plc::SignalSpec;

    fn with_command(spec: SignalSpec) -> Settings {
        let mut s = Settings::default();
        *s.plc.map.spec_mut(Signal::AccelerationCommand) = Some(spec);
        s
    }

    fn issues(s: &Settings) -> Vec<String> {
        let mut i = Issues::default();
        check(s, &mut i);
        i.list.iter().map(ToString::to_string).collect()
    }

    #[test]
    fn the_default_settings_pass() {
        assert_eq!(issues(&Settings::default()), Vec::<String>::new());
    }

    #[test]
    fn command_encodings_that_cannot_carry_the_limit_are_refused() {
        let f32_tiny = SignalSpec {
            scale: 1e-300,
            ..SignalSpec::holding_f32(100)
        };
        let i16_small = SignalSpec {
            value_type: Some(ValueType::I16),
            scale: 0.00001,
            ..SignalSpec::holding_f32(100)
        };
        let i16_coarse = SignalSpec {
            value_type: Some(ValueType::I16),
            scale: 0.01,
            ..SignalSpec::holding_f32(100)
        };
        for spec in [f32_tiny, i16_small, i16_coarse] {
            let found = issues(&with_command(spec.clone()));
            assert_eq!(found.len(), 1, "{spec:?}: {found:?}");
            assert!(
                found[0].starts_with("plc.map.acceleration_command.scale: must carry -1 .. 1"),
                "{found:?}"
            );
        }
        // What fits +-1 m/s^2 (the default limit): i16 at 1e-3 (+-32.767), i32 at 1e-6,
        // f32 unscaled or at 1e-3.
        for (t, scale) in [
            (ValueType::I16, 0.001),
            (ValueType::I32, 1e-6),
            (ValueType::F32, 1.0),
            (ValueType::F32, 0.001),
        ] {
            let spec = SignalSpec {
                value_type: Some(t),
                scale,
                ..SignalSpec::holding_f32(100)
            };
            assert_eq!(
                issues(&with_command(spec)),
                Vec::<String>::new(),
                "{t:?} {scale}"
            );
        }
        // u16 with an offset that centres the range: raw 0..65535 is -32.768..32.767.
        let spec = SignalSpec {
            value_type: Some(ValueType::U16),
            scale: 0.001,
            offset: -32.768,
            ..SignalSpec::holding_f32(100)
        };
        assert_eq!(issues(&with_command(spec)), Vec::<String>::new());
        // u16 without the offset cannot carry a negative command.
        let spec = SignalSpec {
            value_type: Some(ValueType::U16),
            scale: 0.001,
            ..SignalSpec::holding_f32(100)
        };
        assert_eq!(issues(&with_command(spec)).len(), 1);
    }

    #[test]
    fn the_crane_id_register_must_be_a_register_of_its_own() {
        for (address, signal) in [
            (100, "acceleration_command"),
            (101, "acceleration_command"),
            (107, "status_word"),
            (12, "plc_heartbeat"),
        ] {
            let mut s = Settings::default();
            s.plc.crane_id_address = address;
            let found = issues(&s);
            assert_eq!(found.len(), 1, "{address}: {found:?}");
            assert!(
                found[0].starts_with(&format!(
                    "plc.crane_id_address: {address} is a register of plc.map.{signal}"
                )),
                "{found:?}"
            );
        }
        let mut s = Settings::default();
        s.plc.crane_id_address = 22;
        assert!(issues(&s).is_empty());
    }
}
