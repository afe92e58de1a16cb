//! The score of one closed-loop run: its sway figures (residual sway, stop time, settling,
//! position error), computed from the recorded time series.
//!
//! Definitions (the issue's, made exact):
//! - the trolley *stops* at the first instant after its speed has fallen below
//!   `stop_speed` for good at which it is below a tenth of that, or passes through zero
//!   between two samples (so a trolley that decelerates
//!   to rest stops when it reaches rest, and one still making small corrections is not
//!   counted as travelling);
//! - the *reference* time is that stop, or the end of the gust if that is later; in a
//!   program without a trolley move (a gust with the trolley at rest) it is the end of the
//!   gust for every variant, whatever corrections the controller makes;
//! - *peak sway*: max |x - u| from the start of the first move to the stop;
//! - *residual sway*: max |x - u| from 5 s to 30 s after the reference time;
//! - *residual sway, fixed window*: the same from 5 s to 30 s after the operator's own
//!   motion ends (or the gust, if later): the same window for every variant;
//! - *settle time*: from the reference time until |x - u| stays within the settle band;
//! - *transfer time*: from the start of the first move to the stop;
//! - *final position error*: trolley position at the end of the run minus where the
//!   operator's own motion (its demand through an ideal drive) ends.

use serde::Serialize;

/// One recorded controller cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Time [s].
    pub t: f64,
    /// Trolley position [m] and velocity [m/s].
    pub trolley_position: f64,
    pub trolley_velocity: f64,
    /// Acceleration command sent to the drive [m/s^2].
    pub command: f64,
    /// The operator's demand [m/s^2].
    pub operator_acceleration: f64,
    /// Payload lateral offset x - u [m] (true).
    pub lateral_offset: f64,
    /// True sway angle [rad].
    pub sway_angle: f64,
    /// Sway angle the controller used (measured or estimated) [rad]; NaN without controller.
    pub sway_angle_used: f64,
    /// Sway frequency the controller used [Hz]; NaN without controller.
    pub frequency_hz: f64,
    /// Unstretched cable length [m].
    pub cable_length: f64,
    /// True suspended mass [kg].
    pub mass: f64,
    /// Where the operator's own motion puts the trolley [m].
    pub operator_position: f64,
}

/// The score of one run (lengths in metres, times in seconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Score {
    pub peak_sway: f64,
    pub residual_sway: f64,
    /// Residual sway in a window common to every variant: 5 s .. 30 s after the operator's
    /// own motion ends (or the gust ends, if later). A controller that keeps the trolley
    /// moving gets no extra decay time here.
    pub residual_sway_fixed_window: f64,
    /// `None`: still outside the band near the end of the run.
    pub settle_time: Option<f64>,
    pub transfer_time: f64,
    pub final_position_error: f64,
    /// Time the trolley stopped [s] (see the module doc).
    pub stop_time: f64,
    /// Reference time of the residual window [s].
    pub reference_time: f64,
    /// Largest |command| [m/s^2].
    pub max_command: f64,
    /// False when the run ended before reference + 30 s (the residual window is short).
    pub window_complete: bool,
    /// Duration of the operator's own moves (its rigid-body minimum: 19.33 s for 40 m at
    /// 3 m/s and 0.5 m/s^2) [s].
    pub operator_move_time: f64,
    /// Eq. 47 sway period at the stop (true mass, cable length then) [s].
    pub period_at_stop: f64,
    /// False when the operator moved (operator_move_time > 0) but the trolley never
    /// reached the stop speed: nothing was transferred, so nothing can meet the goal.
    pub moved: bool,
}

impl Score {
    /// The quay-crane tender goal of issue 3: residual sway (5 s .. 30 s after the stop)
    /// within `band` and a transfer no more than half a sway period above the operator's
    /// own (rigid-body minimum) move time.
    /// A trolley that never moved although the operator asked for a move meets nothing.
    pub fn meets_goal(&self, band: f64) -> bool {
        self.moved && self.residual_sway <= band && self.transfer_time <= self.transfer_bound()
    }

