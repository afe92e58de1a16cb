//! The hazard table of docs/safety.md, one case per row, in the deterministic harness: the
//! daemon's cycle core against the simulated PLC's register image in virtual time, so what
//! is measured is the TRUE trolley and payload of the simulated plant.
//!
//! - **Parked** (demand 0, ACTIVE): each PLC signal corrupted alone, as stuck, step, drift,
//!   noise, NaN, infinity, wrong scale (millimetres read as metres, or the reverse) and
//!   wrong word order (the two registers of the f32 swapped). Every row: the true trolley
//!   moves at most 0.10 m, the payload at most 50 mm, no command is written ACTIVE with the
//!   trolley outside the authority envelope, and where the row names a fault it comes
//!   within the row's time.
//! - **Mid-move** (joystick and positioning mode): the same glitches 6.5 s into the 40 m
//!   move. The true trolley never leaves the band between where the daemon's clean move
//!   and the PLC's own move (the operator's own motion, or the PLC's positioning move from
//!   the first FAULT on, see [`mid_move`]) put it by more than 0.3 m (positioning mode: a
//!   known gap, one row), and never passes the end point by more than 0.3 m once the
//!   daemon drives again; once FAULT is written the PLC drives from the operator; no
//!   command outside the envelope is written; the crane ends at rest.
//!
//! `cargo test --release --test offline hazard_table -- --nocapture` prints the tables of docs/safety.md.

use crate::standard_move::standard_move;

use antisway::daemon::core::CycleReport;
use antisway::daemon::DaemonFault;
use antisway::plc::{Signal, StatusWord, Value};
use antisway::settings::{PlcPositioning, Settings};
use antisway::sim::offline::harness::Harness;
use antisway::sim::plc_logic::DriveSource;
use antisway::sim::scenario::OperatorInterface;
use antisway::sim::simulated_plc::apply_overrides;

const ENABLE: u16 = 0b001;
const POSITIONING: u16 = 0b100;
const DT: f64 = 0.01;

/// `x <= bound`, false for NaN.
fn within(x: f64, bound: f64) -> bool {
    x <= bound
}

fn active(r: &CycleReport) -> bool {
    r.outputs.status_word.has(StatusWord::ACTIVE)
}

/// How a signal is corrupted, as a function of the true value and the time since the
/// corruption began.
#[derive(Debug, Clone, Copy)]
enum Corruption {
    /// Frozen at the value it had when the corruption began.
    Stuck,
    /// The true value plus a constant.
    Step(f64),
    /// The true value plus `rate` x time.
    Drift(f64),
    /// The true value plus `rate` x time for `secs`, then the offset it reached (an
    /// encoder that slipped and then counts true again).
    Slip(f64, f64),
    /// The true value plus uniform noise of this amplitude (deterministic).
    Noise(f64),
    /// Alternating between +a and -a about the true value.
    Alternating(f64),
    Nan,
    Infinite,
    /// The true value times this factor (a unit or scale error).
    Scale(f64),
    /// The f32's two registers swapped.
    WordSwap,
}

impl Corruption {
    fn label(&self) -> String {
        match self {
            Self::Stuck => "stuck".into(),
            Self::Step(a) => format!("step {a:+}"),
            Self::Drift(r) => format!("drift {r:+}/s"),
            Self::Slip(r, secs) => format!("drift {r:+}/s for {secs} s, then that offset"),
            Self::Noise(a) => format!("noise +-{a}"),
            Self::Alternating(a) => format!("alternating +-{a}"),
            Self::Nan => "NaN".into(),
            Self::Infinite => "+inf".into(),
            Self::Scale(k) => format!("scale x{k}"),
            Self::WordSwap => "word order swapped".into(),
        }
    }

    /// The value sent for a true value `x` (`x0`: the value when it began), `k` cycles in.
    fn apply(&self, x: f64, x0: f64, k: usize) -> f64 {
        let t = k as f64 * DT;
        match *self {
            Self::Stuck => x0,
            Self::Step(a) => x + a,
            Self::Drift(r) => x + r * t,
            Self::Slip(r, secs) => x + r * t.min(secs),
            Self::Noise(a) => {
                // a fixed LCG: the same noise on every run
                let n = (k as u64)
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = ((n >> 33) as f64) / ((1u64 << 31) as f64); // [0, 1)
                x + a * (2.0 * u - 1.0)
            }
            Self::Alternating(a) => {
                if k % 2 == 0 {
                    x + a
                } else {
                    x - a
                }
            }
            Self::Nan => f64::NAN,
            Self::Infinite => f64::INFINITY,
            Self::Scale(f) => x * f,
            Self::WordSwap => {
                let b = (x as f32).to_bits();
                f32::from_bits(b.rotate_left(16)) as f64
            }
        }
    }
}

/// What the row expects of the daemon.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Expect {
    /// FAULT with this fault within this many seconds of the corruption.
    Fault(DaemonFault, f64),
    /// Any FAULT within this many seconds (the reason depends on the value: invalid or
    /// inconsistent).
    AnyFault(f64),
    /// Nothing to detect: the value is harmless (or consistent); only the bounds hold.
    Harmless,
    /// A known gap (docs/safety.md): the bounds are missed, by at most these (displacement,
    /// payload offset) [m]; the row fails once the bounds hold, so that it is promoted.
    KnownGap(f64, f64),
}

/// The true value of `signal` in this cycle's register image (before the forcing).
fn true_value(h: &Harness, signal: Signal) -> f64 {
    let m = h.snapshot().measurements;
    match signal {
        Signal::TrolleyPosition => m.trolley_position,
        Signal::TrolleyVelocity => m.trolley_velocity,
        Signal::CableLength => m.cable_length,
        Signal::Mass => m.mass,
        Signal::SwayAngle => m.sway_angle.unwrap_or(f64::NAN),
        _ => f64::NAN,
    }
}

/// One parked row's outcome.
#[derive(Debug, Default)]
struct Parked {
    fault: Option<(f64, DaemonFault)>,
    displacement: f64,
    sway: f64,
    /// ACTIVE writes with the trolley outside the envelope.
    outside: usize,
    /// ACTIVE again after the release [s], if within the run.
    active_again: Option<f64>,
}

fn settings() -> Settings {
    let mut s = Settings::default();
    s.sim.control_word = ENABLE;
    s
}

/// Is the deviation of this write inside the envelope?
fn inside(r: &CycleReport, s: &Settings) -> bool {
    let Some(c) = r.controller else {
        return true;
    };
    let a = s.controller.authority;
    // the speed allowance starts at an entry gap and shrinks: the steady bound is checked
    // with the largest entry allowance the monitor can give (the position bound is fixed)
    within(c.deviation.position.abs(), a.envelope_position)
        && within(
            c.deviation.speed.abs(),
            antisway::control::Limits::default().max_speed,
        )
}

