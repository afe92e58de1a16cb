//! Unit tests of `phase_shaper` (the module's private items through `super::*`).

use super::*;
use crate::control::modal::Oscillator;

pub(crate) fn mode_at(period: f64) -> SwayMode {
    let w = std::f64::consts::TAU / period;
    SwayMode::from_oscillator(w, w * w / 9.81, 50e3 * (9.81 / (w * w)).powi(2))
}

fn residual(kind: ShaperKind, ratio: f64) -> f64 {
    let imp = phase_impulses(kind);
    let (mut c, mut s) = (0.0, 0.0);
    for i in 0..imp.count {
        c += imp.amplitudes[i] * (ratio * imp.phases[i]).cos();
        s += imp.amplitudes[i] * (ratio * imp.phases[i]).sin();
    }
    c.hypot(s)
}

#[test]
fn every_shaper_cancels_at_its_frequency_and_sums_to_one() {
    for k in [ShaperKind::Zv, ShaperKind::UmZv, ShaperKind::Zvd] {
        assert!(residual(k, 1.0) < 1e-12, "{k:?}");
        let imp = phase_impulses(k);
        let sum: f64 = imp.amplitudes.iter().take(imp.count).sum();
        assert!((sum - 1.0).abs() < 1e-12);
    }
    assert!((residual(ShaperKind::Ei, 1.0) - EI_TOLERANCE).abs() < 1e-12);
    // 10 % frequency error: ZVD is the robust one.
    assert!(residual(ShaperKind::Zvd, 1.1) < 0.03);
    assert!(residual(ShaperKind::UmZv, 1.1) < 0.2);
}

pub(crate) struct MoveResult {
    /// Residual sway amplitude, shaped / unshaped.
    pub follow: f64,
    /// The same with the classic shaper tuned to the period now.
    pub now: f64,
    /// End position and speed of the shaped move minus the operator's.
    pub position_error: f64,
    pub speed_error: f64,
    pub delays: [f64; 3],
    /// Time the shaped move ends after the raw one [s].
    pub extra_time: f64,
}

/// A 40 m move at 3 m/s and 0.5 m/s^2 shaped by `kind` while the period follows
/// `period(t)` (changing until the raw move ends at 19.33 s), the sway of a single-mode
/// model driven by the shaped and by the raw acceleration.
pub(crate) fn shaped_move(
    kind: ShaperKind,
    period: &dyn Fn(f64) -> f64,
    hold_mean: bool,
) -> MoveResult {
    let end = mode_at(period(19.33));
    shaped_move_forecast(kind, period, hold_mean, &|t, mode| {
        SwayForecast::ramp(mode, &end, 19.33 - t)
    })
}

/// [`shaped_move`] with the forecast `forecast(t, mode now)` the shaper is given.
pub(crate) fn shaped_move_forecast(
    kind: ShaperKind,
    period: &dyn Fn(f64) -> f64,
    hold_mean: bool,
    forecast: &dyn Fn(f64, &SwayMode) -> SwayForecast,
) -> MoveResult {
    let dt = 0.01;
    let mut sh = PhaseShaper::new(kind, 20.0, dt);
    let slowest = mode_at(period(0.0).max(period(19.33))).omega;
    let mean = if hold_mean {
        sh.mean_delay_at(slowest)
    } else {
        0.0
    };
    let mut cl = crate::control::feedforward::shaper::Shaper::new(kind, 14.0, dt);
    let (mut a1, mut a2, mut raw) = (Oscillator::REST, Oscillator::REST, Oscillator::REST);
    let (mut x, mut v) = (0.0f64, 0.0f64);
    let (mut xs, mut vs) = (0.0f64, 0.0f64);
    let mut last: Option<SwayMode> = None;
    let mut end = 0.0;
    for k in 0..8000 {
        let t = k as f64 * dt;
        let a = if t < 6.0 {
            0.5
        } else if (13.33..19.33).contains(&t) {
            -0.5
        } else {
            0.0
        };
        let mode = mode_at(period(t));
        if let Some(o) = last {
            a1.remode(&o, &mode);
            a2.remode(&o, &mode);
            raw.remode(&o, &mode);
        }
        last = Some(mode);
        let forecast = forecast(t, &mode);
        let shaped = sh.step(a * dt, dt, mode.omega, &forecast, mean);
        let classic = cl.step([x, v, a], dt, mode.omega, 0.0);
        a1.step(&mode, shaped, dt);
        a2.step(&mode, classic[2], dt);
        raw.step(&mode, a, dt);
        xs += vs * dt + 0.5 * shaped * dt * dt;
        vs += shaped * dt;
        x += v * dt + 0.5 * a * dt * dt;
        v += a * dt;
        if shaped != 0.0 {
            end = t + dt;
        }
    }
    let w = mode_at(period(80.0)).omega;
    MoveResult {
        follow: a1.amplitude(w) / raw.amplitude(w),
        now: a2.amplitude(w) / raw.amplitude(w),
        position_error: xs - x,
        speed_error: vs - v,
        delays: sh.delays(),
        extra_time: end - 19.33,
    }
}