    /// The longest transfer the goal allows [s]: the operator's own (rigid-body minimum)
    /// move time plus half the sway period at the stop. Half a period is what an input
    /// shaper inherently adds; anything beyond it is time the anti-sway takes from the
    /// terminal's moves per hour.
    pub fn transfer_bound(&self) -> f64 {
        self.operator_move_time + 0.5 * self.period_at_stop
    }
}

/// How a positioning (target-mode) move ended, judged against its target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TargetScore {
    /// The target trolley position [m].
    pub target: f64,
    /// Trolley position at the end of the run minus the target [m].
    pub end_error: f64,
    /// Largest distance the trolley ran past the target in the direction of travel, from
    /// the start of the move on [m] (0 when it never passed it). A trolley that overshoots
    /// and comes back ends on target but has still swung the load over the next lane.
    pub overshoot: f64,
}

/// The target score of a positioning move that starts at `start` [s] towards `target`
/// [m], travelling in `direction` (+1 or -1).
pub fn target_score(samples: &[Sample], start: f64, direction: f64, target: f64) -> TargetScore {
    let overshoot = samples
        .iter()
        .filter(|s| s.t >= start)
        .map(|s| (s.trolley_position - target) * direction.signum())
        .fold(0.0, f64::max);
    TargetScore {
        target,
        end_error: samples
            .last()
            .map_or(f64::NAN, |s| s.trolley_position - target),
        overshoot,
    }
}

/// What the score needs besides the samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoreSpec {
    /// Start of the first trolley move [s] (0 when there is none).
    pub move_start: f64,
    /// End of the gust [s], if any.
    pub gust_end: Option<f64>,
    pub stop_speed: f64,
    pub settle_band: f64,
    /// Duration of the operator's own moves [s].
    pub operator_move_time: f64,
}

fn max_abs_offset(samples: &[Sample], from: f64, to: f64) -> f64 {
    samples
        .iter()
        .filter(|s| s.t >= from && s.t <= to)
        .map(|s| s.lateral_offset.abs())
        .fold(0.0, f64::max)
}