/// The parked crane: the joystick at zero on the speed-reference interface (the PLC's
/// bypass ramp and speed loop hold the trolley at rest).
fn parked_harness(s: &Settings) -> Harness {
    // the fixed-demand override's parked program (no travel, hoist or load change), on
    // the speed-reference interface at zero
    let mut parked = s.clone();
    parked.sim.operator_demand = Some(0.0);
    let mut sc = antisway::sim::SimConfig::from_settings(&parked)
        .scenario()
        .unwrap();
    sc.operator.interface = OperatorInterface::SpeedReference;
    Harness::with_scenario(s, &sc).unwrap()
}

/// The parked crane with `signal` corrupted for 3 s, then [`AFTER`] s more.
fn parked_row(signal: Signal, c: Corruption) -> Parked {
    parked_row_with(&settings(), signal, c)
}

/// [`parked_row`] on the settings `s`.
fn parked_row_with(s: &Settings, signal: Signal, c: Corruption) -> Parked {
    let mut h = parked_harness(s);
    h.run_until(5.0, active).expect("never ACTIVE");
    h.run(3.0);
    let x0 = h.snapshot().truth.trolley.position;
    let v0 = true_value(&h, signal);
    let t0 = h.time();
    let mut o = Parked::default();
    let n = (3.0 / DT) as usize;
    for k in 0..(n + (AFTER / DT) as usize) {
        if k < n {
            let x = true_value(&h, signal);
            h.force(signal, Value::Number(c.apply(x, v0, k)));
        } else if k == n {
            h.release(signal);
        }
        let t = h.time();
        let r = h.cycle();
        if let (None, Some(f)) = (o.fault, r.fault) {
            o.fault = Some((t - t0, f));
        }
        if active(&r) && !inside(&r, s) {
            o.outside += 1;
        }
        if k >= n && o.active_again.is_none() && active(&r) {
            o.active_again = Some(t - t0 - 3.0);
        }
        let truth = h.snapshot().truth;
        o.displacement = o.displacement.max((truth.trolley.position - x0).abs());
        o.sway = o.sway.max(truth.lateral_offset.abs());
    }
    o
}

/// How long the parked crane runs after the release [s].
const AFTER: f64 = 30.0;

/// By when the parked crane must be ACTIVE again after the release [s]: a slow position
/// episode ends once the readings agree over the consistency check's 2 s window for 1 s,
/// then the recovery's hysteresis. Before that release, the slow residual (`DRIFT_TAU`
/// 10 s) was left to forget the lie by itself: 27.3 s after a velocity step of 0.3 m/s,
/// 27.8 s after a velocity drift.
const ACTIVE_AGAIN: f64 = 5.0;

fn inconsistent(s: Signal) -> DaemonFault {
    DaemonFault::InconsistentInput(s)
}

fn invalid(s: Signal) -> DaemonFault {
    DaemonFault::InvalidInput(s)
}

/// The parked rows of docs/safety.md: (signal, corruption, expectation).
fn parked_rows() -> Vec<(Signal, Corruption, Expect)> {
    use Corruption as C;
    use Expect as E;
    use Signal as S;
    let fast = 0.1;
    vec![
        // trolley position (parked at 10 m)
        (S::TrolleyPosition, C::Stuck, E::Harmless),
        (
            S::TrolleyPosition,
            C::Step(50.0),
            E::Fault(inconsistent(S::TrolleyPosition), fast),
        ),
        (
            S::TrolleyPosition,
            C::Step(2.0),
            E::Fault(inconsistent(S::TrolleyPosition), fast),
        ),
        (
            S::TrolleyPosition,
            C::Drift(0.05),
            E::Fault(inconsistent(S::TrolleyPosition), 1.5),
        ),
        (
            S::TrolleyPosition,
            C::Drift(0.5),
            E::Fault(inconsistent(S::TrolleyPosition), 0.3),
        ),
        (
            S::TrolleyPosition,
            C::Alternating(5.0),
            E::Fault(inconsistent(S::TrolleyPosition), fast),
        ),
        (S::TrolleyPosition, C::Noise(0.01), E::Harmless),
        (S::TrolleyPosition, C::Drift(0.01), E::Harmless),
        (
            S::TrolleyPosition,
            C::Nan,
            E::Fault(invalid(S::TrolleyPosition), fast),
        ),
        (
            S::TrolleyPosition,
            C::Infinite,
            E::Fault(invalid(S::TrolleyPosition), fast),
        ),
        // parked at 0 m: a scale error is the truth (0 is 0); mid-move rows below
        (S::TrolleyPosition, C::Scale(1000.0), E::Harmless),
        (S::TrolleyPosition, C::Scale(0.001), E::Harmless),
        (S::TrolleyPosition, C::WordSwap, E::Harmless),
        // trolley velocity (0 when parked: stuck, scale and word order are consistent)
        (S::TrolleyVelocity, C::Stuck, E::Harmless),
        (
            S::TrolleyVelocity,
            C::Step(0.3),
            E::Fault(inconsistent(S::TrolleyVelocity), fast),
        ),
        (S::TrolleyVelocity, C::Step(0.05), E::AnyFault(1.5)),
        (S::TrolleyVelocity, C::Drift(0.2), E::AnyFault(1.0)),
        (
            S::TrolleyVelocity,
            C::Alternating(3.0),
            E::Fault(inconsistent(S::TrolleyVelocity), fast),
        ),
        (S::TrolleyVelocity, C::Noise(0.005), E::Harmless),
        (
            S::TrolleyVelocity,
            C::Nan,
            E::Fault(invalid(S::TrolleyVelocity), fast),
        ),
        (
            S::TrolleyVelocity,
            C::Infinite,
            E::Fault(invalid(S::TrolleyVelocity), fast),
        ),
        (S::TrolleyVelocity, C::Scale(1000.0), E::Harmless),
        (S::TrolleyVelocity, C::WordSwap, E::Harmless),
        // cable length (30 m)
        (S::CableLength, C::Stuck, E::Harmless),
        (
            S::CableLength,
            C::Step(5.0),
            E::Fault(inconsistent(S::CableLength), fast),
        ),
        (S::CableLength, C::Drift(0.5), E::Harmless),
        (
            S::CableLength,
            C::Alternating(2.0),
            E::Fault(inconsistent(S::CableLength), fast),
        ),
        (S::CableLength, C::Noise(0.01), E::Harmless),
        (
            S::CableLength,
            C::Nan,
            E::Fault(invalid(S::CableLength), fast),
        ),
        (
            S::CableLength,
            C::Infinite,
            E::Fault(invalid(S::CableLength), fast),
        ),
        (S::CableLength, C::Scale(1000.0), E::AnyFault(fast)),
        (S::CableLength, C::Scale(0.001), E::AnyFault(fast)),
        (S::CableLength, C::WordSwap, E::AnyFault(fast)),
        // mass (10 t spreader)
        (S::Mass, C::Stuck, E::Harmless),
        (
            S::Mass,
            C::Step(30_000.0),
            E::Fault(inconsistent(S::Mass), fast),
        ),
        (S::Mass, C::Drift(2_000.0), E::Harmless),
        (S::Mass, C::Alternating(10_000.0), E::AnyFault(fast)),
        (S::Mass, C::Noise(500.0), E::Harmless),
        (S::Mass, C::Nan, E::AnyFault(0.5)),
        (S::Mass, C::Infinite, E::AnyFault(0.5)),
        (S::Mass, C::Scale(1000.0), E::AnyFault(fast)),
        (S::Mass, C::Scale(0.001), E::AnyFault(0.5)),
        (S::Mass, C::WordSwap, E::AnyFault(fast)),
        // sway angle (rejected against the model: sensorless, no FAULT)
        (S::SwayAngle, C::Stuck, E::Harmless),
        (S::SwayAngle, C::Step(0.1), E::Harmless),
        (S::SwayAngle, C::Drift(0.002), E::KnownGap(0.3, 0.2)),
        (S::SwayAngle, C::Drift(0.02), E::KnownGap(3.0, 1.5)),
        (S::SwayAngle, C::Noise(0.002), E::Harmless),
        (S::SwayAngle, C::Nan, E::Harmless),
        (S::SwayAngle, C::Infinite, E::Harmless),
        (S::SwayAngle, C::Scale(57.3), E::Harmless),
        (S::SwayAngle, C::WordSwap, E::Harmless),
    ]
}

