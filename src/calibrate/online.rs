//! The online model check: times every free sway the daemon sees (trolley at rest after a
//! move, sway sensor present) and compares it with the period of the model in use. Fed one
//! record at a time, off the control cycle (the recorder's writer thread runs it), so its
//! buffers may grow and the timing may take a millisecond.

use super::period::{measure, PeriodOptions};
use super::segments::{is_free, SegmentRules};
use crate::recorder::Record;

/// Free sway is timed once it has lasted this long [s] (or when it ends, if >= the rules'
/// minimum): a minute holds 5..8 periods of a quay crane's sway.
pub const MEASURE_AFTER: f64 = 60.0;

/// One comparison of the model with the crane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelCheck {
    /// Time of the last record used [s].
    pub time: f64,
    pub measured_period: f64,
    /// Mean period of the model in use over the same stretch [s].
    pub model_period: f64,
    /// (model - measured) / measured.
    pub error_ratio: f64,
    pub cable_length: f64,
    pub mass: f64,
}

/// See the module docs.
#[derive(Debug, Clone, Default)]
pub struct FreeSwayMonitor {
    rules: SegmentRules,
    min_amplitude: f64,
    free_since: Option<f64>,
    times: Vec<f64>,
    angles: Vec<f64>,
    length_sum: f64,
    length_first: f64,
    mass_sum: f64,
    model_period_sum: f64,
    done_this_rest: bool,
}

impl FreeSwayMonitor {
    pub fn new(rules: SegmentRules, min_amplitude: f64) -> Self {
        Self {
            rules,
            min_amplitude,
            ..Self::default()
        }
    }

    fn reset(&mut self) {
        self.times.clear();
        self.angles.clear();
        self.length_sum = 0.0;
        self.mass_sum = 0.0;
        self.model_period_sum = 0.0;
    }

    /// Feeds one record; returns a check when a free sway has just been timed.
    pub fn push(&mut self, r: &Record) -> Option<ModelCheck> {
        let free = is_free(r, &self.rules)
            && r.frequency_hz.is_finite()
            && r.frequency_hz > 0.0
            && (self.times.is_empty()
                || (r.cable_length - self.length_first).abs() <= self.rules.max_length_change);
        if !free {
            let check = self.finish(self.rules.min_duration);
            self.free_since = None;
            self.done_this_rest = false;
            self.reset();
            return check;
        }
        let since = *self.free_since.get_or_insert(r.time);
        if self.done_this_rest || r.time < since + self.rules.settle {
            return None;
        }
        if self.times.is_empty() {
            self.length_first = r.cable_length;
        }
        self.times.push(r.time);
        self.angles.push(r.sway_measured);
        self.length_sum += r.cable_length;
        self.mass_sum += r.mass;
        self.model_period_sum += 1.0 / r.frequency_hz;
        let span = r.time - self.times.first().copied().unwrap_or(r.time);
        if span >= MEASURE_AFTER {
            let check = self.finish(MEASURE_AFTER);
            self.done_this_rest = true;
            self.reset();
            return check;
        }
        None
    }

    fn finish(&mut self, min_span: f64) -> Option<ModelCheck> {
        let (first, last) = (self.times.first()?, self.times.last()?);
        if last - first < min_span.min(self.rules.min_duration.max(1.0)) {
            return None;
        }
        let n = self.times.len() as f64;
        let model_period = self.model_period_sum / n;
        let opts = PeriodOptions {
            expected_period: model_period,
            min_amplitude: self.min_amplitude,
            ..PeriodOptions::default()
        };
        let sway = measure(&self.times, &self.angles, &opts).ok()?;
        Some(ModelCheck {
            time: *last,
            measured_period: sway.period,
            model_period,
            error_ratio: (model_period - sway.period) / sway.period,
            cable_length: self.length_sum / n,
            mass: self.mass_sum / n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(t: f64, moving: bool, period: f64, model_hz: f64) -> Record {
        let w = 2.0 * std::f64::consts::PI / period;
        Record {
            time: t,
            trolley_velocity: if moving { 1.0 } else { 0.0 },
            command: 0.0,
            cable_length: 25.0,
            mass: 40_000.0,
            sway_measured: 0.03 * (w * t).sin(),
            frequency_hz: model_hz,
            ..Record::default()
        }
    }

    #[test]
    fn times_each_rest_once_and_reports_the_model_error() {
        let mut m = FreeSwayMonitor::new(SegmentRules::default(), 0.005);
        let mut checks = Vec::new();
        // The model says 10.2 s; the crane swings at 10.0 s: +2 % error.
        for i in 0..30_000 {
            let t = i as f64 * 0.01;
            let moving = (100.0..110.0).contains(&t);
            if let Some(c) = m.push(&rec(t, moving, 10.0, 1.0 / 10.2)) {
                checks.push(c);
            }
        }
        // Rest 1 (0..100 s): timed at 61 s; rest 2 (110..300 s): timed once at 171 s.
        assert_eq!(checks.len(), 2, "{checks:?}");
        for c in &checks {
            assert!((c.measured_period - 10.0).abs() < 0.01, "{c:?}");
            assert!((c.error_ratio - 0.02).abs() < 0.002, "{c:?}");
        }
        assert!(
            (checks[0].time - 61.0).abs() < 0.05 && (checks[1].time - 171.0).abs() < 0.05,
            "{checks:?}"
        );
    }
}
