//! Is a predicted load clear of the profile? The planner's check, and the monitor's every
//! cycle.
//!
//! The load is a box of `path.load_width` hanging below the trolley. Horizontally it sits
//! at the trolley plus the sway's offset (the pendulum length times the angle), widened on
//! each side by `path.sway_allowance`. Vertically its bottom is where the profile's numbers
//! put it: the cables' vertical extent sqrt(lo^2 - c^2) (c: half the difference of the
//! sheave spacings) plus the rope stretch under the load, plus the dip of its lower corner
//! when it turns with the sway (half the width times the angle). A bin over which it hangs
//! must leave `path.clearance` + `path.height_allowance` below that.
//!
//! The bins under the load at the start and at the target (its **columns**) are where it is
//! picked up and landed: they are not obstacles while the load hangs over that column
//! (its centre, the sway included, within [`COLUMN_TOLERANCE`] of the column's position):
//! there the load is above the surface it stands on, not beside it. Everything else, the
//! bins beside the columns included, always is, so a load off its column by up to the
//! tolerance is still kept clear of whatever is next to it.

use super::profile::Profile;
use super::settings::PathSettings;
use crate::model::CraneParams;

/// How far the load may be from a column's position and still be over it [m].
pub const COLUMN_TOLERANCE: f64 = 0.3;

/// The load's geometry as the check needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadGeometry {
    /// Half the load's width [m].
    pub half_width: f64,
    /// Half the difference of the trolley and spreader sheave spacings, (d - w) / 2 [m].
    pub c: f64,
    /// Static rope stretch under the load [m] (vertical, per Eq. 22's spring: m g / 2k).
    pub stretch: f64,
    /// Spreader sheaves to the payload's centre of mass [m] (the pendulum's extra length).
    pub r: f64,
}

impl LoadGeometry {
    /// The load of `mass` [kg] on the crane `params`.
    pub fn new(params: &CraneParams, settings: &PathSettings, mass: f64) -> Self {
        Self {
            half_width: 0.5 * settings.load_width,
            c: 0.5 * (params.d - params.w).abs(),
            stretch: 0.5 * mass.max(0.0) * params.g / params.k,
            r: params.r,
        }
    }

    /// The cables' vertical extent at unstretched length `lo` [m].
    pub fn drop(&self, lo: f64) -> f64 {
        (lo * lo - self.c * self.c).max(0.0).sqrt()
    }

    /// Horizontal offset of the load from the trolley at sway angle `phi` [rad] and rope
    /// length `lo` [m].
    pub fn offset(&self, lo: f64, phi: f64) -> f64 {
        self.pendulum(lo) * phi.sin()
    }

    /// The pendulum's length at rope length `lo` [m]: trolley sheaves to the payload's
    /// centre of mass, the rope's drop, its stretch and the spreader's part.
    pub fn pendulum(&self, lo: f64) -> f64 {
        self.drop(lo) + self.stretch + self.r
    }
}

/// Where the load is picked up and landed: the trolley positions and the bins under the
/// load there.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    pub start: f64,
    pub target: f64,
    start_bins: std::ops::RangeInclusive<usize>,
    target_bins: std::ops::RangeInclusive<usize>,
    /// The least deepest-allowed value under each column [m]: its surface.
    start_floor: f64,
    target_floor: f64,
}

impl Columns {
    pub fn new(profile: &Profile, geometry: &LoadGeometry, start: f64, target: f64) -> Self {
        let hw = geometry.half_width;
        let start_bins = profile.bins_over(start - hw, start + hw);
        let target_bins = profile.bins_over(target - hw, target + hw);
        let floor = |r: &std::ops::RangeInclusive<usize>| {
            r.clone()
                .map(|i| profile.bins()[i])
                .fold(f64::INFINITY, f64::min)
        };
        Self {
            start,
            target,
            start_floor: floor(&start_bins),
            target_floor: floor(&target_bins),
            start_bins,
            target_bins,
        }
    }

    /// The least deepest-allowed value under the target column [m].
    pub fn target_floor(&self, _profile: &Profile) -> f64 {
        self.target_floor
    }
}

