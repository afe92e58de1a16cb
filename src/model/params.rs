//! Crane parameters (the symbols of docs/model.md) with validation.

use serde::{Deserialize, Serialize};

use super::error::{positive, ModelError};

/// Radius of gyration of a uniform block with a 40-ft container's cross-section
/// (2.44 m wide, 2.59 m high): sqrt((2.44^2 + 2.59^2) / 12) = 1.027201 m.
/// The paper does not give J; docs/model.md gives the default and why.
pub const DEFAULT_GYRATION_RADIUS: f64 = 1.027_200_889_148_109_5;

/// Geometry, cable stiffness and gravity of one crane. The suspended mass and the cable
/// length are not here: they change every cycle and are passed separately.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CraneParams {
    /// Distance between the two trolley sheaves [m].
    pub d: f64,
    /// Distance between the two spreader sheaves [m].
    pub w: f64,
    /// Vertical distance from the spreader sheave line down to the payload centre of mass [m].
    pub r: f64,
    /// Stiffness of ONE equivalent hoist cable [N/m].
    pub k: f64,
    /// Payload radius of gyration in the sway plane [m]: J = m * gyration_radius^2.
    pub gyration_radius: f64,
    /// Gravitational acceleration [m/s^2].
    pub g: f64,
}

impl Default for CraneParams {
    /// The crane of the paper: d = 2.85 m, w = 1.83 m, R = 3.5 m, k = 1e6 N/m.
    fn default() -> Self {
        Self {
            d: 2.85,
            w: 1.83,
            r: 3.5,
            k: 1.0e6,
            gyration_radius: DEFAULT_GYRATION_RADIUS,
            g: 9.81,
        }
    }
}

impl CraneParams {
    /// Checks every parameter; returns the parameters unchanged when they are usable.
    pub fn validated(self) -> Result<Self, ModelError> {
        positive("d", self.d)?;
        positive("w", self.w)?;
        positive("r", self.r)?;
        positive("k", self.k)?;
        positive("gyration_radius", self.gyration_radius)?;
        positive("g", self.g)?;
        if self.d <= self.w {
            return Err(ModelError::SheavesNotTrapezoid {
                d: self.d,
                w: self.w,
            });
        }
        Ok(self)
    }

    /// The reeving trapezoid parameter a = (d - w) / w.
    pub fn a(&self) -> f64 {
        (self.d - self.w) / self.w
    }

    /// Payload moment of inertia about its centre of mass [kg m^2] for mass `m` [kg].
    pub fn inertia(&self, m: f64) -> f64 {
        m * self.gyration_radius * self.gyration_radius
    }

    /// The shortest cable length the formulas accept: a * R [m].
    pub fn min_cable_length(&self) -> f64 {
        self.a() * self.r
    }

    /// Checks an operating point (cable length `lo` [m], mass `m` [kg]) against these
    /// parameters.
    pub fn check_operating_point(&self, lo: f64, m: f64) -> Result<(), ModelError> {
        positive("cable length", lo)?;
        positive("mass", m)?;
        let min = self.min_cable_length();
        if lo <= min {
            return Err(ModelError::CableTooShort { lo, min });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_crane_is_valid_and_a_matches_the_paper() {
        let p = CraneParams::default().validated().unwrap();
        assert!((p.a() - 0.5574).abs() < 1e-4, "a = {}", p.a());
        // J default: m (2.44^2 + 2.59^2) / 12
        let j = p.inertia(1.0);
        assert!((j - (2.44f64.powi(2) + 2.59f64.powi(2)) / 12.0).abs() < 1e-6);
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = CraneParams {
            k: -1.0,
            ..CraneParams::default()
        }
        .validated()
        .unwrap_err();
        assert!(e.to_string().contains('k'), "{e}");
        let p = CraneParams {
            w: 3.0,
            ..CraneParams::default()
        };
        assert!(matches!(
            p.validated(),
            Err(ModelError::SheavesNotTrapezoid { .. })
        ));
        let p = CraneParams::default();
        assert!(matches!(
            p.check_operating_point(1.0, 3e4),
            Err(ModelError::CableTooShort { .. })
        ));
        assert!(matches!(
            p.check_operating_point(20.0, 0.0),
            Err(ModelError::NotPositive { .. })
        ));
        assert!(matches!(
            p.check_operating_point(f64::NAN, 1.0),
            Err(ModelError::NotFinite { .. })
        ));
    }
}
