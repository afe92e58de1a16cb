//! The operator's intent, exactly: the joystick's speed reference through the PLC's ramp is
//! the operator's own motion, and whatever happens in between (a fault mid-move, a bypass,
//! SHADOW), a released joystick brings the crane to rest where that motion ends.
//!
//! Everything runs in the deterministic harness: the daemon's cycle core and the simulated
//! PLC (the plant's nonlinear model, its drive, the PLC's own ramp and speed loop) exchange
//! one register image in virtual time, so the trolley and payload measured are the true
//! ones. The fault is the PLC's cable-length reading going NaN (the simulator's panel fault
//! bit), as the field report had it: the daemon writes bypass, the PLC drives from its own
//! ramp "from where the trolley is", and the daemon comes back by itself.

use crate::standard_move::standard_move;

use antisway::model::{elastic_omega_sq, CraneParams, Frequencies};
use antisway::plc::StatusWord;
use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::plc_logic::DriveSource;
use antisway::sim::scenario::OperatorInterface;
use antisway::sim::score::{compute, target_score, Sample, Score, ScoreSpec, TargetScore};
use antisway::sim::sim_registers::faults;
use antisway::sim::simulated_plc::apply_overrides;
use antisway::sim::Scenario;

const ENABLE: u16 = 0b001;
const SHADOW: u16 = 0b010;

/// Start of the move [s] (a 2 s pause first).
const MOVE_START: f64 = 2.0;
/// The joystick is released 13.33 s into the 40 m move (the start of the trapezoid's
/// deceleration); the PLC's ramp (0.5 m/s^2) then takes 6 s to bring 3 m/s to rest.
const RELEASE: f64 = 13.33;
const RAMP: f64 = 6.0;
/// The standard move's target (positioning mode) [m].
const TARGET: f64 = 40.0;

/// The standard move (`standard_move`) with this operator interface.
fn scenario(interface: OperatorInterface, positioning: bool) -> Scenario {
    let mut s = standard_move(positioning);
    s.operator.interface = interface;
    s
}

/// One sway period at 25 m / 50 t [s].
fn period() -> f64 {
    Frequencies::from_omega_sq(elastic_omega_sq(&CraneParams::default(), 25.0, 50e3)).period
}

/// What one run did.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    score: Score,
    target: TargetScore,
    /// Where the operator's own motion ends [m].
    operator_end: f64,
    /// |trolley speed| one period plus the ramp time after the release, and the largest
    /// from then to the end [m/s].
    speed_at_rest_time: f64,
    speed_after: f64,
    /// |trolley speed| at the end of the run (100 s) [m/s].
    end_speed: f64,
    /// FAULT cycles, and cycles the daemon drove the trolley after the fault.
    fault_cycles: usize,
    daemon_after: usize,
    /// Largest acceleration command written (finite) [m/s^2].
    max_command: f64,
}

impl Outcome {
    /// Trolley end minus the operator's own motion's end [m].
    fn end_gap(&self) -> f64 {
        self.score.final_position_error
    }
}

/// The standard move with the cable length NaN for `fault_for` seconds from `fault_at`
/// after the move start (no fault with `fault_for` = 0), the PLC's control word `word`
/// (changed to `then` at `switch_at` after the move start, if given).
fn run(
    interface: OperatorInterface,
    positioning: bool,
    fault: (f64, f64),
    word: u16,
    switch: Option<(f64, u16)>,
) -> Outcome {
    run_late(interface, positioning, fault, word, switch, Late::OnTime)
}

/// How the cycles during the fault run.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Late {
    /// Every cycle on its tick.
    OnTime,
    /// The cable length NaN, and every faulted cycle this many ticks late (a stalled host).
    Stalled(u64),
    /// No cable fault: the PLC drops its replies for the fault's time, and every read
    /// waits this many ticks for its timeout.
    Timeouts(u64),
}