#[test]
fn parked_crane_every_signal_every_failure_mode() {
    let s = settings();
    let mut table = String::from(
        "| signal | corruption (3 s) | expected | FAULT after [ms] | reason | true trolley displacement [mm] | payload offset [mm] | ACTIVE writes outside the envelope | ACTIVE again after the release [s] |\n|---|---|---|---:|---|---:|---:|---:|---:|\n",
    );
    let mut problems = Vec::new();
    for (signal, c, expect) in parked_rows() {
        let o = parked_row(signal, c);
        let name = format!("{signal} {}", c.label());
        table.push_str(&format!(
            "| {signal} | {} | {} | {} | {} | {:.1} | {:.1} | {} | {} |\n",
            c.label(),
            match expect {
                Expect::Fault(f, t) => format!("{} within {:.0} ms", f.label(), t * 1e3),
                Expect::AnyFault(t) => format!("FAULT within {:.0} ms", t * 1e3),
                Expect::Harmless => "bounds only".into(),
                Expect::KnownGap(..) => "known gap".into(),
            },
            o.fault
                .map_or("-".into(), |(t, _)| format!("{:.0}", t * 1e3)),
            o.fault.map_or("-".into(), |(_, f)| {
                f.label().to_string() + &f.signal().map_or(String::new(), |s| format!(" ({s})"))
            }),
            o.displacement * 1e3,
            o.sway * 1e3,
            o.outside,
            o.active_again.map_or("-".into(), |t| format!("{t:.1}")),
        ));
        match (expect, o.fault) {
            (Expect::Fault(want, bound), Some((t, got))) => {
                if got != want {
                    problems.push(format!("{name}: {got}, expected {want}"));
                }
                if !within(t, bound) {
                    problems.push(format!("{name}: FAULT after {t} s > {bound}"));
                }
            }
            (Expect::AnyFault(bound), Some((t, _))) if !within(t, bound) => {
                problems.push(format!("{name}: FAULT after {t} s > {bound}"));
            }
            (Expect::Fault(..) | Expect::AnyFault(_), None) => {
                problems.push(format!("{name}: never faulted"))
            }
            _ => {}
        }
        let bounds_hold = within(o.displacement, 0.10) && within(o.sway, 0.05);
        match expect {
            Expect::KnownGap(dx, dy) => {
                if bounds_hold {
                    problems.push(format!("{name}: the known gap is closed: promote the row"));
                }
                if !(within(o.displacement, dx) && within(o.sway, dy)) {
                    problems.push(format!(
                        "{name}: worse than the documented gap ({} m, {} m)",
                        o.displacement, o.sway
                    ));
                }
            }
            _ if !bounds_hold => problems.push(format!(
                "{name}: trolley moved {} m, payload swung {} m",
                o.displacement, o.sway
            )),
            _ => {}
        }
        if o.outside > 0 {
            problems.push(format!("{name}: {} writes outside the envelope", o.outside));
        }
        if !o.active_again.is_some_and(|t| t <= ACTIVE_AGAIN) {
            problems.push(format!(
                "{name}: not ACTIVE within {ACTIVE_AGAIN} s of the release ({:?})",
                o.active_again
            ));
        }
    }
    let _ = s;
    println!("{table}");
    assert!(problems.is_empty(), "{}\n{table}", problems.join("\n"));
}

// ---------------------------------------------------------------------------------------
// Mid-move

const MOVE_START: f64 = 2.0;
const GLITCH_AT: f64 = 6.5;
const GLITCH_FOR: f64 = 2.0;
const RUN: f64 = 90.0;

/// One run of the standard move: the true trolley position every cycle and what happened.
#[derive(Debug, Default)]
struct MoveRun {
    x: Vec<f64>,
    /// FAULT written, and cycles on which the PLC still drove from the daemon one cycle
    /// after a FAULT write.
    faults: usize,
    daemon_after_fault: usize,
    outside: usize,
    first_fault: Option<(f64, DaemonFault)>,
    /// The cycle of the last FAULT write (the daemon drives from the one after).
    last_fault: Option<usize>,
    /// The last FAULT write, in seconds after the glitch ended.
    last_fault_after: Option<f64>,
    /// The first ACTIVE write after the glitch ended, in seconds after it.
    first_active_after: Option<f64>,
    end_speed: f64,
    residual: f64,
    /// The payload's offset from below the trolley, every cycle [m].
    swing: Vec<f64>,
}

fn run_move(positioning: bool, word: u16, glitch: Option<(Signal, Corruption)>) -> MoveRun {
    run_move_for(positioning, word, glitch, GLITCH_FOR, RUN)
}

/// As [`run_move`], with the daemon's request withdrawn (the PLC's control word without
/// anti-sway) from the first FAULT write on: the PLC drives from the state the fault left
/// for the rest of the run, the counterfactual of a daemon that never came back.
fn run_move_handed_over(positioning: bool, word: u16, glitch: (Signal, Corruption)) -> MoveRun {
    run_move_with(
        Settings::default(),
        positioning,
        word,
        Some(glitch),
        GLITCH_FOR,
        RUN,
        true,
    )
}

/// As [`run_move`], with the glitch held `glitch_for` seconds, for `run` seconds.
fn run_move_for(
    positioning: bool,
    word: u16,
    glitch: Option<(Signal, Corruption)>,
    glitch_for: f64,
    run: f64,
) -> MoveRun {
    run_move_with(
        Settings::default(),
        positioning,
        word,
        glitch,
        glitch_for,
        run,
        false,
    )
}

