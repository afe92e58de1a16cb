//! Tests of the consistency check: residuals on good data, each corruption named, the
//! ends of episodes, and which signal a coordinate shift is blamed on.

use super::*;

const DT: f64 = 0.01;

fn parked() -> Reading {
    Reading {
        position: 10.0,
        velocity: 0.0,
        cable_length: 25.0,
        mass: 40_000.0,
        skew: 0.001,
        commanded: None,
    }
}

/// Feeds `n` reads from `f(k)` 10 ms apart from `t0`; the first read index naming a
/// signal, and that signal.
fn run(
    m: &mut ConsistencyMonitor,
    t0: f64,
    n: usize,
    f: impl Fn(usize) -> Reading,
) -> Option<(usize, Signal)> {
    let mut first = None;
    for k in 0..n {
        if let Some(s) = m.check(&f(k), t0 + k as f64 * DT) {
            first.get_or_insert((k, s));
        }
    }
    first
}

#[test]
fn a_jerk_limited_move_with_hoisting_and_a_pick_up_agrees() {
    // 0 -> 3 m/s at 1 m/s^2 (jerk-limited edges), hoisting at 2 m/s, a 30 t pick-up
    // over 1 s, load-cell noise of +-400 kg alternating.
    let mut m = ConsistencyMonitor::new(1.0);
    let (mut x, mut v, mut a) = (0.0f64, 0.0f64, 0.0f64);
    let mut worst = Residuals::default();
    for k in 0..3000 {
        let t = k as f64 * DT;
        let target = if t < 3.0 {
            1.0
        } else if t < 10.0 {
            0.0
        } else {
            -1.0
        };
        let target = if v <= 0.0 && t >= 10.0 { 0.0 } else { target };
        a += (target - a).clamp(-5.0 * DT, 5.0 * DT);
        let v1 = v + a * DT;
        x += 0.5 * (v + v1) * DT;
        v = v1;
        let r = Reading {
            skew: 0.001,
            commanded: None,
            position: x,
            velocity: v,
            cable_length: 15.0 + 2.0 * (t.min(10.0)),
            mass: 10_000.0
                + 30_000.0 * ((t - 20.0).clamp(0.0, 1.0))
                + if k % 2 == 0 { 400.0 } else { -400.0 },
        };
        assert_eq!(m.check(&r, t), None, "t={t}");
        let e = m.residuals();
        worst.position = worst.position.max(e.position.abs());
        worst.velocity = worst.velocity.max(e.velocity);
        worst.mass = worst.mass.max(e.mass);
    }
    assert!(worst.position <= 0.01, "{worst:?}");
    assert!(worst.velocity <= 1e-9 && worst.mass <= 1e-9, "{worst:?}");
}

/// The last read index (of `n`) at which a signal is named.
fn last_named(
    m: &mut ConsistencyMonitor,
    t0: f64,
    n: usize,
    f: impl Fn(usize) -> Reading,
) -> Option<usize> {
    (0..n)
        .filter(|&k| m.check(&f(k), t0 + k as f64 * DT).is_some())
        .last()
}

/// A velocity that lied for 10 s on a parked crane (0.5 m/s while the position stood):
/// the slow sum holds metres, yet the episode ends a window and the confirmation after
/// the lie, not when that sum has decayed (about 45 s).
#[test]
fn a_slow_episode_ends_once_the_readings_agree_again() {
    let mut m = ConsistencyMonitor::new(1.0);
    run(&mut m, 0.0, 100, |_| parked());
    let lie = |_| Reading {
        velocity: 0.5,
        ..parked()
    };
    assert!(run(&mut m, 1.0, 1000, lie).is_some());
    assert!(m.residuals().drift.abs() >= 3.0, "{:?}", m.residuals());
    let last = last_named(&mut m, 11.0, 6000, |_| parked()).unwrap_or(0);
    let after = last as f64 * DT;
    assert!(
        (2.0..=3.3).contains(&after),
        "named until {after} s after the lie"
    );
    assert!(m.residuals().drift.abs() <= DRIFT_TOLERANCE);
}