/// What the shaper has released plus what it still holds is the operator's speed, at
/// every cycle of a ramp and its tail (the rest rule of the joystick path relies on it).
#[test]
fn released_plus_pending_speed_is_the_operator_speed() {
    let dt = 0.01;
    let mode = mode_at(10.0);
    let forecast = SwayForecast::constant(&mode);
    let mut s = PhaseShaper::new(ShaperKind::UmZv, 12.0, dt);
    let (mut operator, mut released) = (0.0, 0.0);
    for k in 0..1500 {
        let dv = if k < 300 { 0.005 } else { 0.0 };
        operator += dv;
        released += s.step(dv, dt, mode.omega, &forecast, 0.5) * dt;
        let gap = (released + s.pending_speed() - operator).abs();
        assert!(gap <= 1e-9, "cycle {k}: {gap}");
    }
    assert!(!s.pending());
    assert!(s.pending_speed().abs() <= 1e-12);
}

#[test]
fn constant_period_textbook_delays_no_residual_exact_end() {
    for kind in [ShaperKind::Zv, ShaperKind::UmZv, ShaperKind::Zvd] {
        let r = shaped_move(kind, &|_| 9.0, true);
        assert!(r.follow < 2e-3, "{kind:?}: {}", r.follow);
        let expect = match kind {
            ShaperKind::Zv => 4.5,
            ShaperKind::UmZv => 3.0,
            _ => 9.0,
        };
        let last = r.delays.iter().copied().fold(0.0, f64::max);
        assert!((last - expect).abs() < 1e-6, "{kind:?}: {:?}", r.delays);
        assert!(
            (r.extra_time - expect).abs() < 0.02,
            "{kind:?}: {}",
            r.extra_time
        );
        assert!(r.position_error.abs() < 1e-6 && r.speed_error.abs() < 1e-9);
    }
}

/// One speed change split while the rope is paid out or hauled in at a steady rate (the
/// forecast right): the impulses weighted by the excitation gain leave well under 1 % of
/// one impulse's sway in the single-mode model, equal ones (the same forecast without
/// the gain) 3-4 %.
#[test]
fn weighted_impulses_cancel_while_the_mode_changes() {
    let dt = 0.01;
    for (p0, p1) in [(7.6, 11.8), (11.8, 7.6)] {
        let span = 14.0;
        let period = move |t: f64| p0 + (p1 - p0) * (t / span).clamp(0.0, 1.0);
        let end = mode_at(p1);
        let run = |weighted: bool| {
            let mut sh = PhaseShaper::new(ShaperKind::UmZv, 20.0, dt);
            let (mut shaped, mut single) = (Oscillator::REST, Oscillator::REST);
            let mut last: Option<SwayMode> = None;
            for k in 0..1500 {
                let t = k as f64 * dt;
                let mode = mode_at(period(t));
                if let Some(o) = last {
                    shaped.remode(&o, &mode);
                    single.remode(&o, &mode);
                }
                last = Some(mode);
                let mut forecast = SwayForecast::ramp(&mode, &end, span - t);
                if !weighted {
                    forecast.gain_rate = 0.0;
                }
                let dv = if k == 0 { 0.1 } else { 0.0 };
                let a = sh.step(dv, dt, mode.omega, &forecast, 0.0);
                shaped.step(&mode, a, dt);
                single.step(&mode, if k == 0 { dv / dt } else { 0.0 }, dt);
            }
            assert!(!sh.pending());
            let w = mode_at(period(15.0)).omega;
            shaped.amplitude(w) / single.amplitude(w)
        };
        let (weighted, equal) = (run(true), run(false));
        eprintln!("{p0} -> {p1}: weighted {weighted:.4}, equal {equal:.4}");
        assert!(
            weighted < 0.01 && weighted < 0.3 * equal,
            "{p0} -> {p1}: {weighted} vs {equal}"
        );
    }
}

