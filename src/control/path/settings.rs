//! `[path]`: what path mode keeps from the profile, how it lands, and what the hoist can do.

use serde::{Deserialize, Serialize};

use crate::control::settings::SettingError;

/// `[path]` settings. Every length in metres, every speed in m/s.
/// Where the daemon takes the obstacle profile from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ProfileSource {
    /// The PLC's block at `[plc.profile]` (a ship-profiling system), read every
    /// `profile_period_ms` while path mode is requested.
    #[default]
    Plc,
    /// `fixed_profile` below (a quay with a fixed layout); never stale.
    Fixed,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PathSettings {
    /// Least distance kept between the load and the profile [m], in [0.1, 5].
    pub clearance: f64,
    /// Hoist speed limit over the last `landing_height` of a lowering [m/s], in (0, 1].
    pub landing_speed: f64,
    /// Rope length run at the landing speed before the target [m], in [0, 5].
    pub landing_height: f64,
    /// Width of the load in the sway plane: spreader or container, the wider [m], in
    /// (0, 20].
    pub load_width: f64,
    /// Horizontal margin on each side, beyond the load's width and its predicted sway,
    /// for what the model does not predict (feedback, gusts, model error) [m], in [0, 5].
    pub sway_allowance: f64,
    /// Vertical margin beyond the clearance for the hoist's tracking of its plan [m], in
    /// [0, 2].
    pub height_allowance: f64,
    /// How far in time the crane may run ahead of or behind the plan [s], in [0, 2]: the
    /// check widens the load by the trolley's speed and deepens it by the hoist's speed
    /// times this. The controller solves its own moves and the hoist drive follows its
    /// own ramps, so the plan's timing is a prediction.
    pub timing_allowance: f64,
    /// Hoist speed with no load on the spreader [m/s], in (0, 10].
    pub hoist_speed_empty: f64,
    /// Hoist speed with the rated load [m/s], in (0, hoist_speed_empty].
    pub hoist_speed_rated: f64,
    /// The rated load [kg], > 0: between empty and rated the hoist keeps its power, the
    /// speed falls as 1 / mass (the constant-power range of a hoist drive).
    pub rated_mass: f64,
    /// Hoist acceleration and deceleration [m/s^2], in (0, 5].
    pub hoist_acceleration: f64,
    /// Trolley coordinate of the left edge of the profile's first bin [m].
    pub profile_start: f64,
    /// Width of one profile bin [m], in [0.25, 10].
    pub bin_width: f64,
    /// Number of profile bins, in [1, 256].
    pub bins: usize,
    /// `plc` or `fixed`.
    pub profile_source: ProfileSource,
    /// With `profile_source = "fixed"`: `bins` values, the deepest rope length allowed
    /// over each bin [m], each finite and > 0.
    pub fixed_profile: Vec<f64>,
    /// How often the daemon reads the PLC's profile while path mode is requested [ms], in
    /// [10, 10000].
    pub profile_period_ms: f64,
    /// A PLC profile older than this refuses path mode (and stops a running move) [ms], in
    /// [profile_period_ms, 60000].
    pub profile_ttl_ms: f64,
    /// The hoist's authority envelope, length: a path move whose measured rope is further
    /// than this from the plan's (now, or 0.1 s ahead at its speed deviation) is not
    /// written, FAULT `authority_exceeded` [m], in (0, 1] and at most `clearance` (a rope
    /// that far off the plan may already be in the clearance).
    pub hoist_envelope_length: f64,
    /// The hoist's authority envelope, speed: the same for the rate of that deviation
    /// [m/s], in (0, 1].
    pub hoist_envelope_speed: f64,
}

/// `path.hoist_envelope_length` [m]: see docs/safety.md ("The hoist's envelope") for how
/// it is sized on good data.
pub const DEFAULT_HOIST_ENVELOPE_LENGTH: f64 = 0.4;
/// `path.hoist_envelope_speed` [m/s].
pub const DEFAULT_HOIST_ENVELOPE_SPEED: f64 = 0.5;

impl Default for PathSettings {
    fn default() -> Self {
        Self {
            clearance: 0.5,
            landing_speed: 0.3,
            landing_height: 1.0,
            load_width: 2.44,
            sway_allowance: 0.2,
            height_allowance: 0.25,
            timing_allowance: 0.3,
            hoist_speed_empty: 3.0,
            hoist_speed_rated: 1.5,
            rated_mass: 65_000.0,
            hoist_acceleration: 1.0,
            profile_start: -5.0,
            bin_width: 1.5,
            bins: 40,
            profile_source: ProfileSource::Plc,
            fixed_profile: Vec::new(),
            profile_period_ms: 200.0,
            profile_ttl_ms: 1000.0,
            hoist_envelope_length: DEFAULT_HOIST_ENVELOPE_LENGTH,
            hoist_envelope_speed: DEFAULT_HOIST_ENVELOPE_SPEED,
        }
    }
}