/// As [`run`], with the fault's cycles late as `late` says.
fn run_late(
    interface: OperatorInterface,
    positioning: bool,
    (fault_at, fault_for): (f64, f64),
    word: u16,
    switch: Option<(f64, u16)>,
    late: Late,
) -> Outcome {
    let mut s = Settings::default();
    s.sim.control_word = word;
    let sc = apply_overrides(scenario(interface, positioning), &s.sim);
    let mut h = Harness::with_scenario(&s, &sc).unwrap();
    let (t0, t1) = (MOVE_START + fault_at, MOVE_START + fault_at + fault_for);
    let rest_time = MOVE_START + RELEASE + RAMP + period();
    let (mut samples, mut fault_cycles, mut daemon_after) = (Vec::new(), 0, 0);
    let (mut speed_at_rest_time, mut speed_after, mut max_command) = (f64::NAN, 0.0_f64, 0.0_f64);
    let mut switched = false;
    while h.time() < 100.0 {
        let t = h.time();
        if let Some((at, then)) = switch {
            if !switched && t >= MOVE_START + at {
                h.set_control_word(then);
                switched = true;
            }
        }
        let injecting = fault_for > 0.0 && t >= t0 && t < t1;
        let cable = injecting && !matches!(late, Late::Timeouts(_));
        h.set_faults(if cable { faults::CABLE_NAN } else { 0 });
        if injecting && matches!(late, Late::Timeouts(_)) {
            h.drop_replies(1);
        }
        let r = h.cycle();
        match late {
            Late::Stalled(n) | Late::Timeouts(n) if injecting => h.skip_ticks(n),
            _ => {}
        }
        if r.outputs.status_word.has(StatusWord::FAULT) {
            fault_cycles += 1;
        }
        let c = r.outputs.acceleration_command;
        assert!(c.is_finite(), "a non-finite command at {t}");
        max_command = max_command.max(c.abs());
        let snap = h.snapshot();
        let tr = snap.truth;
        if t > t1 && snap.source == DriveSource::Daemon {
            daemon_after += 1;
        }
        if t >= rest_time {
            if speed_at_rest_time.is_nan() {
                speed_at_rest_time = tr.trolley.velocity.abs();
            }
            speed_after = speed_after.max(tr.trolley.velocity.abs());
        }
        samples.push(Sample {
            t: snap.time,
            trolley_position: tr.trolley.position,
            trolley_velocity: tr.trolley.velocity,
            command: snap.drive_command,
            operator_acceleration: snap.operator_demand,
            lateral_offset: tr.lateral_offset,
            sway_angle: tr.sway_angle,
            sway_angle_used: f64::NAN,
            frequency_hz: f64::NAN,
            cable_length: tr.cable_length,
            mass: tr.mass,
            operator_position: tr.operator_position,
        });
    }
    let spec = ScoreSpec {
        move_start: MOVE_START,
        gust_end: None,
        stop_speed: 0.05,
        settle_band: 0.05,
        operator_move_time: RELEASE + RAMP,
    };
    let mut score = compute(&samples, &spec);
    score.period_at_stop = period();
    let target = target_score(&samples, MOVE_START, 1.0, TARGET);
    Outcome {
        score,
        target,
        operator_end: samples.last().map_or(f64::NAN, |s| s.operator_position),
        speed_at_rest_time,
        speed_after,
        end_speed: samples
            .last()
            .map_or(f64::NAN, |s| s.trolley_velocity.abs()),
        fault_cycles,
        daemon_after,
        max_command,
    }
}

fn print_row(label: &str, at: f64, dur: f64, o: &Outcome) {
    eprintln!(
        "| {label} | {at} | {dur} | {} | {:+.3} | {:+.3} | {:.3} | {:.3} | {:.0} | {:.2} |",
        o.fault_cycles,
        o.end_gap(),
        o.target.end_error,
        o.speed_at_rest_time,
        o.speed_after,
        o.score.residual_sway * 1e3,
        o.score.stop_time - MOVE_START,
    );
}

fn header() {
    eprintln!(
        "| case | fault at [s into the move] | for [s] | FAULT cycles | end - operator's end [m] | end - target [m] | |v| at release + ramp + T [m/s] | max |v| after [m/s] | residual 5-30 s after the stop [mm] | stop [s into the move] |"
    );
    eprintln!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
}

/// The field report's runaway: a 0.2 s fault 3 s, 6.5 s and 7.5 s into a joystick move.
/// Before, the trolley ran on at 0.82 m/s once the operator had stopped. Now it is at rest
/// one period plus the ramp time after the reference ends, within 0.3 m of where the
/// operator's own motion ends, with the residual within the tender's 50 mm.
#[test]
fn a_short_fault_mid_move_leaves_no_runaway_and_ends_where_the_operator_did() {
    header();
    let base = run(
        OperatorInterface::SpeedReference,
        false,
        (0.0, 0.0),
        ENABLE,
        None,
    );
    print_row("no fault", 0.0, 0.0, &base);
    assert_eq!(base.fault_cycles, 0);
    for at in [3.0, 6.5, 7.5] {
        let o = run(
            OperatorInterface::SpeedReference,
            false,
            (at, 0.2),
            ENABLE,
            None,
        );
        print_row("joystick, speed reference", at, 0.2, &o);
        assert!(o.fault_cycles > 0, "the fault was not seen: {o:?}");
        assert!(o.daemon_after > 0, "the daemon never drove again: {o:?}");
        assert!(o.speed_at_rest_time <= 0.02, "{at}: still moving: {o:?}");
        assert!(o.speed_after <= 0.02, "{at}: moving again: {o:?}");
        assert!(o.end_gap().abs() <= 0.3, "{at}: {o:?}");
        assert!(o.score.residual_sway <= 0.05, "{at}: {o:?}");
        assert!((o.operator_end - TARGET).abs() <= 0.01, "{o:?}");
    }
}

