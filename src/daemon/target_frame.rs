//! Whose coordinates a positioning target is in, once the position reading's coordinates
//! have moved under it. Pure: one call per validated read.
//!
//! The consistency check tells when the trolley-position reading stepped by more than the
//! velocity explains and stayed there (`ConsistencyMonitor::take_coordinate_shift`): a
//! re-homed encoder, or a lie of the reading. The operator's path follows the reading's
//! coordinates, which is right for the daemon's own path. A positioning target is the
//! PLC's, and which coordinates it is in cannot be told: a PLC that re-homed its encoder
//! gives it in the new ones, a lying reading leaves it in the old. Replanned toward it in
//! the reading's coordinates, a +50 m lie held 15 s mid-move drove the true trolley 20 m
//! backwards, past where the move began.
//!
//! So while the coordinates have moved since the target was given, the daemon does not
//! drive: the fault is held (FAULT `inconsistent_input` on the trolley position, the PLC
//! drives its own positioning move) until the reading is back in the target's
//! coordinates (a lie released), or the PLC gives another target or withdraws the request
//! (a target given after the move is in the reading's coordinates).

/// A target change larger than this [m] is a new target.
pub const TARGET_CHANGE: f64 = 1e-3;
/// Coordinates within this [m] of the target's count as the target's (the consistency
/// check's position tolerance).
pub const SAME_FRAME: f64 = super::consistency::POSITION_TOLERANCE;

/// See the module docs.
#[derive(Debug, Clone, Copy, Default)]
pub struct TargetFrame {
    /// The positioning target in force, and how far the reading's coordinates have moved
    /// since it was given [m].
    target: Option<f64>,
    moved: f64,
}

impl TargetFrame {
    /// One read: the positioning target (`None`: no positioning request, or no target)
    /// and the coordinate shift the consistency check found on this read. Returns whether
    /// the daemon must not drive toward the target (the coordinates moved under it).
    pub fn observe(&mut self, target: Option<f64>, shift: f64) -> bool {
        let Some(t) = target.filter(|t| t.is_finite()) else {
            *self = Self::default();
            return false;
        };
        match self.target {
            Some(t0) if (t - t0).abs() <= TARGET_CHANGE => {
                if shift.is_finite() {
                    self.moved += shift;
                }
            }
            // A new target is given in the coordinates of the moment.
            _ => {
                *self = Self {
                    target: Some(t),
                    moved: 0.0,
                }
            }
        }
        self.moved.abs() > SAME_FRAME
    }

    /// How far the reading's coordinates have moved under the target in force [m].
    pub fn moved(&self) -> f64 {
        self.moved
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lie_and_its_release_hold_the_target_only_while_the_lie_lasts() {
        let mut f = TargetFrame::default();
        assert!(!f.observe(Some(40.0), 0.0));
        assert!(f.observe(Some(40.0), 50.0));
        assert!(f.observe(Some(40.0), 0.0));
        // released: the reading is back in the target's coordinates
        assert!(!f.observe(Some(40.0), -50.0));
        assert!(f.moved().abs() <= 1e-9);
    }

    #[test]
    fn a_new_target_or_a_withdrawn_request_is_in_the_new_coordinates() {
        let mut f = TargetFrame::default();
        f.observe(Some(40.0), 0.0);
        assert!(f.observe(Some(40.0), 50.0));
        assert!(!f.observe(Some(90.0), 0.0), "a new target");
        assert!(f.observe(Some(90.0), -2.0));
        assert!(!f.observe(None, 0.0), "withdrawn");
        assert!(!f.observe(Some(90.0), 0.0), "requested again");
    }

    #[test]
    fn a_small_or_non_finite_shift_is_not_a_move_of_the_coordinates() {
        let mut f = TargetFrame::default();
        f.observe(Some(40.0), 0.0);
        assert!(!f.observe(Some(40.0), 0.5 * SAME_FRAME));
        assert!(!f.observe(Some(40.0), f64::NAN));
        assert!(!f.observe(Some(f64::INFINITY), 5.0));
    }
}