/// A copy runs on exactly as the original does.
#[test]
fn a_copied_shaper_releases_the_same_impulses() {
    let dt = 0.01;
    let mode = mode_at(9.0);
    let forecast = SwayForecast::constant(&mode);
    let mut a = PhaseShaper::new(ShaperKind::UmZv, 12.0, dt);
    let mut b = PhaseShaper::new(ShaperKind::UmZv, 12.0, dt);
    for _ in 0..150 {
        a.step(0.005, dt, mode.omega, &forecast, 0.5);
    }
    b.copy_from(&a);
    for _ in 0..600 {
        let (x, y) = (
            a.step(0.0, dt, mode.omega, &forecast, 0.5),
            b.step(0.0, dt, mode.omega, &forecast, 0.5),
        );
        assert_eq!(x.to_bits(), y.to_bits());
    }
    assert!(!a.pending() && !b.pending());
}

/// Lowering 15 -> 35 m and raising 35 -> 15 m during the move (period 7.6 <-> 11.8 s).
#[test]
fn following_the_period_cuts_the_hoisting_residual_and_ends_in_place() {
    for kind in [ShaperKind::Zv, ShaperKind::UmZv, ShaperKind::Zvd] {
        for lowering in [true, false] {
            let period = move |t: f64| {
                let f = (t / 19.33).min(1.0);
                if lowering {
                    7.6 + (11.8 - 7.6) * f
                } else {
                    11.8 - (11.8 - 7.6) * f
                }
            };
            let r = shaped_move(kind, &period, true);
            let free = shaped_move(kind, &period, false);
            eprintln!(
                "{kind:?} {lowering} {:.4} {:.4} {:.3} {:.2}",
                r.follow, r.now, r.position_error, r.extra_time
            );
            // Without the held mean delay the move overruns by metres.
            assert!(free.position_error.abs() > 1.0, "{}", free.position_error);
            assert!(
                r.follow < 0.03 && r.follow < 0.35 * r.now,
                "{kind:?} lowering={lowering}: {} vs {}",
                r.follow,
                r.now
            );
            assert!(
                r.position_error.abs() < 0.1 && r.speed_error.abs() < 1e-9,
                "{kind:?} lowering={lowering}: {} m, {} m/s",
                r.position_error,
                r.speed_error
            );
        }
    }
}

/// The hoist starts 2 s after the move (the PLC announced it with the move): until the
/// rope moves the forecast says the period stays, so the impulses of the first changes
/// are timed by a wrong forecast. The changes toward rest pay back the position debt,
/// so the shaped move still ends where the operator's does.
#[test]
fn a_late_hoist_is_made_up_by_the_deceleration() {
    for kind in [ShaperKind::Zv, ShaperKind::UmZv, ShaperKind::Zvd] {
        for lowering in [true, false] {
            let (p0, p1) = if lowering { (7.6, 11.8) } else { (11.8, 7.6) };
            let (start, end) = (2.0, 16.0);
            let period =
                move |t: f64| p0 + (p1 - p0) * ((t - start) / (end - start)).clamp(0.0, 1.0);
            let last = mode_at(p1);
            let r = shaped_move_forecast(kind, &period, true, &|t, mode| {
                if t < start {
                    SwayForecast::constant(mode)
                } else {
                    SwayForecast::ramp(mode, &last, end - t)
                }
            });
            eprintln!(
                "{kind:?} lowering={lowering}: end {:+.4} m, residual {:.4}",
                r.position_error, r.follow
            );
            assert!(
                r.position_error.abs() < 0.01 && r.speed_error.abs() < 1e-9,
                "{kind:?} lowering={lowering}: {} m, {} m/s",
                r.position_error,
                r.speed_error
            );
        }
    }
}