/// A fault whose cycles run late: the host stalls the cycle thread while the cable length
/// is NaN, or every read waits for its timeout while the PLC drops its replies (the
/// runner skips the ticks a slow cycle missed). The operator's path is carried through
/// the fault on the time that passed, not on one period per faulted cycle, so the crane
/// ends where the operator's own motion does, as with on-time cycles. (Before: a 1 s
/// episode of 40 ms timeouts lost 0.75 s of the operator's motion, and the trolley
/// stopped 2 m short of where the operator had stopped it.)
#[test]
fn a_fault_whose_cycles_run_late_still_ends_where_the_operator_did() {
    header();
    let mut worst = 0.0_f64;
    for (late, label) in [
        (Late::Stalled(3), "cable NaN, each cycle 3 ticks late"),
        (Late::Timeouts(3), "replies dropped, 30 ms timeouts"),
        (Late::Timeouts(9), "replies dropped, 90 ms timeouts"),
    ] {
        for at in [3.0, 7.5] {
            for dur in [0.2, 1.0] {
                let o = run_late(
                    OperatorInterface::SpeedReference,
                    false,
                    (at, dur),
                    ENABLE,
                    None,
                    late,
                );
                print_row(label, at, dur, &o);
                assert!(o.fault_cycles > 0, "{label} {at} {dur}: not seen");
                assert!(o.daemon_after > 0, "{label} {at} {dur}: never drove again");
                assert!(o.end_speed <= 0.02, "{label} {at} {dur}: {o:?}");
                assert!(o.score.residual_sway <= 0.05, "{label} {at} {dur}: {o:?}");
                worst = worst.max(o.end_gap().abs());
                assert!(o.end_gap().abs() <= 0.3, "{label} {at} {dur}: {o:?}");
            }
        }
    }
    eprintln!("worst end - operator's end: {worst:.3} m");
}

/// Every phase of a joystick move (accelerating, cruising, braking, stopped) x faults of
/// 0.05 to 2 s, with the speed reference and with an acceleration-only PLC: never a speed
/// the operator did not ask for, at rest where the operator's own motion ends (within
/// 0.3 m), residual within 50 mm. Short faults (<= 0.2 s) outside the braking phase leave
/// the trolley at rest one period plus the ramp time after the joystick is released.
///
/// Known gap (docs/control.md): a fault of 1-2 s, or one in the braking phase, lets the
/// PLC's unshaped ramp swing the load (up to 2.7 m). The return is then planned from the
/// trolley's state once the operator and the path are at rest (sway-free, to the path's
/// end), so the trolley is still moving one period plus the ramp time after the release
/// (up to 0.28 m/s) and at rest up to 44.6 s into the move instead of 22.7 s (before the
/// planned return: up to 67 s, creeping at the saturated feedback's 9 cm/s).
#[test]
fn faults_at_every_phase_of_a_joystick_move_end_at_rest_where_the_operator_did() {
    header();
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    let (mut gap_speed, mut gap_stop) = (0.0_f64, 0.0_f64);
    for (interface, label) in [
        (
            OperatorInterface::SpeedReference,
            "joystick, speed reference",
        ),
        (
            OperatorInterface::Acceleration,
            "joystick, acceleration demand",
        ),
    ] {
        for at in [1.0, 3.0, 6.5, 7.5, 15.0, 22.0] {
            for dur in [0.05, 0.2, 1.0, 2.0] {
                let o = run(interface, false, (at, dur), ENABLE, None);
                print_row(label, at, dur, &o);
                assert!(o.fault_cycles > 0, "{label} {at} {dur}: not seen");
                assert!(o.daemon_after > 0, "{label} {at} {dur}: never drove again");
                worst.0 = worst.0.max(o.end_gap().abs());
                worst.2 = worst.2.max(o.score.residual_sway);
                worst.3 = worst.3.max(o.end_speed);
                if dur <= 0.2 && at != 15.0 {
                    worst.1 = worst.1.max(o.speed_at_rest_time);
                } else {
                    gap_speed = gap_speed.max(o.speed_at_rest_time);
                    gap_stop = gap_stop.max(o.score.stop_time - MOVE_START);
                }
            }
        }
    }
    eprintln!(
        "worst: end {:.3} m, |v| at rest time {:.3} m/s (known gap: {gap_speed:.3}, at rest {gap_stop:.2} s into the move), residual {:.0} mm, |v| at the end {:.4} m/s",
        worst.0,
        worst.1,
        worst.2 * 1e3,
        worst.3
    );
    assert!(worst.0 <= 0.3, "{worst:?}");
    assert!(worst.1 <= 0.02, "{worst:?}");
    assert!(worst.2 <= 0.05, "{worst:?}");
    assert!(worst.3 <= 0.02, "{worst:?}");
    // The known gap: bounded, and this fails once it is closed (then tighten the test).
    assert!(
        gap_stop <= 45.0,
        "known gap grew: at rest {gap_stop} s into the move"
    );
    assert!(gap_speed <= 0.3, "known gap grew: {gap_speed} m/s");
    assert!(
        gap_speed > 0.02,
        "known gap closed ({gap_speed} m/s): update the test and docs"
    );
}