impl PathSettings {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), SettingError> {
        let within = |key: &'static str, v: f64, lo: f64, hi: f64, open_lo: bool| {
            let ok = v.is_finite() && v <= hi && if open_lo { v > lo } else { v >= lo };
            if ok {
                Ok(())
            } else {
                Err(SettingError {
                    key,
                    requirement: "a finite number within the range its comment gives",
                    value: v.to_string(),
                })
            }
        };
        within("path.clearance", self.clearance, 0.1, 5.0, false)?;
        within("path.landing_speed", self.landing_speed, 0.0, 1.0, true)?;
        within("path.landing_height", self.landing_height, 0.0, 5.0, false)?;
        within("path.load_width", self.load_width, 0.0, 20.0, true)?;
        within("path.sway_allowance", self.sway_allowance, 0.0, 5.0, false)?;
        within(
            "path.height_allowance",
            self.height_allowance,
            0.0,
            2.0,
            false,
        )?;
        within(
            "path.hoist_speed_empty",
            self.hoist_speed_empty,
            0.0,
            10.0,
            true,
        )?;
        within(
            "path.hoist_speed_rated",
            self.hoist_speed_rated,
            0.0,
            self.hoist_speed_empty,
            true,
        )?;
        within("path.rated_mass", self.rated_mass, 0.0, 1e6, true)?;
        within(
            "path.hoist_acceleration",
            self.hoist_acceleration,
            0.0,
            5.0,
            true,
        )?;
        within("path.profile_start", self.profile_start, -1e4, 1e4, false)?;
        within("path.bin_width", self.bin_width, 0.25, 10.0, false)?;
        if !(1..=256).contains(&self.bins) {
            return Err(SettingError {
                key: "path.bins",
                requirement: "an integer in [1, 256]",
                value: self.bins.to_string(),
            });
        }
        within(
            "path.profile_period_ms",
            self.profile_period_ms,
            10.0,
            10_000.0,
            false,
        )?;
        within(
            "path.profile_ttl_ms",
            self.profile_ttl_ms,
            self.profile_period_ms,
            60_000.0,
            false,
        )?;
        within(
            "path.hoist_envelope_length",
            self.hoist_envelope_length,
            0.0,
            1.0_f64.min(self.clearance),
            true,
        )?;
        within(
            "path.hoist_envelope_speed",
            self.hoist_envelope_speed,
            0.0,
            1.0,
            true,
        )?;
        if self.profile_source == ProfileSource::Fixed {
            let bad = self
                .fixed_profile
                .iter()
                .find(|v| !(v.is_finite() && **v > 0.0));
            if self.fixed_profile.len() != self.bins || bad.is_some() {
                return Err(SettingError {
                    key: "path.fixed_profile",
                    requirement: "path.bins finite values > 0 with profile_source = \"fixed\"",
                    value: match bad {
                        Some(v) => v.to_string(),
                        None => format!("{} values", self.fixed_profile.len()),
                    },
                });
            }
        }
        Ok(())
    }

    /// The hoist's authority envelope.
    pub fn hoist_envelope(&self) -> super::hoist_authority::HoistEnvelope {
        super::hoist_authority::HoistEnvelope {
            length: self.hoist_envelope_length,
            speed: self.hoist_envelope_speed,
        }
    }

    /// The hoist speed limit with `mass` [kg] on the ropes [m/s]: the empty speed up to the
    /// mass at which the drive reaches its power, then falling as 1 / mass (the rated
    /// speed at the rated load).
    pub fn hoist_speed(&self, mass: f64) -> f64 {
        let m = if mass.is_finite() {
            mass.max(1.0)
        } else {
            self.rated_mass
        };
        (self.hoist_speed_rated * self.rated_mass / m).min(self.hoist_speed_empty)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hoist_keeps_its_power_between_empty_and_rated() {
        let s = PathSettings::default();
        assert_eq!(s.hoist_speed(0.0), 3.0);
        assert_eq!(s.hoist_speed(20_000.0), 3.0);
        assert!((s.hoist_speed(65_000.0) - 1.5).abs() < 1e-12);
        assert!((s.hoist_speed(80_000.0) - 1.21875).abs() < 1e-12);
        assert_eq!(s.hoist_speed(f64::NAN), 1.5);
    }

    #[test]
    fn a_bad_value_names_its_key() {
        assert!(PathSettings::default().validate().is_ok());
        let bad = PathSettings {
            clearance: 0.05,
            ..PathSettings::default()
        };
        assert_eq!(bad.validate().unwrap_err().key, "path.clearance");
        let bad = PathSettings {
            hoist_speed_rated: 4.0,
            ..PathSettings::default()
        };
        assert_eq!(bad.validate().unwrap_err().key, "path.hoist_speed_rated");
        let bad = PathSettings {
            bins: 0,
            ..PathSettings::default()
        };
        assert_eq!(bad.validate().unwrap_err().key, "path.bins");
        for (length, speed, key) in [
            (0.0, 0.3, "path.hoist_envelope_length"),
            (0.6, 0.3, "path.hoist_envelope_length"),
            (f64::NAN, 0.3, "path.hoist_envelope_length"),
            (0.25, 0.0, "path.hoist_envelope_speed"),
            (0.25, 1.5, "path.hoist_envelope_speed"),
        ] {
            let bad = PathSettings {
                hoist_envelope_length: length,
                hoist_envelope_speed: speed,
                ..PathSettings::default()
            };
            assert_eq!(bad.validate().unwrap_err().key, key, "{length} {speed}");
        }
    }
}