/// Computes the score of a run from its samples (in time order).
pub fn compute(samples: &[Sample], spec: &ScoreSpec) -> Score {
    let end = samples.last().map_or(0.0, |s| s.t);
    // Last sample still travelling at stop_speed or more.
    let last_fast = samples
        .iter()
        .rposition(|s| s.trolley_velocity.abs() >= spec.stop_speed);
    let stop_time = match last_fast {
        // No operator move (a disturbance case): the trolley's corrections are not a transfer.
        _ if spec.operator_move_time <= 0.0 => spec.move_start,
        None => spec.move_start,
        // Below a tenth, or the speed passing through zero between two samples (a trolley
        // braking at 0.5 m/s^2 changes speed by 5 mm/s per 10 ms sample and can step over
        // the tenth without ever being inside it).
        Some(i) => samples
            .get(i..)
            .unwrap_or(&[])
            .windows(2)
            .find(|w| {
                let (a, b) = (w[0].trolley_velocity, w[1].trolley_velocity);
                b.abs() < 0.1 * spec.stop_speed || (a * b < 0.0 && a.abs() < spec.stop_speed)
            })
            .map_or(end, |w| w[1].t),
    };
    let reference_time = spec.gust_end.map_or(stop_time, |g| stop_time.max(g));
    let peak_sway = max_abs_offset(samples, spec.move_start, stop_time);
    let operator_end = spec.move_start + spec.operator_move_time;
    let fixed_ref = spec.gust_end.map_or(operator_end, |g| operator_end.max(g));
    let residual_sway_fixed_window = max_abs_offset(samples, fixed_ref + 5.0, fixed_ref + 30.0);
    let residual_sway = max_abs_offset(samples, reference_time + 5.0, reference_time + 30.0);
    let last_out = samples
        .iter()
        .rposition(|s| s.t >= reference_time && s.lateral_offset.abs() > spec.settle_band);
    let settle_time = match last_out.and_then(|i| samples.get(i)) {
        None => Some(0.0),
        Some(s) if s.t > end - 2.0 => None,
        Some(s) => Some(s.t - reference_time),
    };
    let final_position_error = samples
        .last()
        .map_or(0.0, |s| s.trolley_position - s.operator_position);
    let max_command = samples.iter().map(|s| s.command.abs()).fold(0.0, f64::max);
    Score {
        peak_sway,
        residual_sway,
        residual_sway_fixed_window,
        settle_time,
        transfer_time: (stop_time - spec.move_start).max(0.0),
        final_position_error,
        stop_time,
        reference_time,
        max_command,
        window_complete: end >= reference_time + 30.0,
        operator_move_time: spec.operator_move_time,
        period_at_stop: f64::NAN,
        moved: spec.operator_move_time <= 0.0 || last_fast.is_some(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, v: f64, off: f64) -> Sample {
        Sample {
            t,
            trolley_position: 0.0,
            trolley_velocity: v,
            command: 0.0,
            operator_acceleration: 0.0,
            lateral_offset: off,
            sway_angle: 0.0,
            sway_angle_used: f64::NAN,
            frequency_hz: f64::NAN,
            cable_length: 25.0,
            mass: 5e4,
            operator_position: 0.0,
        }
    }

    #[test]
    fn target_overshoot_counts_only_past_the_target_in_the_direction_of_travel() {
        let mut s: Vec<Sample> = (0..5).map(|k| sample(f64::from(k), 0.0, 0.0)).collect();
        for (x, p) in s.iter_mut().zip([0.0, -30.0, -40.06, -39.9, -40.01]) {
            x.trolley_position = p;
        }
        let m = target_score(&s, 0.0, -1.0, -40.0);
        assert!((m.overshoot - 0.06).abs() < 1e-9, "{}", m.overshoot);
        assert!((m.end_error + 0.01).abs() < 1e-9, "{}", m.end_error);
        // Short of the target in the direction of travel is no overshoot.
        let m = target_score(&s, 0.0, 1.0, 40.0);
        assert_eq!(m.overshoot, 0.0);
    }

    #[test]
    fn windows_follow_the_definitions() {
        // Moves 1..10 s, then a sway of amplitude decaying 0.3 -> 0 over 60 s.
        let mut s = Vec::new();
        for k in 0..7000 {
            let t = k as f64 * 0.01;
            let v = if (1.0..10.0).contains(&t) { 1.0 } else { 0.0 };
            let amp = if t < 10.0 {
                0.5
            } else {
                0.3 * (1.0 - (t - 10.0) / 60.0)
            };
            s.push(sample(t, v, amp * (t * 0.8).sin()));
        }
        let m = compute(
            &s,
            &ScoreSpec {
                move_start: 1.0,
                gust_end: None,
                stop_speed: 0.05,
                settle_band: 0.05,
                operator_move_time: 9.0,
            },
        );
        assert!((m.stop_time - 10.0).abs() < 0.011, "{}", m.stop_time);
        assert!((m.transfer_time - 9.0).abs() < 0.011);
        assert!((m.peak_sway - 0.5).abs() < 0.01);
        // residual window 15..40 s: largest amplitude 0.3 * (1 - 5/60) = 0.275
        assert!(
            m.residual_sway <= 0.275 + 1e-9 && m.residual_sway > 0.26,
            "{}",
            m.residual_sway
        );
        // amp < 0.05 for t - 10 > 50 s; the last peak above the band is up to half a
        // period (3.9 s) earlier
        let st = m.settle_time.unwrap();
        assert!(st > 46.0 && st < 50.1, "{st}");
        assert!(m.window_complete);
    }

    #[test]
    fn a_trolley_that_never_moved_does_not_meet_the_goal() {
        // The operator's move takes 9 s; the trolley stays put, no sway at all.
        let s: Vec<Sample> = (0..7000)
            .map(|k| sample(f64::from(k) * 0.01, 0.0, 0.0))
            .collect();
        let mut spec = ScoreSpec {
            move_start: 1.0,
            gust_end: None,
            stop_speed: 0.05,
            settle_band: 0.05,
            operator_move_time: 9.0,
        };
        let mut m = compute(&s, &spec);
        m.period_at_stop = 10.0;
        assert!(!m.moved);
        assert_eq!(m.transfer_time, 0.0);
        assert!(!m.meets_goal(0.05));
        // No operator move (a gust at rest): standing still is right.
        spec.operator_move_time = 0.0;
        let mut m = compute(&s, &spec);
        m.period_at_stop = 10.0;
        assert!(m.moved && m.meets_goal(0.05));
    }
}