/// The same faults during a positioning move: the return replans from the measured state;
/// the trolley ends on the target (within 20 mm) with the residual within 50 mm.
#[test]
fn faults_at_every_phase_of_a_positioning_move_end_on_the_target() {
    header();
    let mut worst = (0.0_f64, 0.0_f64);
    for at in [1.0, 3.0, 6.5, 7.5, 15.0, 22.0] {
        for dur in [0.05, 0.2, 1.0, 2.0] {
            let o = run(
                OperatorInterface::SpeedReference,
                true,
                (at, dur),
                ENABLE,
                None,
            );
            print_row("positioning", at, dur, &o);
            assert!(o.fault_cycles > 0, "{at} {dur}: not seen");
            worst.0 = worst.0.max(o.target.end_error.abs());
            worst.1 = worst.1.max(o.score.residual_sway);
        }
    }
    eprintln!(
        "worst: end error {:.3} m, residual {:.0} mm",
        worst.0,
        worst.1 * 1e3
    );
    assert!(worst.0 <= 0.02, "{worst:?}");
    assert!(worst.1 <= 0.05, "{worst:?}");
}

/// SHADOW or OFF (the PLC drives the operator's raw ramp) switched to ACTIVE mid-move, and
/// ACTIVE switched to SHADOW mid-move: at rest at the end, no command beyond the limits.
///
/// Entering ACTIVE mid-move, the reference path (the shaped operator motion, which lags
/// the raw ramp by the shaper's mean delay T/6 x the speed) starts at most
/// `controller.authority.rejoin_distance` (2 m) behind the trolley: the trolley is held
/// back by up to 2 m and the rest of the lag shows at the end, as a stop beyond the
/// operator's raw one by at most T/6 x 3 m/s - 2 m (3 m at 25 m of rope). Leaving ACTIVE
/// mid-move, the PLC's ramp takes over from where the trolley is, so the trolley keeps the
/// shaper's lag (it stops short of the raw ramp's end by up to T/6 x the speed) and the
/// PLC's unshaped stop swings the load: that is the PLC's, not the daemon's.
#[test]
fn shadow_and_active_hand_overs_mid_move_end_at_rest() {
    header();
    let lag = period() / 6.0 * 3.0;
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
    for (word, then, label) in [
        (ENABLE | SHADOW, ENABLE, "SHADOW -> ACTIVE"),
        (0, ENABLE, "OFF -> ACTIVE"),
        (ENABLE, ENABLE | SHADOW, "ACTIVE -> SHADOW"),
    ] {
        for at in [3.0, 7.5, 15.0] {
            let o = run(
                OperatorInterface::SpeedReference,
                false,
                (0.0, 0.0),
                word,
                Some((at, then)),
            );
            print_row(label, at, 0.0, &o);
            worst.0 = worst.0.max(o.end_speed);
            if then == ENABLE {
                worst.1 = worst.1.max(o.end_gap());
                assert!(o.end_gap() >= -0.3, "{label} {at}: {o:?}");
                assert!(o.score.residual_sway <= 0.05, "{label} {at}: {o:?}");
            } else {
                worst.2 = worst.2.max(-o.end_gap());
            }
            assert!(o.max_command <= 1.0, "{label} {at}: {o:?}");
        }
    }
    eprintln!(
        "worst: |v| at the end {:.4} m/s, entering ACTIVE ends {:.2} m beyond (bound {:.2}), leaving it {:.2} m short (bound {:.2})",
        worst.0,
        worst.1,
        lag - 2.0 + 0.3,
        worst.2,
        lag + 0.3
    );
    assert!(worst.0 <= 0.02, "{worst:?}");
    assert!(worst.1 <= lag - 2.0 + 0.3, "{worst:?}");
    assert!(worst.2 <= lag + 0.3, "{worst:?}");
}