/// A position that goes on drifting (2 cm/s, named by the slow sum) never agrees: the
/// episode lasts as long as the drift.
#[test]
fn a_drift_that_goes_on_is_not_released() {
    let mut m = ConsistencyMonitor::new(1.0);
    run(&mut m, 0.0, 100, |_| parked());
    let drifting = |k: usize| Reading {
        position: 10.0 + 0.02 * k as f64 * DT,
        ..parked()
    };
    let mut named = 0usize;
    for k in 0..6000 {
        if m.check(&drifting(k), 1.0 + k as f64 * DT).is_some() {
            named += 1;
        } else {
            assert!(named == 0, "released at {} s while drifting", k as f64 * DT);
        }
    }
    assert!(named > 5000, "{named}");
}

#[test]
fn a_position_step_is_named_at_once_and_clears_after_it() {
    for step in [50.0, 2.0] {
        let mut m = ConsistencyMonitor::new(1.0);
        run(&mut m, 0.0, 100, |_| parked());
        let got = run(&mut m, 1.0, 300, |_| Reading {
            position: 10.0 + step,
            ..parked()
        });
        assert_eq!(got, Some((0, Signal::TrolleyPosition)), "step {step}");
        // 3 s later it agrees again (the offset is history).
        assert_eq!(
            m.check(
                &Reading {
                    position: 10.0 + step,
                    ..parked()
                },
                4.0
            ),
            None
        );
    }
}

#[test]
fn alternating_position_velocity_and_steps_of_rope_and_mass_are_named() {
    type Corrupt = fn(usize) -> Reading;
    let cases: [(Signal, Corrupt); 4] = [
        (Signal::TrolleyPosition, |k| Reading {
            position: if k % 2 == 0 { 15.0 } else { 5.0 },
            ..parked()
        }),
        (Signal::TrolleyVelocity, |k| Reading {
            velocity: if k % 2 == 0 { 3.0 } else { -3.0 },
            ..parked()
        }),
        (Signal::CableLength, |_| Reading {
            cable_length: 30.0,
            ..parked()
        }),
        (Signal::Mass, |_| Reading {
            mass: 70_000.0,
            ..parked()
        }),
    ];
    for (signal, f) in cases {
        let mut m = ConsistencyMonitor::new(1.0);
        run(&mut m, 0.0, 100, |_| parked());
        let got = run(&mut m, 1.0, 50, f);
        assert_eq!(got.map(|g| g.1), Some(signal));
        assert!(got.is_some_and(|g| g.0 <= 3), "{signal}: {got:?}");
    }
}

/// The coordinate shift after a position episode: a step kept (a re-homed encoder, a
/// lie held long enough to be accepted) is its offset, also a small one named only
/// after the confirmation; a reading that drifted or stuck before it was named, and
/// then came back, moved no coordinates. A moving trolley at 2 m/s throughout.
#[test]
fn only_a_step_of_the_reading_moves_the_coordinates() {
    let moving = |k: usize, off: f64| Reading {
        position: 10.0 + 2.0 * k as f64 * DT + off,
        velocity: 2.0,
        ..parked()
    };
    type Offset = fn(usize) -> f64;
    let cases: [(&str, Offset, f64); 4] = [
        (
            "re-homed +50 m",
            |k| if k >= 100 { 50.0 } else { 0.0 },
            50.0,
        ),
        (
            "re-homed +0.25 m",
            |k| if k >= 100 { 0.25 } else { 0.0 },
            0.25,
        ),
        // 0.3 m/s for 2 s, then back to the truth
        (
            "drift and release",
            |k| {
                if (100..300).contains(&k) {
                    0.3 * (k - 100) as f64 * DT
                } else {
                    0.0
                }
            },
            0.0,
        ),
        // stuck at its value for 1 s, then the truth again
        (
            "stuck and release",
            |k| {
                if (100..200).contains(&k) {
                    -2.0 * (k - 100) as f64 * DT
                } else {
                    0.0
                }
            },
            0.0,
        ),
    ];
    for (name, offset, want) in cases {
        let mut m = ConsistencyMonitor::new(1.0);
        let mut shift = 0.0;
        let mut named = false;
        for k in 0..800 {
            named |= m.check(&moving(k, offset(k)), k as f64 * DT).is_some();
            shift += m.take_coordinate_shift();
        }
        assert!(named, "{name}: never named");
        assert!(
            (shift - want).abs() <= 0.01,
            "{name}: shift {shift}, want {want}"
        );
    }
}