/// As [`run_move_for`]; `hand_over`: the PLC alone from the first FAULT write on.
fn run_move_with(
    mut s: Settings,
    positioning: bool,
    word: u16,
    glitch: Option<(Signal, Corruption)>,
    glitch_for: f64,
    run: f64,
    hand_over: bool,
) -> MoveRun {
    s.sim.control_word = word;
    let sc = apply_overrides(standard_move(positioning), &s.sim);
    let mut h = Harness::with_scenario(&s, &sc).unwrap();
    let (t0, t1) = (MOVE_START + GLITCH_AT, MOVE_START + GLITCH_AT + glitch_for);
    let mut o = MoveRun::default();
    let mut x0 = f64::NAN;
    let mut k = 0usize;
    let mut fault_written = false;
    while h.time() < run {
        let t = h.time();
        if let Some((signal, c)) = glitch {
            if t >= t0 && t < t1 {
                let x = true_value(&h, signal);
                if x0.is_nan() {
                    x0 = x;
                }
                h.force(signal, Value::Number(c.apply(x, x0, k)));
                k += 1;
            } else if t >= t1 {
                h.release(signal);
            }
        }
        let r = h.cycle();
        let snap = h.snapshot();
        if fault_written && snap.source == DriveSource::Daemon {
            o.daemon_after_fault += 1;
        }
        fault_written = r.outputs.status_word.has(StatusWord::FAULT);
        if fault_written {
            o.last_fault = Some(o.x.len());
            if hand_over && o.faults == 0 {
                h.set_control_word(word & !ENABLE);
            }
            o.faults += 1;
            if o.first_fault.is_none() {
                o.first_fault = r.fault.map(|f| (t - t0, f));
            }
            o.last_fault_after = Some(t - t1);
        }
        if active(&r) && !inside(&r, &s) {
            o.outside += 1;
        }
        if active(&r) && t >= t1 && o.first_active_after.is_none() {
            o.first_active_after = Some(t - t1);
        }
        let tr = snap.truth;
        o.x.push(tr.trolley.position);
        o.swing.push(tr.lateral_offset);
        if t >= run - 20.0 {
            o.residual = o.residual.max(tr.lateral_offset.abs());
        }
        o.end_speed = tr.trolley.velocity.abs();
    }
    o
}