/// A random joystick program (one or two travels of 3-50 m at 1-3 m/s, rope 15-35 m,
/// 20-80 t) with a random fault (0.05-2 s, anywhere from the start to after the stop).
struct Case {
    text: String,
    length: f64,
    mass: f64,
    fault: (f64, f64),
    travels: usize,
}

fn case_text(length: f64, mass: f64, travels: &[(f64, f64)]) -> String {
    let mut t = format!(
        "name = \"random\"\nseed = 3\n[payload]\nmass = {mass}\n[hoist]\ninitial_length = {length}\n\
         [sensor]\nnoise = 0.0005\nlatency = 0.02\nsample_period = 0.02\n[load_cell]\nnoise = 200.0\n\
         [[operator.steps]]\nwait = 2.0\n"
    );
    for (i, (d, v)) in travels.iter().enumerate() {
        if i > 0 {
            t.push_str("[[operator.steps]]\nwait = 3.0\n");
        }
        t.push_str(&format!(
            "[[operator.steps]]\ntravel = {{ distance = {d}, speed = {v}, acceleration = 0.5 }}\n"
        ));
    }
    t
}

/// Runs a case; returns (|v| one period after the last travel's end, |v| at the end, end
/// minus the operator's end, largest payload offset over the last 10 s, largest |command|).
fn run_case(c: &Case) -> (f64, f64, f64, f64, f64) {
    let mut s = Settings::default();
    s.sim.control_word = ENABLE;
    let sc = Scenario::from_toml_str(&c.text, "random").unwrap();
    let sc = apply_overrides(sc, &s.sim);
    let mut h = Harness::with_scenario(&s, &sc).unwrap();
    let t_period =
        Frequencies::from_omega_sq(elastic_omega_sq(&CraneParams::default(), c.length, c.mass))
            .period;
    let end_of_moves = {
        let p = antisway::sim::Plant::new(&sc).unwrap();
        p.operator().last_travel_end()
    };
    let rest_time = end_of_moves + t_period;
    let until = end_of_moves + 60.0;
    let (t0, t1) = (c.fault.0, c.fault.0 + c.fault.1);
    let (mut v_rest, mut last_offset, mut max_cmd) = (f64::NAN, 0.0_f64, 0.0_f64);
    let mut last = None;
    while h.time() < until {
        let t = h.time();
        h.set_faults(if t >= t0 && t < t1 {
            faults::CABLE_NAN
        } else {
            0
        });
        let r = h.cycle();
        let cmd = r.outputs.acceleration_command;
        max_cmd = max_cmd.max(if cmd.is_finite() {
            cmd.abs()
        } else {
            f64::INFINITY
        });
        let snap = h.snapshot();
        if t >= rest_time && v_rest.is_nan() {
            v_rest = snap.truth.trolley.velocity.abs();
        }
        if t >= until - 10.0 {
            last_offset = last_offset.max(snap.truth.lateral_offset.abs());
        }
        last = Some(snap.truth);
    }
    let tr = last.unwrap();
    (
        v_rest,
        tr.trolley.velocity.abs(),
        tr.trolley.position - tr.operator_position,
        last_offset,
        max_cmd,
    )
}

/// A program as the property draws it: the fault starts at the fraction `fault_at` of
/// (last travel end + 5 s) and lasts `dur` [s]. Also returns that last travel end [s].
fn found_case(
    length: f64,
    mass: f64,
    travels: &[(f64, f64)],
    fault_at: f64,
    dur: f64,
) -> (Case, f64) {
    let text = case_text(length, mass, travels);
    let sc = Scenario::from_toml_str(&text, "found").unwrap();
    let end = antisway::sim::Plant::new(&sc)
        .unwrap()
        .operator()
        .last_travel_end();
    let case = Case {
        text,
        length,
        mass,
        fault: (fault_at * (end + 5.0), dur),
        travels: travels.len(),
    };
    (case, end)
}