/// 0.3 m/s from read 300 to read 500, then held [m].
fn slip(k: usize) -> f64 {
    0.3 * (k.clamp(300, 500) - 300) as f64 * DT
}

/// While the PLC forwards the daemon's command and the velocity follows it, an episode
/// that opened without a step is the position reading's: an encoder that slipped
/// (0.3 m/s for 2 s, then counting true from there) moved the coordinates by its slip;
/// one that drifted and came back, or stuck and came back, moved none; a velocity that
/// lied the same way (the same position residual) is named and moves none either.
#[test]
fn with_the_drive_forwarded_a_slip_of_the_encoder_moves_the_coordinates_by_it() {
    type Case = (&'static str, fn(usize) -> (f64, f64), f64, Signal);
    let cases: [Case; 4] = [
        ("slipped", |k| (slip(k), 0.0), 0.6, Signal::TrolleyPosition),
        (
            "drifted and came back",
            |k| (if k < 500 { slip(k) } else { 0.0 }, 0.0),
            0.0,
            Signal::TrolleyPosition,
        ),
        (
            "stuck and came back",
            |k| {
                let off = if (300..400).contains(&k) {
                    -2.0 * (k - 300) as f64 * DT
                } else {
                    0.0
                };
                (off, 0.0)
            },
            0.0,
            Signal::TrolleyPosition,
        ),
        (
            "velocity lied",
            |k| (0.0, if (300..500).contains(&k) { -0.3 } else { 0.0 }),
            0.0,
            Signal::TrolleyVelocity,
        ),
    ];
    for (name, corrupt, want, first) in cases {
        let mut m = ConsistencyMonitor::new(1.0).with_drive_lag(0.05);
        let (mut shift, mut named) = (0.0, None);
        for k in 0..1200 {
            let (dx, dv) = corrupt(k);
            let r = Reading {
                position: 10.0 + 2.0 * k as f64 * DT + dx,
                velocity: 2.0 + dv,
                commanded: Some(0.0),
                ..parked()
            };
            let got = m.check(&r, k as f64 * DT);
            named = named.or(got);
            shift += m.take_coordinate_shift();
        }
        assert_eq!(named, Some(first), "{name}");
        assert!(
            (shift - want).abs() <= 0.02,
            "{name}: shift {shift}, want {want}"
        );
    }
}

#[test]
fn a_small_lasting_offset_is_named_after_the_confirmation() {
    // +0.25 m: past the 0.1 m threshold, short of 3 x it: three reads
    let mut m = ConsistencyMonitor::new(1.0);
    run(&mut m, 0.0, 100, |_| parked());
    let got = run(&mut m, 1.0, 50, |_| Reading {
        position: 10.25,
        ..parked()
    });
    assert_eq!(
        got,
        Some((CONFIRM_CYCLES as usize - 1, Signal::TrolleyPosition))
    );
}

#[test]
fn a_one_read_sampling_glitch_is_not_a_fault() {
    // At 3 m/s, one read repeats the previous scan (increment 0), the next catches up.
    let mut m = ConsistencyMonitor::new(1.0);
    let got = run(&mut m, 0.0, 500, |k| {
        let kk = if k % 7 == 3 { k - 1 } else { k };
        Reading {
            position: 3.0 * kk as f64 * DT,
            velocity: 3.0,
            ..parked()
        }
    });
    assert_eq!(got, None);
}

#[test]
fn a_non_finite_value_or_a_gap_never_panics() {
    let mut m = ConsistencyMonitor::new(f64::NAN);
    run(&mut m, 0.0, 10, |_| parked());
    assert!(m
        .check(
            &Reading {
                mass: f64::NAN,
                ..parked()
            },
            0.2
        )
        .is_none());
    // a 1 s gap restarts: a moved trolley is not compared across it, nor with itself at
    // the same instant (no time between the reads)
    let moved = Reading {
        position: 30.0,
        ..parked()
    };
    for _ in 0..2 {
        assert!(m.check(&moved, 1.2).is_none());
    }
}