/// The least margin [m] (negative: a violation) of a load hanging from the trolley at `x`
/// [m] with model sway `phi` [rad] on rope length `lo` [m], over every bin it hangs over.
/// `allowance`: the horizontal margin each side [m] (`path.sway_allowance`, or 0 for a
/// rigid load). `vertical`: the clearance plus the height allowance [m]. Bins without data
/// give NaN, which no caller takes for clear.
#[allow(clippy::too_many_arguments)]
pub fn margin(
    profile: &Profile,
    geometry: &LoadGeometry,
    columns: &Columns,
    x: f64,
    phi: f64,
    lo: f64,
    allowance: f64,
    vertical: f64,
) -> f64 {
    let centre = x + geometry.offset(lo, phi);
    let half = geometry.half_width + allowance;
    let bottom = geometry.drop(lo) + geometry.stretch + geometry.half_width * phi.abs();
    let at_start = (centre - columns.start).abs() <= COLUMN_TOLERANCE;
    let at_target = (centre - columns.target).abs() <= COLUMN_TOLERANCE;
    let mut least = f64::INFINITY;
    for i in profile.bins_over(centre - half, centre + half) {
        let d = profile.bins()[i];
        // Over a column: its own bins, and bins beside it no higher than its surface (the
        // support's edge in the next bin), are what the load stands on, not obstacles.
        if (at_start && (columns.start_bins.contains(&i) || d >= columns.start_floor))
            || (at_target && (columns.target_bins.contains(&i) || d >= columns.target_floor))
        {
            continue;
        }
        if !(d.is_finite() && d > 0.0) {
            return f64::NAN;
        }
        least = least.min(geometry.drop(d) - bottom - vertical);
    }
    least
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (Profile, LoadGeometry) {
        // A 30 m deep hold with a stack allowing 18 m in the middle (bins 10-11).
        let mut bins = vec![30.0; 20];
        bins[10] = 18.0;
        bins[11] = 18.0;
        let p = Profile::new(0.0, 1.0, bins).unwrap();
        let g = LoadGeometry::new(&CraneParams::default(), &PathSettings::default(), 40_000.0);
        (p, g)
    }

    #[test]
    fn the_margin_is_the_height_above_the_highest_bin_under_the_swung_load() {
        let (p, g) = setup();
        let cols = Columns::new(&p, &g, 2.0, 18.0);
        // 40 t on 1e6 N/m cables: 0.196 m stretch.
        assert!((g.stretch - 0.1962).abs() < 1e-4);
        // Hanging still at x = 5 m over the 30 m floor, rope 20 m: 10 m less the stretch.
        let m = margin(&p, &g, &cols, 5.0, 0.0, 20.0, 0.2, 0.6);
        let want = g.drop(30.0) - g.drop(20.0) - g.stretch - 0.6;
        assert!((m - want).abs() < 1e-12, "{m} {want}");
        // Over the stack: 2 m less.
        let m = margin(&p, &g, &cols, 10.5, 0.0, 16.0, 0.2, 0.6);
        let want = g.drop(18.0) - g.drop(16.0) - g.stretch - 0.6;
        assert!((m - want).abs() < 1e-12);
        // At x = 8 m the load (1.22 + 0.2 m each side) does not reach bin 10; swung by
        // 0.05 rad (about 1 m) it does.
        assert!(margin(&p, &g, &cols, 8.0, 0.0, 16.0, 0.2, 0.6) > 10.0);
        assert!(margin(&p, &g, &cols, 8.0, 0.05, 16.0, 0.2, 0.6) < 2.0);
    }

    #[test]
    fn the_columns_are_not_obstacles_only_while_the_trolley_stands_at_them() {
        let (p, g) = setup();
        // Landing on the stack at 10.5 m, rope at its floor.
        let cols = Columns::new(&p, &g, 2.0, 10.5);
        assert!(margin(&p, &g, &cols, 10.5, 0.0, 17.8, 0.0, 0.6) > 0.0);
        // 0.4 m beside the column the stack is an obstacle again.
        assert!(margin(&p, &g, &cols, 10.9, 0.0, 17.8, 0.0, 0.6) < 0.0);
        assert_eq!(cols.target_floor(&p), 18.0);
    }
}
