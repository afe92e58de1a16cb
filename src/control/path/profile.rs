//! The obstacle profile under the trolley's travel: what the PLC's ship-profile system (or
//! a fixed quay profile in the settings) says the load may not go below.
//!
//! The travel is cut into bins of equal width. Each bin holds the **deepest rope length
//! allowed** there: the unstretched rope length at which the bottom of a load hanging
//! still, straight below the trolley, would touch the highest thing in the bin (a stack,
//! a hatch cover, the quay). The rope stretch under the load and the clearance are the
//! planner's to add: the PLC's number depends on the geometry only, not on the load.
//! A bin without data is NaN and makes every path over it refused.

use thiserror::Error;

/// Why a profile is unusable.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProfileError {
    #[error("profile geometry: {0}")]
    Geometry(&'static str),
    #[error("profile bin {bin} at x = {x:.2} m has no usable value ({value}): the ship-profile system gave no data there")]
    MissingBin { bin: usize, x: f64, value: f64 },
}

/// Bins of "deepest rope length allowed" along the trolley travel.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Trolley coordinate of the left edge of bin 0 [m].
    start: f64,
    /// Width of one bin [m].
    width: f64,
    /// Deepest rope length allowed, one per bin [m] (NaN: no data).
    deepest: Vec<f64>,
}

impl Profile {
    /// A profile of `deepest.len()` bins of `width` [m], the first starting at `start` [m].
    pub fn new(start: f64, width: f64, deepest: Vec<f64>) -> Result<Self, ProfileError> {
        if !start.is_finite() {
            return Err(ProfileError::Geometry(
                "the first bin's start must be finite",
            ));
        }
        if !(width.is_finite() && width > 0.0) {
            return Err(ProfileError::Geometry(
                "the bin width must be a finite number > 0",
            ));
        }
        if deepest.is_empty() {
            return Err(ProfileError::Geometry("a profile needs at least one bin"));
        }
        Ok(Self {
            start,
            width,
            deepest,
        })
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.deepest.len()
    }

    /// Whether the profile has no bins (never: [`Profile::new`] refuses it).
    pub fn is_empty(&self) -> bool {
        self.deepest.is_empty()
    }

    /// The bins' values [m].
    pub fn bins(&self) -> &[f64] {
        &self.deepest
    }

    /// Left edge of bin 0 [m].
    pub fn start(&self) -> f64 {
        self.start
    }

    /// Bin width [m].
    pub fn width(&self) -> f64 {
        self.width
    }

    /// Right edge of the last bin [m].
    pub fn end(&self) -> f64 {
        self.start + self.width * self.deepest.len() as f64
    }

    /// The first bin whose value is not a finite positive length, if any.
    pub fn check(&self) -> Result<(), ProfileError> {
        match self
            .deepest
            .iter()
            .position(|v| !(v.is_finite() && *v > 0.0))
        {
            Some(bin) => Err(ProfileError::MissingBin {
                bin,
                x: self.start + self.width * bin as f64,
                value: self.deepest[bin],
            }),
            None => Ok(()),
        }
    }

    /// Indices of the bins that overlap `[lo, hi]`, clamped to the profile (a span beyond
    /// an end gives the end bin; the planner refuses paths that leave the profile, since
    /// nothing is known of what stands there).
    pub fn bins_over(&self, lo: f64, hi: f64) -> std::ops::RangeInclusive<usize> {
        let n = self.deepest.len();
        let index = |x: f64| -> usize {
            let i = ((x - self.start) / self.width).floor();
            if i.is_nan() || i < 0.0 {
                0
            } else {
                (i as usize).min(n - 1)
            }
        };
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        index(a)..=index(b)
    }

    /// The deepest rope length allowed anywhere over `[lo, hi]` [m]: the smallest bin value
    /// (NaN if a bin there has no data).
    pub fn deepest_over(&self, lo: f64, hi: f64) -> f64 {
        let mut least = f64::INFINITY;
        for i in self.bins_over(lo, hi) {
            let v = self.deepest[i];
            if !(v.is_finite() && v > 0.0) {
                return f64::NAN;
            }
            least = least.min(v);
        }
        least
    }

    /// Bin `i`'s span `[left, right)` [m].
    pub fn bin_span(&self, i: usize) -> (f64, f64) {
        let l = self.start + self.width * i as f64;
        (l, l + self.width)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_map_to_bins_and_the_deepest_is_the_least() {
        let p = Profile::new(-10.0, 2.0, vec![30.0, 25.0, 12.0, 28.0, 30.0]).unwrap();
        assert_eq!(p.end(), 0.0);
        assert_eq!(p.bins_over(-9.5, -8.5), 0..=0);
        assert_eq!(p.bins_over(-7.9, -4.1), 1..=2);
        assert_eq!(p.deepest_over(-7.9, -4.1), 12.0);
        // Beyond the ends the end bins continue.
        assert_eq!(p.bins_over(-50.0, -40.0), 0..=0);
        assert_eq!(p.bins_over(40.0, 50.0), 4..=4);
        assert_eq!(p.deepest_over(-50.0, 50.0), 12.0);
    }

    #[test]
    fn a_bin_without_data_is_named_and_poisons_the_spans_over_it() {
        let p = Profile::new(0.0, 1.0, vec![30.0, f64::NAN, 30.0]).unwrap();
        match p.check() {
            Err(ProfileError::MissingBin { bin: 1, .. }) => {}
            other => panic!("{other:?}"),
        }
        assert!(p.deepest_over(0.5, 1.5).is_nan());
        assert_eq!(p.deepest_over(2.1, 2.9), 30.0);
        assert!(Profile::new(0.0, 0.0, vec![1.0]).is_err());
        assert!(Profile::new(0.0, 1.0, vec![]).is_err());
    }
}
