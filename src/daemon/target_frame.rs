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
//! So while the coordinates have moved under a running move toward the target, the daemon does not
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
    /// One read's positioning target (`None`: no positioning request, or no target): a
    /// new target, or none, starts afresh in the coordinates of the moment.
    pub fn observe(&mut self, target: Option<f64>) {
        match (target.filter(|t| t.is_finite()), self.target) {
            (Some(t), Some(t0)) if (t - t0).abs() <= TARGET_CHANGE => {}
            (t, _) => {
                *self = Self {
                    target: t,
                    moved: 0.0,
                }
            }
        }
    }

    /// Whether a coordinate shift found now is the frame's to hold: a target is in force
    /// and a planned move toward it runs (`running`), or the frame already holds one.
    pub fn takes(&self, running: bool) -> bool {
        self.target.is_some() && (running || self.holding())
    }

    /// A coordinate shift [m] under the target in force.
    pub fn add(&mut self, shift: f64) {
        if self.target.is_some() && shift.is_finite() {
            self.moved += shift;
        }
    }

    /// Whether the coordinates have moved under the target in force: the daemon must not
    /// drive toward it.
    pub fn holding(&self) -> bool {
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

    /// `observe`, then a shift taken while a move runs.
    fn read(f: &mut TargetFrame, target: Option<f64>, shift: f64, running: bool) -> bool {
        f.observe(target);
        if shift != 0.0 && f.takes(running) {
            f.add(shift);
        }
        f.holding()
    }

    #[test]
    fn a_lie_and_its_release_under_a_move_hold_only_while_the_lie_lasts() {
        let mut f = TargetFrame::default();
        assert!(!read(&mut f, Some(40.0), 0.0, true));
        assert!(read(&mut f, Some(40.0), 50.0, true));
        assert!(read(&mut f, Some(40.0), 0.0, false));
        // released after the move's time was over: still the frame's to take back
        assert!(!read(&mut f, Some(40.0), -50.0, false));
        assert!(f.moved().abs() <= 1e-9);
    }

    #[test]
    fn a_shift_at_rest_is_not_held() {
        let mut f = TargetFrame::default();
        assert!(!read(&mut f, Some(40.0), 50.0, false));
        assert!(!read(&mut f, None, 50.0, true), "no target");
    }

    #[test]
    fn a_new_target_or_a_withdrawn_request_is_in_the_new_coordinates() {
        let mut f = TargetFrame::default();
        read(&mut f, Some(40.0), 0.0, true);
        assert!(read(&mut f, Some(40.0), 50.0, true));
        assert!(!read(&mut f, Some(90.0), 0.0, true), "a new target");
        assert!(read(&mut f, Some(90.0), -2.0, true));
        assert!(!read(&mut f, None, 0.0, true), "withdrawn");
        assert!(!read(&mut f, Some(90.0), 0.0, true), "requested again");
    }

    #[test]
    fn a_small_or_non_finite_shift_is_not_a_move_of_the_coordinates() {
        let mut f = TargetFrame::default();
        read(&mut f, Some(40.0), 0.0, true);
        assert!(!read(&mut f, Some(40.0), 0.5 * SAME_FRAME, true));
        assert!(!read(&mut f, Some(40.0), f64::NAN, true));
        assert!(!read(&mut f, Some(f64::INFINITY), 5.0, true));
    }
}
