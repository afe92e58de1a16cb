//! Target refusals as events: a refused positioning target (status bit 10) is counted
//! (`antisway_target_refusals_total{reason}`) and logged (rate-limited by the publisher)
//! once per refusal, not once per cycle: a new refusal is the start of one, or a refused
//! target that changed. Pure.

use serde::Serialize;

/// Why a target was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RefusalReason {
    /// +-infinity in the target register (NaN means "no target" and is no refusal).
    NonFinite,
    /// Outside `controller.positioning.travel_min..=travel_max`.
    OutsideTravel,
    /// Within the travel, but no sway-free plan exists from the present state.
    Unsolvable,
}

impl RefusalReason {
    /// Every reason, in label order (the metric pre-declares each).
    pub const ALL: [RefusalReason; 3] = [Self::NonFinite, Self::OutsideTravel, Self::Unsolvable];

    /// The `reason` label.
    pub const fn label(self) -> &'static str {
        match self {
            Self::NonFinite => "non_finite",
            Self::OutsideTravel => "outside_travel",
            Self::Unsolvable => "unsolvable",
        }
    }
}

/// One refusal: why, and the target as read [m] (infinite for a non-finite one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetRefusal {
    pub reason: RefusalReason,
    pub target: f64,
}

/// Turns the per-cycle refusal state into refusal events.
#[derive(Debug, Clone)]
pub struct RefusalWatch {
    travel: (f64, f64),
    /// The refusal in force, if any.
    current: Option<TargetRefusal>,
}

impl RefusalWatch {
    /// `travel_min`, `travel_max`: `controller.positioning.travel_*` [m].
    pub fn new(travel_min: f64, travel_max: f64) -> Self {
        Self {
            travel: (travel_min, travel_max),
            current: None,
        }
    }

    /// This cycle: the target as read (`None`: no target or NaN), whether the validator
    /// refused it (non-finite) and whether the controller did (status bit 10). Returns the
    /// refusal when a new one starts.
    pub fn observe(
        &mut self,
        target: Option<f64>,
        refused_non_finite: bool,
        refused_by_controller: bool,
    ) -> Option<TargetRefusal> {
        let now = match target {
            Some(t) if refused_non_finite => Some(TargetRefusal {
                reason: RefusalReason::NonFinite,
                target: t,
            }),
            Some(t) if refused_by_controller => Some(TargetRefusal {
                reason: if t >= self.travel.0 && t <= self.travel.1 {
                    RefusalReason::Unsolvable
                } else {
                    RefusalReason::OutsideTravel
                },
                target: t,
            }),
            _ => None,
        };
        let new = match (self.current, now) {
            (Some(c), Some(n)) => {
                (c.reason != n.reason || c.target.to_bits() != n.target.to_bits()).then_some(n)
            }
            (None, n) => n,
            (Some(_), None) => None,
        };
        self.current = now;
        new
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_is_one_event_until_the_target_changes() {
        let mut w = RefusalWatch::new(-50.0, 250.0);
        assert_eq!(w.observe(Some(40.0), false, false), None);
        let r = w.observe(Some(400.0), false, true).unwrap();
        assert_eq!(r.reason, RefusalReason::OutsideTravel);
        for _ in 0..100 {
            assert_eq!(w.observe(Some(400.0), false, true), None);
        }
        let r = w.observe(Some(f64::INFINITY), true, false).unwrap();
        assert_eq!(r.reason, RefusalReason::NonFinite);
        assert_eq!(w.observe(Some(f64::INFINITY), true, false), None);
        assert_eq!(
            w.observe(Some(f64::NEG_INFINITY), true, false)
                .map(|r| r.reason),
            Some(RefusalReason::NonFinite)
        );
        assert_eq!(
            w.observe(Some(30.0), false, true).map(|r| r.reason),
            Some(RefusalReason::Unsolvable)
        );
        assert_eq!(w.observe(None, false, false), None);
        assert!(
            w.observe(Some(30.0), false, true).is_some(),
            "refused again"
        );
    }
}