/// Runs one program the property once found (a long fault that left the trolley still
/// moving when the case ended, before the return after a rejoin was planned): `fault_at`
/// is the fraction of (last travel end + 5 s) where the fault starts, `dur` its length
/// [s]. The crane must end at rest where the operator stopped, the load still.
fn long_fault_case(length: f64, mass: f64, travels: &[(f64, f64)], fault_at: f64, dur: f64) {
    let (case, _) = found_case(length, mass, travels, fault_at, dur);
    let (_, v_end, gap, offset, max_cmd) = run_case(&case);
    eprintln!("|v| at the end {v_end:.4} m/s, end {gap:+.3} m, load {offset:.3} m");
    assert!(v_end <= 0.02, "still moving at {v_end} m/s");
    assert!(gap.abs() <= 0.3, "ends {gap} m from the operator's end");
    assert!(offset <= 0.05, "load swinging {offset} m");
    assert!(max_cmd <= 1.0, "command {max_cmd}");
}

/// Found by the property test below (a clean-clone CI run, 23 Dec 2026): a 1.93 s fault
/// braking out of the second of two travels (22.5 m at 2.47 m/s, then 11.9 m at 2.61 m/s;
/// 20 t on 23 m of rope). The PLC's unshaped stop swung the load 2.7 m; the saturated
/// feedback damped it 6 m behind the operator's end point and crept there at 8.7 cm/s for
/// 70 s. Now the return is planned from the trolley's state once the operator and the
/// path are at rest: at rest within 10 mm of the operator's end.
#[test]
fn a_long_fault_braking_out_of_the_second_travel_ends_where_the_operator_stopped() {
    long_fault_case(
        22.958_457_611_648_99,
        20_000.0,
        &[
            (22.531_745_239_196_99, 2.467_693_330_710_113_7),
            (11.942_118_589_305_386, 2.609_973_269_200_003),
        ],
        0.765_129_777_326_287_7,
        1.926_131_369_909_116_7,
    );
}

/// The second case the property found: a 1.41 s fault after one 20.7 m travel at 2.89 m/s
/// (75 t on 30.7 m of rope) as the trolley came to rest. The path restarted with the
/// trolley's creeping speed while the PLC's ramp said the operator's was zero, and the
/// reference kept 2.4 cm/s for ever. Now a path whose end speed differs from the
/// operator's at rest is shaped to rest: at rest 6 cm from the operator's end.
#[test]
fn a_long_fault_as_the_trolley_comes_to_rest_ends_where_the_operator_stopped() {
    long_fault_case(
        30.670_236_000_798_603,
        74_980.324_050_488_33,
        &[(20.691_049_887_590_68, 2.889_426_210_661_465)],
        0.866_169_999_090_645_6,
        1.407_131_043_517_310_8,
    );
}

/// Known gap (found by the property on seed 5, 300 cases): a 0.05 s fault while a short
/// travel (3 m at 1 m/s, 20 t on 21.6 m of rope) accelerates. The crane ends at rest where
/// the operator stopped, but one sway period after the operator's motion has ended the
/// trolley still moves at 4.8 cm/s (the property asks <= 2 cm/s for short faults before
/// the release). Why, traced: the bypass drove the operator's +0.5 m/s^2 for 0.25 s where
/// the shaped path braked at -0.17, which left the load 0.25 m of swing; the feedback
/// damped it on the way and the trolley came to rest 0.36 m past the path's end, inside
/// the feedback's linear range (`authority.position_error` 0.5 m), which closes it at
/// about 0.13 m/s per metre: 4.8 cm/s for 10 s. A planned return for gaps over 0.1 m after
/// a rejoin was tried: the sway-free return of 0.36 m takes 8.5 s, at rest at 22 s, later;
/// so was closing such a gap with the hold's position weight (3 for 0.3): still 4.5 cm/s a
/// period after (the LQR follows the load as it damps), 27 mm past the end on the way.
/// Bounded here; fails once it is at rest in time (then promote it).
#[test]
fn known_gap_a_short_fault_in_a_short_travel_is_at_rest_late() {
    let (case, _) = found_case(
        21.614_709_894_837_53,
        20_000.0,
        &[(3.0, 1.0)],
        0.303_694_681_497_825_97,
        0.05,
    );
    let (v_rest, v_end, gap, offset, max_cmd) = run_case(&case);
    eprintln!("|v| a period after {v_rest:.4} m/s, at the end {v_end:.4} m/s, end {gap:+.3} m, load {offset:.3} m");
    assert!(
        v_rest > 0.02,
        "closed: at rest a period after ({v_rest} m/s): promote it"
    );
    assert!(v_rest <= 0.06, "grew: {v_rest} m/s a period after");
    assert!(v_end <= 0.02, "still moving at {v_end} m/s");
    assert!(gap.abs() <= 0.3, "ends {gap} m from the operator's end");
    assert!(offset <= 0.05, "load swinging {offset} m");
    assert!(max_cmd <= 1.0, "command {max_cmd}");
}