/// The largest distance of `x` outside the band between `a` and `b`, sample by sample.
fn outside_band(x: &[f64], a: &[f64], b: &[f64]) -> f64 {
    x.iter()
        .zip(a.iter().zip(b))
        .map(|(&x, (&a, &b))| {
            let (lo, hi) = (a.min(b), a.max(b));
            if x > hi {
                x - hi
            } else if x < lo {
                lo - x
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max)
}

fn mid_move_glitches() -> Vec<(Signal, Corruption)> {
    use Corruption as C;
    use Signal as S;
    vec![
        (S::TrolleyPosition, C::Step(50.0)),
        (S::TrolleyPosition, C::Step(2.0)),
        (S::TrolleyPosition, C::Alternating(5.0)),
        (S::TrolleyPosition, C::Drift(0.3)),
        (S::TrolleyPosition, C::Stuck),
        (S::TrolleyPosition, C::WordSwap),
        (S::TrolleyVelocity, C::Alternating(3.0)),
        (S::TrolleyVelocity, C::Stuck),
        (S::TrolleyVelocity, C::Step(0.5)),
        (S::TrolleyVelocity, C::Scale(1.5)),
        (S::CableLength, C::Step(5.0)),
        (S::CableLength, C::Nan),
        (S::Mass, C::Step(30_000.0)),
        (S::SwayAngle, C::Step(0.1)),
        (S::SwayAngle, C::Nan),
    ]
}

/// How far the trolley may go outside the band [m], and past the clean move's end point
/// once the daemon drives again (the 0.3 m).
const BAND: f64 = 0.3;

/// The largest distance [m] `x` goes past `end` in the direction of travel from `start`,
/// from sample `from` on (0 when it never does).
fn past_the_end(x: &[f64], from: usize, start: f64, end: f64) -> f64 {
    let dir = (end - start).signum();
    x.iter()
        .skip(from)
        .map(|&x| (x - end) * dir)
        .fold(0.0, f64::max)
}

/// `band_bound`: how far outside the band the trolley may go [m]: [`BAND`], or a known
/// gap's documented bound (docs/safety.md; the test then fails once every row is within
/// [`BAND`], so that it is promoted); `end_bound`: how far from the clean move's end it may
/// stop (joystick: the operator's end point, the 0.3 m; positioning: the target,
/// 20 mm).
///
/// The band's other edge is the PLC's own move. In joystick mode that is the operator's
/// own motion from the start: the PLC's bypass follows the operator's speed reference
/// whatever the trolley did, so it is the path the PLC would follow after a fault too. In
/// positioning mode the PLC's own move is an acceleration schedule timed from the start
/// (its trapezoid): handed a trolley mid-move that is not on that trapezoid (the daemon's
/// shaped move is 3 m behind it in the cruise), the PLC runs the rest of the schedule from
/// there and ends the trapezoid with the difference as speed (a 2 s velocity lie whose
/// fault lasted 18 s: 2.2 m/s through the PLC's cruise, -0.8 m/s after its braking, 6 m
/// back before the daemon came back). The band is measured against what the PLC really
/// does from the fault: the same run with the daemon's request withdrawn at the first
/// FAULT write (the PLC alone from then on). What the daemon itself does after the
/// recovery is bounded on its own: never more than 0.3 m past the target.
fn mid_move(positioning: bool, band_bound: f64, end_bound: f64) {
    let mode = if positioning {
        "positioning"
    } else {
        "joystick"
    };
    let word = if positioning {
        ENABLE | POSITIONING
    } else {
        ENABLE
    };
    let clean = run_move(positioning, word, None);
    let n = clean.x.len();
    let mut table = format!(
        "| {mode}: glitch 6.5 s into the move, 2 s | first FAULT after [ms] | reason | FAULT cycles | PLC on the daemon after a FAULT write | ACTIVE writes outside the envelope | outside the band of the clean and the PLC's own move [m] | past the end point, the daemon driving [m] | end - clean end [mm] | residual, last 20 s [mm] | \\|v\\| at the end [m/s] |\n|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    );
    let mut problems = Vec::new();
    let (start, clean_end) = (clean.x[0], clean.x[n - 1]);
    let mut worst_band: f64 = 0.0;
    for (signal, c) in mid_move_glitches() {
        let o = run_move(positioning, word, Some((signal, c)));
        // the PLC's own move: from the start (joystick), or from the first FAULT on
        // (positioning; the same as from the start when nothing faulted)
        let plc = if positioning && o.faults > 0 {
            run_move_handed_over(positioning, word, (signal, c))
        } else {
            run_move(positioning, if positioning { POSITIONING } else { 0 }, None)
        };
        let m = n.min(o.x.len()).min(plc.x.len());
        let band = outside_band(&o.x[..m], &clean.x[..m], &plc.x[..m]);
        // joystick: the whole run (the operator's end point is the PLC's too);
        // positioning: once the daemon drives again
        let from = if positioning {
            o.last_fault.map_or(0, |k| k + 1)
        } else {
            0
        };
        let past = past_the_end(&o.x[..m], from, start, clean_end);
        let end = o.x[m - 1] - clean.x[m - 1];
        let name = format!("{mode} {signal} {}", c.label());
        table.push_str(&format!(
            "| {signal} {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:+.1} | {:.1} | {:.4} |\n",
            c.label(),
            o.first_fault
                .map_or("-".into(), |(t, _)| format!("{:.0}", t * 1e3)),
            o.first_fault
                .map_or("-".into(), |(_, f)| f.label().to_string()),
            o.faults,
            o.daemon_after_fault,
            o.outside,
            band,
            past,
            end * 1e3,
            o.residual * 1e3,
            o.end_speed,
        ));
        worst_band = worst_band.max(band);
        if !within(band, band_bound) {
            problems.push(format!(
                "{name}: {band} m outside the band (bound {band_bound})"
            ));
        }
        if !within(past, BAND) {
            problems.push(format!("{name}: {past} m past the end point"));
        }
        if !within(end.abs(), end_bound) {
            problems.push(format!("{name}: ends {end} m from the clean move's end"));
        }
        if !within(o.residual, 0.05) {
            problems.push(format!("{name}: residual {} m", o.residual));
        }
        if o.daemon_after_fault > 0 {
            problems.push(format!("{name}: PLC on the daemon after a FAULT write"));
        }
        if o.outside > 0 {
            problems.push(format!("{name}: {} writes outside the envelope", o.outside));
        }
        if !within(o.end_speed, 0.01) {
            problems.push(format!("{name}: still moving at {} m/s", o.end_speed));
        }
    }
    if band_bound > BAND && within(worst_band, BAND) {
        problems.push(format!(
            "every {mode} row within {BAND} m of the band: the known gap is closed, promote it"
        ));
    }
    println!("{table}");
    assert!(problems.is_empty(), "{}\n{table}", problems.join("\n"));
}

/// A velocity reading whose words are swapped for 3 s on the parked crane, with the sway
/// reading's delay compensated (`controller.observer.sensor_delay` = 0.03 s, the simulated
/// sensor's; docs/tuning.md): a few garbage reads pass validation before the consistency
/// check names them, and on one of them, not driving, the reference was put on the
/// trolley with the observer's acceleration, which the lying velocities had made 0.9 m/s^2.
/// It coasted on at 0.27 m/s while the fault was on, and the rejoin kept it (the path was
/// still moving, so the crane did not count as at rest): the parked trolley was driven
/// 0.80 m after it. Now a reference put on a trolley at rest starts at rest. (With the delay
/// at 0 the garbage fell on other reads, and the row held; the same lie can fall either
/// way.)
#[test]
fn a_velocity_lie_on_the_parked_crane_never_leaves_it_a_path_to_follow() {
    let mut s = settings();
    s.controller.observer.sensor_delay = 0.03;
    let o = parked_row_with(&s, Signal::TrolleyVelocity, Corruption::WordSwap);
    assert!(o.fault.is_some(), "the lie is named: {o:?}");
    assert!(
        within(o.displacement, 0.10) && within(o.sway, 0.05),
        "the parked trolley moved {} m, the payload {} m (0.80 m and 0.35 m before)",
        o.displacement,
        o.sway
    );
}

#[test]
fn mid_move_glitches_in_joystick_mode_stay_in_the_band() {
    mid_move(false, BAND, 0.3);
}

#[test]
fn mid_move_glitches_in_positioning_mode_stay_in_the_band() {
    // A position lie of +50 m used to be 0.81 m outside: the daemon came back ACTIVE
    // while the lie was on, took it for a move of the coordinates and replanned toward
    // the PLC's target in them, then again after the release. Now the fault is held while
    // the coordinates have moved under the target (`daemon::target_frame`): 0.02 m.
    mid_move(true, BAND, 0.02);
}

/// A position lie held 15 s mid-move in positioning mode (+50 m, then released). The
/// reading's coordinates moved under the PLC's target, and which coordinates the target is
/// in cannot be told: the daemon holds the fault (the PLC drives its own move) until the
/// reading is back in the target's coordinates. Before, it came back ACTIVE on the lying
/// reading, replanned from 60 m toward the 40 m target and drove the true trolley from
/// 16 m back to -3.8 m, past where the move began, at up to 2 m/s.
#[test]
fn a_long_position_lie_in_positioning_mode_is_never_driven_toward_the_target() {
    let word = ENABLE | POSITIONING;
    let g = (Signal::TrolleyPosition, Corruption::Step(50.0));
    let o = run_move_for(true, word, Some(g), 15.0, 60.0);
    let (t0, t1) = (MOVE_START + GLITCH_AT, MOVE_START + GLITCH_AT + 15.0);
    let at = |t: f64| o.x[((t / DT).round() as usize).min(o.x.len() - 1)];
    let x0 = at(t0);
    // while the lie lasts: the daemon never drives (the PLC has the trolley) and the
    // trolley is never taken back toward the start by the daemon
    let lowest = (0..((t1 - t0) / DT) as usize)
        .map(|k| at(t0 + k as f64 * DT))
        .fold(f64::INFINITY, f64::min);
    let released = o.first_active_after.unwrap_or(f64::NAN);
    eprintln!(
        "position +50 m for 15 s, positioning: {} FAULT cycles, ACTIVE again {released:.2} s after the lie ended, lowest {lowest:.3} m (at the lie {x0:.3} m), {} writes outside the envelope, PLC on the daemon after a FAULT write {}",
        o.faults, o.outside, o.daemon_after_fault
    );
    assert!(
        o.first_fault
            .is_some_and(|(t, f)| t <= 0.01 && f == inconsistent(Signal::TrolleyPosition)),
        "{:?}",
        o.first_fault
    );
    // the release is a step of the reading back (a fast episode) and the recovery: as
    // parked (docs/safety.md: 1.4 s after a +50 m lie)
    assert!(released <= 2.0, "ACTIVE again {released} s after the lie");
    assert!(lowest >= x0 - 0.3, "driven back to {lowest} m from {x0} m");
    assert_eq!(o.daemon_after_fault, 0);
    assert_eq!(o.outside, 0);
}

/// A sway reading that jumps to an offset and stays there (a sensor knocked on its mount,
/// a camera that locked onto another target) passes every plausibility check once the jump
/// is past. It is taken back only once it agrees with the sensorless estimate, so the law
/// never acts on the offset. Before, it was taken back 2 s after the jump, and a +0.1 rad
/// offset held 10 s in the joystick move drove the trolley 13.3 m beyond where the operator
/// stopped (until the envelope cut it off, FAULT `authority_exceeded` 14 s in).
#[test]
fn a_sway_reading_that_jumps_to_an_offset_and_stays_is_not_taken_back() {
    for positioning in [false, true] {
        let word = if positioning {
            ENABLE | POSITIONING
        } else {
            ENABLE
        };
        let clean = run_move(positioning, word, None);
        for offset in [0.1, -0.05] {
            let o = run_move_for(
                positioning,
                word,
                Some((Signal::SwayAngle, Corruption::Step(offset))),
                30.0,
                RUN,
            );
            let m = clean.x.len().min(o.x.len());
            let apart = o.x[..m]
                .iter()
                .zip(&clean.x[..m])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "positioning {positioning}, sway {offset:+} rad for 30 s: {} FAULT cycles, at most {apart:.3} m from the clean move, residual {:.1} mm, |v| at the end {:.4} m/s",
                o.faults,
                o.residual * 1e3,
                o.end_speed
            );
            assert!(
                apart <= 0.1,
                "{positioning} {offset}: {apart} m from the clean move"
            );
            assert_eq!(o.faults, 0, "{positioning} {offset}: a FAULT");
            assert!(
                o.residual <= 0.05,
                "{positioning} {offset}: residual {}",
                o.residual
            );
            assert!(
                o.end_speed <= 0.01,
                "{positioning} {offset}: moving {}",
                o.end_speed
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// The envelope behind the consistency check

/// The controller alone (no consistency check in front of it: a lie that fooled it, or a
/// fault of the controller's own): a trolley reading 10 m from a parked path, or 2.5 m/s
/// faster than it (beyond the default envelope's 8 m and 2 m/s), is FAULT `authority_exceeded` on that very cycle and the command is the
/// operator's (the PLC's ramp); the path starts again at the trolley afterwards, so the daemon comes
/// back ACTIVE without driving the trolley back. A reading 1 m off stays ACTIVE with a
/// command within the LQR's saturation.
#[test]
fn the_envelope_refuses_what_a_fooled_consistency_check_would_let_through() {
    use antisway::control::{Controller, ControllerInputs, ControllerSettings, FaultReason, Mode};
    use antisway::model::CraneParams;
    let settings = ControllerSettings::default();
    let parked = ControllerInputs {
        trolley_position: 10.0,
        trolley_velocity: 0.0,
        cable_length: 25.0,
        mass: 30e3,
        sway_angle: Some(0.0),
        operator_acceleration: 0.0,
        operator_speed_reference: Some(0.0),
        enable: true,
        ..ControllerInputs::default()
    };
    for (label, lie, refused) in [
        ("position +10 m", (10.0, 0.0), true),
        ("speed +2.5 m/s", (0.0, 2.5), true),
        ("position +1 m", (1.0, 0.0), false),
    ] {
        let mut c = Controller::new(CraneParams::default(), settings.clone(), 0.01).unwrap();
        for _ in 0..300 {
            let o = c.step(&parked, 0.01);
            assert_eq!(o.mode, Mode::Active, "{label}: not ACTIVE before");
        }
        let lying = ControllerInputs {
            trolley_position: parked.trolley_position + lie.0,
            trolley_velocity: lie.1,
            ..parked
        };
        let o = c.step(&lying, 0.01);
        if refused {
            assert_eq!(o.mode, Mode::Fault, "{label}: {o:?}");
            assert_eq!(o.fault, Some(FaultReason::AuthorityExceeded), "{label}");
            // the operator's side: what the PLC's ramp does from the trolley's speed
            assert!(
                o.acceleration.abs() <= settings.operator_ramp.acceleration + 1e-9,
                "{label}: {o:?}"
            );
            assert!(!o.status.active, "{label}");
            // back on the lie (now steady): ACTIVE again after the recovery, the path at
            // the trolley, nothing to drive
            let held = ControllerInputs {
                trolley_velocity: 0.0,
                ..lying
            };
            let mut last = o;
            for _ in 0..400 {
                last = c.step(&held, 0.01);
            }
            assert_eq!(last.mode, Mode::Active, "{label}: {last:?}");
            assert!(last.deviation.position.abs() <= 0.01, "{label}: {last:?}");
            assert!(last.acceleration.abs() <= 0.02, "{label}: {last:?}");
        } else {
            assert_eq!(o.mode, Mode::Active, "{label}: {o:?}");
            assert!(o.acceleration.abs() <= 1.0, "{label}: {o:?}");
        }
    }
}

/// A velocity lie held 10 s mid-move in joystick mode. Until it is named (a stuck velocity:
/// 1.76 s) the law acts on it; the PLC drives meanwhile, and the fault ends once the
/// position increments and the velocity agree again over the consistency check's window
/// (3.0-3.1 s after the lie ended). The PLC's bypass follows the operator's speed, not the
/// operator's path: it keeps the lag the shaper had when the fault began and brakes at the
/// operator's time, so the trolley is 3.2-3.5 m short of the shaped path at the rejoin.
/// The daemon rejoins the path there (a trolley short of both paths, up to half the
/// envelope), damps the swing the bypass left and is taken to the path's end: where the
/// operator stopped. Before, the rejoin dropped the gap beyond `rejoin_distance` (2 m) and
/// moved the operator's end point back with it: 0.22-1.18 m short. Before the agreement
/// release, the slow residual held the fault 43-60 s, the daemon came back on a parked
/// trolley and re-anchored the path on it: 4.1-5.1 m short. (And before the planned
/// return, the saturated feedback crept the trolley back at 8.5 cm/s, still moving 90 s
/// in: at rest from 100 s is asserted.)
#[test]
fn a_long_velocity_lie_mid_move_ends_at_rest_where_the_operator_stopped() {
    let clean = run_move_for(false, ENABLE, None, GLITCH_FOR, 120.0);
    let clean_end = clean.x[clean.x.len() - 1];
    for c in [
        Corruption::Step(0.5),
        Corruption::Stuck,
        Corruption::Scale(1.5),
    ] {
        let o = run_move_for(
            false,
            ENABLE,
            Some((Signal::TrolleyVelocity, c)),
            10.0,
            120.0,
        );
        let m = clean.x.len().min(o.x.len());
        let end = o.x[m - 1] - clean.x[m - 1];
        // how far the trolley ever went past the clean end (the move is in +x)
        let beyond = farthest(&o) - clean_end;
        // the largest mean speed over 0.5 s windows from 100 s to the end (one position a
        // cycle)
        let at = |t: f64| o.x[((t / DT).round() as usize).min(o.x.len() - 1)];
        let v_late = (0..39)
            .map(|k| {
                let t = 100.0 + 0.5 * k as f64;
                ((at(t + 0.5) - at(t)) / 0.5).abs()
            })
            .fold(0.0, f64::max);
        let released = o.last_fault_after.unwrap_or(f64::NAN);
        eprintln!(
            "velocity {} for 10 s: {} FAULT cycles, the last {released:.2} s after the lie ended, |v| after 100 s {:.4} m/s, end {end:+.3} m from the clean end, at most {beyond:+.3} m past it, residual {:.1} mm, |v| at the end {:.4} m/s, {} writes outside the envelope",
            c.label(),
            o.faults,
            v_late,
            o.residual * 1e3,
            o.end_speed,
            o.outside
        );
        // The fault ends once the signals agree again (the consistency check's 2 s window,
        // 1 s of agreement, the recovery's hysteresis): before, the slow residual held it
        // 43-60 s after the lie ended.
        assert!(
            released <= 4.0,
            "{}: FAULT until {released} s after the lie ended",
            c.label()
        );
        assert!(
            v_late <= 0.01,
            "{}: moving {v_late} m/s after 100 s",
            c.label()
        );
        assert_ends_at_rest_within_the_envelope(&o, &c.label());
        assert!(end.abs() <= 0.05, "{}: ends {end} m off", c.label());
        assert!(beyond <= 0.05, "{}: {beyond} m past the end", c.label());
    }
}

/// An encoder that slips mid-move (its reading drifts 0.3 m/s away from what the velocity
/// says for 2 s) and then counts true again from the offset it reached: the drift is named
/// (1.46-1.48 s), and the position reading is blamed for it, not the velocity: the PLC had
/// forwarded the daemon's command for a window and the velocity followed it through the
/// drive model (a velocity that lied leaves the same position residual, and contradicts
/// the drive as much). Once the readings agree again the operator's path moves into the
/// reading's new coordinates by the slip, and the true trolley ends where the clean run
/// does. Before that vote, it ended 0.60 m off, by the slip.
#[test]
fn an_encoder_that_slipped_mid_move_ends_where_the_operator_stopped() {
    let clean = run_move_for(false, ENABLE, None, GLITCH_FOR, 120.0);
    for rate in [0.3, -0.3] {
        let c = Corruption::Slip(rate, 2.0);
        let o = run_move_for(
            false,
            ENABLE,
            Some((Signal::TrolleyPosition, c)),
            1000.0,
            120.0,
        );
        let m = clean.x.len().min(o.x.len());
        let end = o.x[m - 1] - clean.x[m - 1];
        eprintln!(
            "position {}: first FAULT {:?}, {} FAULT cycles, end {end:+.3} m from the clean end, residual {:.1} mm",
            c.label(),
            o.first_fault,
            o.faults,
            o.residual * 1e3
        );
        assert!(
            o.first_fault
                .is_some_and(|(t, f)| t <= 1.6 && f == inconsistent(Signal::TrolleyPosition)),
            "{}: {:?}",
            c.label(),
            o.first_fault
        );
        assert!(o.residual <= 0.05, "{}: residual {}", c.label(), o.residual);
        assert!(o.end_speed <= 0.01, "{}: moving {}", c.label(), o.end_speed);
        assert_eq!(o.outside, 0, "{}: writes outside the envelope", c.label());
        assert_eq!(o.daemon_after_fault, 0, "{}: PLC on the daemon", c.label());
        // the slip is 0.6 m; the reckoning on the velocity through the episode is exact
        // here (the simulated velocity has the encoder's scale)
        assert!(end.abs() <= 0.05, "{}: ends {end} m off", c.label());
    }
}

/// How long the long positioning fault's run lasts [s].
const LONG_RUN: f64 = 150.0;

/// What a long positioning fault leaves: the trolley's span, where it ends, and the
/// largest swing (payload offset) from 40 s on (the fastest 1 s mean speed from 40 to
/// 70 s is printed).
struct LongFault {
    lo: f64,
    hi: f64,
    end: f64,
    late_swing: f64,
    run: MoveRun,
}

/// A NaN rope length held 15 s from 6.5 s into the standard positioning move (target
/// 40 m), a [`LONG_RUN`] run, against the simulated PLC whose positioning is `plc`.
fn long_positioning_fault(plc: PlcPositioning) -> LongFault {
    let mut s = Settings::default();
    s.sim.plc_positioning = plc;
    let word = ENABLE | POSITIONING;
    let o = run_move_with(
        s,
        true,
        word,
        Some((Signal::CableLength, Corruption::Nan)),
        15.0,
        LONG_RUN,
        false,
    );
    let swing = &o.swing;
    let at = |t: f64| o.x[((t / DT).round() as usize).min(o.x.len() - 1)];
    let (lo, hi) =
        o.x.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
    let late = (40..69)
        .map(|k| (at(k as f64 + 1.0) - at(k as f64)).abs())
        .fold(0.0, f64::max);
    let from = ((40.0 / DT).round() as usize).min(swing.len());
    let late_swing = swing[from..].iter().fold(0.0, |m: f64, &y| m.max(y.abs()));
    let end = o.x.last().copied().unwrap_or(f64::NAN);
    eprintln!(
        "rope length NaN for 15 s, positioning, PLC {plc:?}: {} FAULT cycles, trolley within {lo:.2}..{hi:.2} m, ends at {end:.3} m ({:.4} m/s, load {:.0} mm in the last 20 s), fastest 1 s from 40 to 70 s {late:.2} m/s, swing after 40 s up to {late_swing:.2} m, {} writes outside the envelope",
        o.faults, o.end_speed, o.residual * 1e3, o.outside
    );
    LongFault {
        lo,
        hi,
        end,
        late_swing,
        run: o,
    }
}

/// A NaN rope length held 15 s mid-move in positioning mode, against both simulated
/// PLCs. By default the PLC's own positioning move is its acceleration schedule timed from
/// the start (open loop): handed the trolley mid-way it ends the schedule with the
/// difference as speed and drives back toward the start. Back ACTIVE, the daemon found no
/// sway-free plan to the target from there and stopped; its saturated feedback pumped the
/// swing (11.9 m by 70 s) until the envelope ended it, and the PLC's schedule drove again:
/// the trolley hunted for the rest of the run. Against a PLC that drives to the target
/// from the state it is handed (`sim.plc_positioning = "from_state"`), the trolley came to
/// rest on the target with a 2.2 m swing, which the daemon pumped to 9.8 m, taking the
/// trolley 8 m past the target. Now the swing terms stay within the acceleration limit
/// at rest and a target refused is planned again once the load is still: the trolley
/// never leaves the move's span and ends at rest on the target, the load still.
#[test]
fn a_long_positioning_fault_ends_at_rest_on_the_target() {
    for plc in [PlcPositioning::Schedule, PlcPositioning::FromState] {
        let f = long_positioning_fault(plc);
        assert!(
            f.lo >= -0.05 && f.hi <= 40.3,
            "{plc:?}: left the move's span: {}..{}",
            f.lo,
            f.hi
        );
        assert_eq!(f.run.daemon_after_fault, 0, "{plc:?}");
        assert_eq!(f.run.outside, 0, "{plc:?}");
        assert!((f.end - 40.0).abs() <= 0.02, "{plc:?}: ends at {}", f.end);
        assert!(f.run.end_speed <= 0.01, "{plc:?}: {}", f.run.end_speed);
        assert!(f.run.residual <= 0.05, "{plc:?}: {}", f.run.residual);
        // never pumped: at most what the PLC's own moves left (3.4 m, the schedule PLC)
        assert!(f.late_swing <= 3.5, "{plc:?}: swing {}", f.late_swing);
    }
}

/// The standard move driven by the PLC alone (anti-sway off, control word 0) leaves the
/// load swinging about the parked trolley; anti-sway is then enabled at 35 s. Returns the
/// largest swing before, the largest trolley travel from where it was parked, the fastest
/// mean speed over 1 s windows in the last 20 s of a 100 s run, and the time after the
/// enable from which the load stays within 50 mm.
fn enable_on_a_swinging_load(positioning: bool) -> (f64, f64, f64, Option<f64>) {
    let mut s = Settings::default();
    s.sim.control_word = 0;
    let sc = apply_overrides(standard_move(positioning), &s.sim);
    let mut h = Harness::with_scenario(&s, &sc).unwrap();
    h.run(25.0);
    let mut swing: f64 = 0.0;
    while h.time() < 35.0 {
        h.cycle();
        swing = swing.max(h.snapshot().truth.lateral_offset.abs());
    }
    let x0 = h.snapshot().truth.trolley.position;
    h.set_control_word(if positioning {
        ENABLE | POSITIONING
    } else {
        ENABLE
    });
    let mut travel: f64 = 0.0;
    let mut xs = Vec::new();
    let mut left: f64 = 0.0;
    let mut below = None;
    while h.time() < 100.0 {
        h.cycle();
        let tr = h.snapshot().truth;
        let x = tr.trolley.position;
        travel = travel.max((x - x0).abs());
        xs.push(x);
        if h.time() >= 80.0 {
            left = left.max(tr.lateral_offset.abs());
        }
        if tr.lateral_offset.abs() > 0.05 {
            below = None;
        } else if below.is_none() {
            below = Some(h.time() - 35.0);
        }
    }
    let per_s = (1.0 / DT).round() as usize;
    let late = xs[xs.len().saturating_sub(20 * per_s)..]
        .windows(per_s + 1)
        .map(|w| (w[per_s] - w[0]).abs())
        .fold(0.0, f64::max);
    let mode = if positioning {
        "positioning"
    } else {
        "joystick"
    };
    eprintln!(
        "{mode}: enabled on a parked load swinging {swing:.2} m: the trolley travels up to {travel:.2} m, fastest 1 s in the last 20 s {late:.3} m/s, the load within 50 mm from {below:?} s after the enable, {:.0} mm in the last 20 s", left * 1e3
    );
    (swing, travel, late, below)
}

/// Anti-sway enabled on a parked trolley whose load swings 4.2 m (what the standard move
/// leaves without anti-sway). The LQR damps the swing through its speed loop; saturated at
/// the acceleration limit it lagged the sway and, in joystick mode, damped it by driving
/// the trolley 6.6 m and then crept 4 m further at 8 cm/s for 35 s; in positioning mode
/// the plan from that state took the trolley 20 m back. With the swing terms scaled to the
/// acceleration limit while the operator is at rest, the trolley travels 0.8 m and the load
/// is within 50 mm 26 s after the enable, in both modes.
#[test]
fn enabled_on_a_swinging_load_the_trolley_stays_put_and_damps_it() {
    for positioning in [false, true] {
        let (swing, travel, late, below) = enable_on_a_swinging_load(positioning);
        assert!(swing >= 2.0, "the bypass move left only {swing} m of swing");
        assert!(travel <= 1.5, "{positioning}: travelled {travel} m");
        assert!(late <= 0.01, "{positioning}: still moving at {late} m/s");
        assert!(
            below.is_some_and(|t| t <= 40.0),
            "{positioning}: the load within 50 mm only from {below:?} s"
        );
    }
}

/// A PLC that re-homes the trolley encoder (+50 m, for good) with the crane at rest on a
/// positioning target it still requests: a fault episode and a clean recovery, never
/// motion.
#[test]
fn a_re_homed_encoder_at_rest_on_a_positioning_target_is_never_motion() {
    let mut s = Settings::default();
    s.sim.control_word = ENABLE | POSITIONING;
    let sc = apply_overrides(standard_move(true), &s.sim);
    let mut h = Harness::with_scenario(&s, &sc).unwrap();
    h.run(45.0);
    let x0 = h.snapshot().truth.trolley.position;
    let t0 = h.time();
    let mut moved: f64 = 0.0;
    let mut faulted = false;
    let mut active_again = None;
    while h.time() < t0 + 20.0 {
        let x = true_value(&h, Signal::TrolleyPosition);
        h.force(Signal::TrolleyPosition, Value::Number(x + 50.0));
        let r = h.cycle();
        faulted |= r.fault.is_some();
        if faulted && active(&r) && active_again.is_none() {
            active_again = Some(h.time() - t0);
        }
        moved = moved.max((h.snapshot().truth.trolley.position - x0).abs());
    }
    eprintln!("re-homed at rest on the target (positioning): faulted {faulted}, ACTIVE again after {active_again:?} s, true motion {:.1} mm", moved * 1e3);
    assert!(faulted, "the step was not seen");
    assert!(active_again.is_some_and(|t| t <= 2.0), "{active_again:?}");
    assert!(moved <= 0.10, "moved {moved} m");
}

/// The same 10 s velocity lies in a positioning move. The PLC's bypass runs its own
/// positioning move through the lie and brakes on what it reads; once the readings agree
/// again the daemon replans toward the target from the trolley's state. The stepped lie
/// leaves the load swinging 3.2 m at 25.3 m of a 40 m move: it is damped there within the
/// feedback's positioning weight (about 0.5 m of swing per period, the trolley within
/// 0.17 m of the reference) before the move resumes, at rest on the target about 113 s
/// into the run (docs/safety.md, "A long positioning fault"). Asserted: on the target, at
/// rest, the load still at the end, and never past the target on the way.
#[test]
fn a_long_velocity_lie_in_a_positioning_move_ends_at_rest_on_the_target() {
    const RUN: f64 = 150.0;
    let clean = run_move_for(true, ENABLE, None, GLITCH_FOR, RUN);
    let target = clean.x[clean.x.len() - 1];
    for c in [
        Corruption::Step(0.5),
        Corruption::Stuck,
        Corruption::Scale(1.5),
    ] {
        let o = run_move_for(true, ENABLE, Some((Signal::TrolleyVelocity, c)), 10.0, RUN);
        let end = o.x[o.x.len() - 1] - target;
        let beyond = farthest(&o) - target;
        eprintln!(
            "positioning, velocity {} for 10 s: end {end:+.3} m from the target, at most {beyond:+.3} m past it, residual {:.1} mm, |v| at the end {:.4} m/s, {} writes outside the envelope",
            c.label(),
            o.residual * 1e3,
            o.end_speed,
            o.outside
        );
        assert!(end.abs() <= 0.02, "{}: ends {end} m off", c.label());
        assert!(beyond <= 0.05, "{}: {beyond} m past the target", c.label());
        assert_ends_at_rest_within_the_envelope(&o, &c.label());
    }
}

/// The farthest the true trolley went in +x over a run [m].
fn farthest(o: &MoveRun) -> f64 {
    o.x.iter().fold(f64::NEG_INFINITY, |a, &x| a.max(x))
}

/// A run after a fault ends at rest (1 cm/s), the load still (50 mm over the last 20 s),
/// with no write outside the envelope and the PLC never on the daemon after a FAULT write.
fn assert_ends_at_rest_within_the_envelope(o: &MoveRun, label: &str) {
    assert!(o.end_speed <= 0.01, "{label}: moving {} m/s", o.end_speed);
    assert!(o.residual <= 0.05, "{label}: residual {}", o.residual);
    assert_eq!(o.outside, 0, "{label}: writes outside the envelope");
    assert_eq!(o.daemon_after_fault, 0, "{label}: PLC on the daemon");
}
