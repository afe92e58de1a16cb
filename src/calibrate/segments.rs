//! Free-sway stretches of a recording: the trolley at rest, no command, the hoist still, and
//! a sway sensor reading. Only these say something about the pendulum alone: while the drive
//! moves or the controller acts, the sway is forced.

use crate::recorder::Record;

/// What counts as free sway.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentRules {
    /// Largest |trolley velocity| [m/s] of a trolley at rest.
    pub max_trolley_speed: f64,
    /// Largest |command| [m/s^2] of an idle drive.
    pub max_command: f64,
    /// Largest change of the cable length within a segment [m].
    pub max_length_change: f64,
    /// Largest departure of the load-cell mass from the segment's running mean [kg]
    /// (relative part: `max_mass_change_ratio` of that mean; the larger of the two counts).
    /// A container picked up or set down with the hoist still ends the segment there.
    pub max_mass_change: f64,
    pub max_mass_change_ratio: f64,
    /// Time dropped after the trolley stops (drive settling) [s].
    pub settle: f64,
    /// Shortest usable segment [s].
    pub min_duration: f64,
}

impl Default for SegmentRules {
    fn default() -> Self {
        Self {
            max_trolley_speed: 0.005,
            max_command: 1e-3,
            max_length_change: 0.02,
            max_mass_change: 1000.0,
            max_mass_change_ratio: 0.05,
            settle: 1.0,
            min_duration: 20.0,
        }
    }
}

/// One free-sway stretch: indices into the recording and its operating point.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// First and one-past-last record index.
    pub range: (usize, usize),
    /// Start and end time [s].
    pub start: f64,
    pub end: f64,
    /// Mean cable length as recorded (encoder frame) [m].
    pub cable_length: f64,
    /// Mean load-cell mass [kg].
    pub mass: f64,
    pub times: Vec<f64>,
    pub angles: Vec<f64>,
}

pub fn is_free(r: &Record, rules: &SegmentRules) -> bool {
    r.sway_measured.is_finite()
        && r.cable_length.is_finite()
        && r.mass.is_finite()
        && r.time.is_finite()
        && r.trolley_velocity.is_finite()
        && r.trolley_velocity.abs() <= rules.max_trolley_speed
        && r.command.is_finite()
        && r.command.abs() <= rules.max_command
}

/// The free-sway segments of `records` (time-ordered), at least `rules.min_duration` long.
pub fn free_sway_segments(records: &[Record], rules: &SegmentRules) -> Vec<Segment> {
    let mut out = Vec::new();
    let mut i = 0;
    let n = records.len();
    while i < n {
        if !records.get(i).is_some_and(|r| is_free(r, rules)) {
            i += 1;
            continue;
        }
        // Extend while free, the hoist still and the samples contiguous.
        let first = i;
        let l0 = records[first].cable_length;
        let mut mass_sum = records[first].mass;
        let mut j = first + 1;
        while j < n {
            let (prev, r) = (&records[j - 1], &records[j]);
            let gap = r.time - prev.time;
            let mean_mass = mass_sum / (j - first) as f64;
            let mass_band = rules
                .max_mass_change
                .max(rules.max_mass_change_ratio * mean_mass);
            if !is_free(r, rules)
                || (r.cable_length - l0).abs() > rules.max_length_change
                || (r.mass - mean_mass).abs() > mass_band
                || !(gap > 0.0 && gap < 0.5)
            {
                break;
            }
            mass_sum += r.mass;
            j += 1;
        }
        let t_first = records[first].time + rules.settle;
        let start_idx = (first..j)
            .find(|&k| records[k].time >= t_first)
            .unwrap_or(j);
        if start_idx < j && records[j - 1].time - records[start_idx].time >= rules.min_duration {
            let span = &records[start_idx..j];
            let count = span.len() as f64;
            out.push(Segment {
                range: (start_idx, j),
                start: span[0].time,
                end: span[span.len() - 1].time,
                cable_length: span.iter().map(|r| r.cable_length).sum::<f64>() / count,
                mass: span.iter().map(|r| r.mass).sum::<f64>() / count,
                times: span.iter().map(|r| r.time).collect(),
                angles: span.iter().map(|r| r.sway_measured).collect(),
            });
        }
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(t: f64, v: f64, l: f64) -> Record {
        Record {
            time: t,
            trolley_velocity: v,
            cable_length: l,
            mass: 50_000.0,
            sway_measured: (t * 0.6).sin() * 0.02,
            command: 0.0,
            ..Record::default()
        }
    }

    #[test]
    fn splits_at_motion_hoisting_and_sensor_gaps() {
        let mut rs = Vec::new();
        for i in 0..10_000 {
            let t = i as f64 * 0.01;
            let moving = (30.0..40.0).contains(&t);
            let l = if t < 70.0 { 25.0 } else { 30.0 };
            let mut r = rec(t, if moving { 1.0 } else { 0.0 }, l);
            if (85.0..85.5).contains(&t) {
                r.sway_measured = f64::NAN;
            }
            rs.push(r);
        }
        let segs = free_sway_segments(&rs, &SegmentRules::default());
        // [0, 30) -> 29 s; [40, 70) -> 29 s; [70, 85) -> 14 s (too short); [85.5, 100) -> 13.5 s.
        assert_eq!(
            segs.len(),
            2,
            "{:?}",
            segs.iter().map(|s| (s.start, s.end)).collect::<Vec<_>>()
        );
        assert!((segs[0].start - 1.0).abs() < 1e-9);
        assert!((segs[1].start - 41.0).abs() < 1e-9 && (segs[1].cable_length - 25.0).abs() < 1e-12);
    }

    #[test]
    fn splits_at_a_load_change_with_the_hoist_still() {
        // 20 t for 40 s, then a container set on (65 t) with the trolley and hoist still.
        let rs: Vec<Record> = (0..8_000)
            .map(|i| {
                let t = i as f64 * 0.01;
                let mut r = rec(t, 0.0, 25.0);
                // Load-cell noise of +-300 kg must not cut anything.
                r.mass = if t < 40.0 { 20_000.0 } else { 65_000.0 } + 300.0 * (t * 7.3).sin();
                r
            })
            .collect();
        let segs = free_sway_segments(&rs, &SegmentRules::default());
        assert_eq!(
            segs.len(),
            2,
            "{:?}",
            segs.iter().map(|s| (s.start, s.end)).collect::<Vec<_>>()
        );
        assert!(
            segs[0].end < 40.0 && (segs[0].mass - 20_000.0).abs() <= 100.0,
            "{:?}",
            (segs[0].end, segs[0].mass)
        );
        assert!(
            segs[1].start >= 40.0 && (segs[1].mass - 65_000.0).abs() <= 100.0,
            "{:?}",
            (segs[1].start, segs[1].mass)
        );
    }
}