proptest::proptest! {
    // A fixed seed: CI judges the same 16 programs every run (the two long-fault cases
    // above were found by this property on random seeds).
    // A long hunt: PROPTEST_CASES=400 OPERATOR_INTENT_SEED=7 (any number).
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: env_number("PROPTEST_CASES").unwrap_or(16),
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            env_number("OPERATOR_INTENT_SEED").unwrap_or(20_261_223),
        ),
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// Whatever the program and wherever a fault falls: the crane ends at rest where the
    /// operator's own motion ends (within 0.3 m), with the load still (within 50 mm), and
    /// every command within the limit; with one travel and a short fault (<= 0.2 s) that
    /// ends before the joystick is released, at rest one sway period after the operator's
    /// motion has ended (the ramp time after the release).
    #[test]
    fn a_released_joystick_brings_the_crane_to_rest_where_the_operator_stopped(
        length in 15.0f64..35.0,
        mass in 20e3f64..80e3,
        d1 in prop_oneof_distance(),
        v1 in 1.0f64..3.0,
        second in proptest::option::of((prop_oneof_distance(), 1.0f64..3.0)),
        at in 0.0f64..1.0,
        dur in 0.05f64..2.0,
    ) {
        let mut travels = vec![(d1, v1)];
        if let Some(t) = second {
            travels.push(t);
        }
        let (case, end) = found_case(length, mass, &travels, at, dur);
        let (v_rest, v_end, gap, offset, max_cmd) = run_case(&case);
        proptest::prop_assert!(v_end <= 0.02, "still moving: {v_end} m/s ({:?})", case.fault);
        proptest::prop_assert!(gap.abs() <= 0.3, "end {gap} m from the operator's ({:?})", case.fault);
        proptest::prop_assert!(offset <= 0.05, "load swinging {offset} m ({:?})", case.fault);
        proptest::prop_assert!(max_cmd <= 1.0, "command {max_cmd}");
        // The release of a single travel: its trapezoid's deceleration start.
        let release = end - (v1 / 0.5).min((d1.abs() / 0.5).sqrt());
        if case.travels == 1 && dur <= 0.2 && case.fault.0 + dur < release {
            proptest::prop_assert!(v_rest <= 0.02, "not at rest a period after: {v_rest} m/s ({:?})", case.fault);
        }
    }
}

/// A number from the environment (the property's long-hunt knobs).
fn env_number<T: std::str::FromStr>(key: &str) -> Option<T> {
    std::env::var(key).ok().and_then(|v| v.parse().ok())
}

fn prop_oneof_distance() -> impl proptest::strategy::Strategy<Value = f64> {
    use proptest::strategy::Strategy;
    (3.0f64..50.0, proptest::bool::ANY).prop_map(|(d, neg)| if neg { -d } else { d })
}

#[test]
#[ignore]
fn trace_probe() {
    let pos = std::env::var("P").map(|v| v == "1").unwrap_or(false);
    let at: f64 = std::env::var("AT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(15.0);
    let dur: f64 = std::env::var("DUR")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2.0);
    let mut s = Settings::default();
    s.sim.control_word = ENABLE;
    let sc = apply_overrides(scenario(OperatorInterface::SpeedReference, pos), &s.sim);
    let mut h = Harness::with_scenario(&s, &sc).unwrap();
    let (t0, t1) = (MOVE_START + at, MOVE_START + at + dur);
    while h.time() < 60.0 {
        let t = h.time();
        h.set_faults(if t >= t0 && t < t1 {
            faults::CABLE_NAN
        } else {
            0
        });
        let r = h.cycle();
        let snap = h.snapshot();
        let k = (t * 100.0).round() as i64;
        if t > t0 - 1.0 && k % 20 == 0 {
            let c = r.controller;
            eprintln!(
                "t {t:.2} src {:?} x {:.3} v {:.3} cmd {:.3} mode {:?} st {:016b} corr {:?} off {:.3}",
                snap.source, snap.truth.trolley.position, snap.truth.trolley.velocity,
                r.outputs.acceleration_command, r.mode, r.outputs.status_word.bits(), c.map(|c| c.correction), snap.truth.lateral_offset
            );
        }
    }
}

#[test]
#[ignore]
fn rehome_probe() {
    use antisway::plc::{Signal, Value};
    let mut s = Settings::default();
    s.sim.operator_demand = Some(0.0);
    s.sim.control_word = ENABLE;
    let mut h = Harness::new(&s).unwrap();
    h.run(4.0);
    let x = h.snapshot().measurements.trolley_position;
    h.force(Signal::TrolleyPosition, Value::Number(x + 2.0));
    for k in 0..1500 {
        if k == 200 {
            h.release(Signal::TrolleyPosition);
        }
        let r = h.cycle();
        let snap = h.snapshot();
        if k % 10 == 0 {
            eprintln!(
                "t {:.2} x {:.4} v {:.4} cmd {:.4} mode {:?} f {:?} corr {:?} st {:016b}",
                snap.time,
                snap.truth.trolley.position,
                snap.truth.trolley.velocity,
                r.outputs.acceleration_command,
                r.mode,
                r.fault,
                r.controller.map(|c| c.correction),
                r.outputs.status_word.bits()
            );
        }
    }
}

/// A case the random matrix once found with a tighter authority envelope (4 m, 1 m/s): a
/// 1.7 s fault braking out of the first of two travels. The controller's own return then
/// strays 4-8 m from the path; the envelope was sized to hold it (docs/safety.md). With
/// the tighter one the path was restarted at the trolley and the crane ended 3.8 m short
/// of the operator's end point, still moving.
#[test]
fn a_long_fault_braking_out_of_a_travel_is_no_authority_alarm() {
    let travels = vec![
        (14.268744300236163, 2.689946333840552),
        (4.617152288738333, 1.0),
    ];
    let text = case_text(15.0, 20_000.0, &travels);
    let case = Case {
        text,
        length: 15.0,
        mass: 20_000.0,
        fault: (8.699812763930147, 1.7123688488868478),
        travels: 2,
    };
    let (_, v_end, gap, offset, max_cmd) = run_case(&case);
    assert!(v_end <= 0.02, "still moving: {v_end} m/s");
    assert!(gap.abs() <= 0.3, "end {gap} m from the operator's");
    assert!(offset <= 0.05, "load swinging {offset} m");
    assert!(max_cmd <= 1.0, "command {max_cmd}");
}

/// Found by the property on its own seed with 300 cases (25 Dec 2026): a 1.86 s NaN rope
/// length 4.03 s into a 48.4 m travel at 1.88 m/s (20 t on 31.3 m of rope), just as the
/// trolley reaches the joystick's speed. The PLC's bypass drives the operator's
/// acceleration through the fault and leaves the load 2.4 m behind the trolley; back ACTIVE
/// with the joystick still driving, the LQR's swing terms asked for far more than the
/// acceleration limit, the command sat at +-1 m/s^2 for 25 s, and the saturated loop pumped
/// the swing: 4.4 m at 24 s, the trolley at up to 3.5 m/s, at rest 4.28 m short of the
/// operator's end point. Now the swing terms are held within the limit after a sustained
/// saturation (`swing_authority::SATURATION_HOLD`): at rest within 5 mm of it.
#[test]
fn a_fault_as_the_trolley_reaches_speed_does_not_pump_the_swing() {
    long_fault_case(
        31.272_879_634_281_377,
        20_000.0,
        &[(48.362_632_640_846_925, 1.884_194_726_161_913_6)],
        0.110_552_068_367_041_91,
        1.859_890_222_268_553,
    );
}

/// The second such case (the property on seed 7, 300 cases): a 1.33 s NaN rope length
/// 4.31 s into a 30.8 m travel at 1.96 m/s, then 3 m back (20 t on 29.6 m of rope). Before
/// the hold after a sustained saturation the crane came to rest 6.79 m short of the
/// operator's end point.
#[test]
fn a_fault_as_the_trolley_reaches_speed_then_a_short_travel_back_ends_where_the_operator_did() {
    long_fault_case(
        29.592_472_987_913_442,
        20_000.0,
        &[
            (30.756_563_301_831_91, 1.963_011_910_076_054_1),
            (-3.0, 2.013_144_403_395_913),
        ],
        0.124_957_948_474_826_89,
        1.333_331_755_048_210_4,
    );
}
