//! The PLC contract, cycle by cycle, in the deterministic harness: the daemon's cycle core
//! and the simulated PLC exchanging one register image in virtual time (no sockets, no
//! clocks; `sim::offline::harness`). Every number here is exact and repeatable; the
//! loopback tests (`tests/realtime/daemon/contract_loopback.rs`, `tests/realtime/daemon/against_simulator.rs`) keep the network paths.

use super::counter;
use antisway::control::sense::mass_filter::MAX_HELD_SAMPLES;
use antisway::control::Mode;
use antisway::daemon::core::CycleReport;
use antisway::daemon::publish::daemon_metrics;
use antisway::daemon::DaemonFault;
use antisway::plc::{Signal, StatusWord, Value};
use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::plc_logic::DriveSource;
use antisway::sim::score::{compute, Sample, ScoreSpec};
use antisway::sim::sim_registers::faults;

const DEMAND: f64 = 0.3;
const ENABLE: u16 = 0b01;
const SHADOW_REQUEST: u16 = 0b10;

/// The daemon with its defaults (10 ms cycle, 20 recovery cycles, 500 ms heartbeat
/// timeout) against a parked simulated crane whose operator demands 0.3 m/s^2, with the
/// PLC's control word `control_word` from the start.
fn harness(control_word: u16) -> Harness {
    let mut s = Settings::default();
    s.sim.operator_demand = Some(DEMAND);
    s.sim.control_word = control_word;
    let metrics = daemon_metrics(std::time::Duration::from_millis(10)).unwrap();
    Harness::new(&s).unwrap().with_metrics(metrics)
}

/// The demand as the f32 register carries it.
fn demand() -> f64 {
    f64::from(DEMAND as f32)
}

fn status(r: &CycleReport) -> StatusWord {
    r.outputs.status_word
}

fn active(h: &mut Harness) -> f64 {
    let (_, t) = h
        .run_until(5.0, |r| status(r).has(StatusWord::ACTIVE))
        .expect("never ACTIVE");
    t
}

/// `antisway_faults_total{reason}` as the harness counted it.
fn faults(h: &Harness, reason: &str) -> f64 {
    counter(h, &format!("antisway_faults_total{{reason=\"{reason}\"}}"))
}

/// `antisway_invalid_inputs_total{signal}` as the harness counted it.
fn invalid(h: &Harness, signal: Signal) -> f64 {
    counter(
        h,
        &format!("antisway_invalid_inputs_total{{signal=\"{signal}\"}}"),
    )
}

#[test]
fn modes_follow_the_control_word_and_shadow_writes_the_demand_cycle_by_cycle() {
    let mut h = harness(0);
    // OFF: no mode bits, command = the operator demand exactly, the PLC drives.
    let r = h.run(0.5).pop().unwrap();
    assert_eq!(r.mode, Mode::Off);
    assert_eq!(status(&r).bits() & 0b111, 0, "{:?}", status(&r));
    assert_eq!(r.outputs.acceleration_command, demand());
    assert_eq!(h.written().unwrap().acceleration_command, demand());

    // SHADOW: bit 1 within two cycles of the request, command still exactly the demand,
    // the Eq. 47 frequency published, the PLC keeps driving from the operator.
    h.set_control_word(SHADOW_REQUEST);
    let (r, _) = h
        .run_until(0.05, |r| status(r).has(StatusWord::SHADOW))
        .expect("no SHADOW");
    assert!(!status(&r).has(StatusWord::ACTIVE));
    for r in h.run(0.5) {
        assert_eq!(r.outputs.acceleration_command, demand(), "SHADOW = demand");
        assert_eq!(r.mode, Mode::Shadow);
    }
    let i = r.inputs.unwrap();
    let p = antisway::model::CraneParams::default();
    let eq47 =
        antisway::model::elastic_omega_sq(&p, i.cable_length, r.controller.unwrap().filtered_mass)
            .sqrt()
            / std::f64::consts::TAU;
    let f = h.written().unwrap().frequency_hz;
    assert!(
        (f - eq47).abs() / eq47 < 1e-3,
        "frequency {f} vs Eq. 47 {eq47}"
    );
    assert_eq!(h.snapshot().source, DriveSource::Operator);

    // ACTIVE: bit 0, the command is the controller's and within the 1 m/s^2 limit, and the
    // PLC hands the drive over.
    h.set_control_word(ENABLE);
    active(&mut h);
    for r in h.run(1.0) {
        let c = r.outputs.acceleration_command;
        assert!(c.is_finite() && c.abs() <= 1.0, "command {c}");
        assert!(status(&r).has(StatusWord::ACTIVE));
    }
    assert_eq!(h.snapshot().source, DriveSource::Daemon);

    // Back to OFF after the bumpless transfer-out (1 s): the demand again, exactly.
    h.set_control_word(0);
    let (_, t0) = h.run_until(0.05, |_| true).unwrap();
    let (_, t1) = h
        .run_until(3.0, |r| status(r).bits() & 0b11 == 0)
        .expect("never OFF");
    assert!(
        t1 - t0 > 0.9 && t1 - t0 < 1.1,
        "transfer-out took {}",
        t1 - t0
    );
    let r = h.run(0.05).pop().unwrap();
    assert_eq!(r.outputs.acceleration_command, demand());
    assert_eq!(h.snapshot().source, DriveSource::Operator);
}

#[test]
fn a_frozen_plc_heartbeat_faults_after_its_timeout_and_recovers_with_hysteresis() {
    let mut h = harness(ENABLE);
    active(&mut h);
    h.run(0.5);
    // The last change the daemon sees is the read one cycle before the freeze: FAULT on
    // the first read more than 500 ms after it.
    h.set_faults(faults::FREEZE_HEARTBEAT);
    let frozen_at = h.time();
    let (r, t) = h.run_until(2.0, |r| r.fault.is_some()).expect("no FAULT");
    assert_eq!(r.fault, Some(DaemonFault::HeartbeatFrozen));
    let after = t - frozen_at;
    assert!(
        (0.49..=0.51).contains(&after),
        "tripped {after} s after the freeze"
    );
    let w = status(&r);
    assert!(w.has(StatusWord::FAULT | StatusWord::STALE_INPUT));
    assert!(!w.has(StatusWord::ACTIVE));
    assert_eq!(
        r.outputs.acceleration_command, 0.0,
        "a frozen PLC's demand is stale"
    );
    let hb = r.outputs.daemon_heartbeat;
    let reports = h.run(0.1);
    let last = reports.last().unwrap();
    assert_eq!(
        last.outputs.daemon_heartbeat,
        hb.wrapping_add(10),
        "keeps counting"
    );
    let frozen_cycles = 1 + reports
        .iter()
        .filter(|r| r.fault == Some(DaemonFault::HeartbeatFrozen))
        .count();
    assert_eq!(frozen_cycles, 11);
    // Thawed: the first good cycle and 18 more stay in FAULT (bypass = demand); the 20th
    // good cycle recovers, and the controller (kept tracking with the request masked until
    // then) is ACTIVE from the next cycle on.
    h.set_faults(0);
    let (_, back) = h.run_until(1.0, |r| r.fault.is_none()).unwrap();
    let reports = h.run(0.18);
    assert!(reports.iter().all(|r| r.mode == Mode::Fault));
    assert!(reports
        .iter()
        .all(|r| r.outputs.acceleration_command == demand()));
    let t = active(&mut h);
    assert!(
        (t - back - 0.2).abs() < 1e-9,
        "ACTIVE {} s after the first good cycle",
        t - back
    );
    assert_eq!(faults(&h, "plc_heartbeat_frozen"), 1.0, "one transition");
    assert_eq!(
        invalid(&h, Signal::PlcHeartbeat),
        frozen_cycles as f64,
        "one count per frozen cycle"
    );
}

/// A value the daemon rejects puts it in FAULT at once, and bypass writes the operator
/// demand of the same read, exactly: not 0, not NaN.
#[test]
fn a_bad_value_bypasses_with_the_operator_demand_of_the_same_read() {
    let mut h = harness(ENABLE);
    active(&mut h);
    h.run(1.0);
    h.force(Signal::CableLength, Value::Number(f64::NAN));
    let (r, _) = h.run_until(0.05, |r| r.fault.is_some()).unwrap();
    assert_eq!(
        r.fault,
        Some(DaemonFault::InvalidInput(Signal::CableLength))
    );
    for r in h.run(0.3) {
        assert_eq!(r.outputs.acceleration_command, demand());
        let w = status(&r);
        assert!(w.has(StatusWord::FAULT | StatusWord::INVALID_INPUT) && !w.has(StatusWord::ACTIVE));
    }
    assert_eq!(h.written().unwrap().acceleration_command, demand());
    // Once the PLC sees ACTIVE cleared it drives from the operator.
    assert_eq!(h.snapshot().source, DriveSource::Operator);
    // A bad demand itself has nothing to copy: 0.
    h.release(Signal::CableLength);
    h.force(Signal::OperatorAcceleration, Value::Number(f64::INFINITY));
    for r in h.run(0.1) {
        assert_eq!(
            r.fault,
            Some(DaemonFault::InvalidInput(Signal::OperatorAcceleration))
        );
        assert_eq!(r.outputs.acceleration_command, 0.0);
    }
    h.release(Signal::OperatorAcceleration);
    active(&mut h);
    // One episode: into FAULT (cable length), then a new reason (the demand) before it
    // cleared is not counted again.
    assert_eq!(faults(&h, "invalid_input"), 1.0);
    assert_eq!(
        invalid(&h, Signal::CableLength),
        31.0,
        "counted every cycle: the first faulted one and the 30 after it"
    );
}

/// A mapped sway sensor that sends NaN (the register, or the map's sentinel) is dropped
/// for the cycle: status bit 8 and the sensorless estimate, no FAULT, still ACTIVE. A
/// sensor that dropped more than `cycle.max_invalid_share` (50 %) of the readings of the
/// last `cycle.invalid_window_ms` (1 s) counts as absent until the window has forgotten.
#[test]
fn a_nan_sway_reading_sets_bit_8_and_keeps_active() {
    let mut h = harness(ENABLE);
    active(&mut h);
    h.run(1.0);
    h.force(Signal::SwayAngle, Value::Number(f64::NAN));
    h.run(0.02);
    for r in h.run(0.3) {
        let w = status(&r);
        assert!(
            w.has(StatusWord::ACTIVE | StatusWord::SWAY_SENSOR_REJECTED),
            "{w:?}"
        );
        assert!(
            w.has(StatusWord::SENSORLESS) && !w.has(StatusWord::FAULT),
            "{w:?}"
        );
        assert_eq!(r.fault, None);
    }
    h.release(Signal::SwayAngle);
    h.run(0.02);
    let r = h.run(0.01).pop().unwrap();
    assert!(!status(&r).has(StatusWord::SWAY_SENSOR_REJECTED));
    assert!(invalid(&h, Signal::SwayAngle) >= 30.0);
    // 0.6 s without a reading: 60 % of the window; good readings are not used until the
    // share is back to 50 %, then they are.
    h.run(1.0);
    h.force(Signal::SwayAngle, Value::Number(f64::NAN));
    h.run(0.6);
    h.release(Signal::SwayAngle);
    h.run(0.02);
    let held: Vec<bool> = h
        .run(1.0)
        .iter()
        .map(|r| status(r).has(StatusWord::SWAY_SENSOR_REJECTED))
        .collect();
    let back = held.iter().position(|rejected| !rejected).unwrap();
    assert!(held[back..].iter().all(|rejected| !rejected));
    assert!(
        (0.05..=0.6).contains(&(back as f64 * 0.01)),
        "back after {back} cycles"
    );
    // The simulator's own "sensor absent" injection is the same thing on the wire.
    h.set_faults(faults::SENSOR_ABSENT);
    h.run(0.02);
    assert!(status(&h.cycle()).has(StatusWord::SWAY_SENSOR_REJECTED));
}

/// The load cell's hold: a NaN mass keeps the last good value for exactly
/// MAX_HELD_SAMPLES controller steps (status bit 12, still ACTIVE), then FAULT invalid
/// input: mass, with bypass = the demand.
#[test]
fn a_nan_mass_is_held_for_a_bounded_time_then_faults() {
    let mut h = harness(ENABLE);
    active(&mut h);
    h.run(1.0);
    h.force(Signal::Mass, Value::Number(f64::NAN));
    h.run_until(0.05, |r| status(r).has(StatusWord::MASS_HELD))
        .expect("the hold never started");
    let mut held = 1;
    let fault = loop {
        let r = h.cycle();
        if r.fault.is_some() {
            break r;
        }
        assert!(status(&r).has(StatusWord::MASS_HELD | StatusWord::ACTIVE));
        held += 1;
        assert!(
            held <= MAX_HELD_SAMPLES,
            "held for more than {MAX_HELD_SAMPLES} cycles"
        );
    };
    assert_eq!(held, MAX_HELD_SAMPLES);
    assert_eq!(fault.fault, Some(DaemonFault::InvalidInput(Signal::Mass)));
    let w = status(&fault);
    assert!(w.has(StatusWord::FAULT | StatusWord::INVALID_INPUT));
    assert!(!w.has(StatusWord::MASS_HELD) && !w.has(StatusWord::ACTIVE));
    for r in h.run(0.2) {
        assert_eq!(r.outputs.acceleration_command, demand());
    }
    h.release(Signal::Mass);
    active(&mut h);
    assert_eq!(faults(&h, "invalid_input"), 1.0);
    assert!(invalid(&h, Signal::Mass) >= 30.0);
}

/// The PLC's side of a lost link: no more writes, so its watchdog hands the drive back to
/// the operator within watchdog + one scan; the daemon coasts through the first 50 ms
/// (`cycle.max_coast_ms`), then bypasses and recovers.
#[test]
fn a_lost_link_hands_the_drive_back_within_the_watchdog() {
    let mut h = harness(ENABLE);
    active(&mut h);
    h.run(1.0);
    assert_eq!(h.snapshot().source, DriveSource::Daemon);
    h.set_link_up(false);
    let cut = h.time();
    let (r, _) = h.run_until(0.1, |r| r.fault.is_some()).unwrap();
    assert_eq!(r.fault, Some(DaemonFault::PlcUnreachable));
    assert_eq!(
        r.outputs.acceleration_command, 0.0,
        "no read, nothing to copy"
    );
    let mut back = None;
    for _ in 0..30 {
        h.cycle();
        if back.is_none() && h.snapshot().source == DriveSource::Operator {
            back = Some(h.snapshot().source_since - cut);
        }
    }
    let back = back.expect("the PLC kept forwarding a dead daemon");
    assert!(back > 0.1 && back <= 0.12, "handed back after {back} s");
    h.set_link_up(true);
    active(&mut h);
    h.run(0.1);
    assert_eq!(h.snapshot().source, DriveSource::Daemon);
}

/// The standard move (config/scenarios/grid_50t_25m.toml) with the daemon ACTIVE, in two identical harnesses; in
/// the second one reply is dropped (the request times out) at `drop_at` s.
fn twin_runs(drop_at: f64, seconds: f64) -> (Vec<CycleReport>, Vec<CycleReport>, Harness) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/scenarios/grid_50t_25m.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let scenario = antisway::sim::Scenario::from_toml_str(&text, "standard move").unwrap();
    let mut s = Settings::default();
    s.sim.control_word = ENABLE;
    let scenario = antisway::sim::simulated_plc::apply_overrides(scenario, &s.sim);
    let run = |drop: bool| {
        let metrics = daemon_metrics(std::time::Duration::from_millis(10)).unwrap();
        let mut h = Harness::with_scenario(&s, &scenario)
            .unwrap()
            .with_metrics(metrics);
        let mut reports = h.run(drop_at);
        if drop {
            h.drop_replies(1);
        }
        reports.extend(h.run(seconds - drop_at));
        (reports, h)
    };
    let (reference, _) = run(false);
    let (dropped, h) = run(true);
    (reference, dropped, h)
}

/// One dropped reply while ACTIVE is not a fault: the cycle coasts on the model (status bit
/// 11, counted), stays ACTIVE, and the command goes on as if the reply had come.
#[test]
fn one_dropped_reply_coasts_without_a_fault() {
    let drop_at = 2.0; // the trolley accelerates at about 0.5 m/s^2
    let (reference, dropped, h) = twin_runs(drop_at, 6.0);
    let i = (drop_at / 0.01).round() as usize;
    let coast = &dropped[i];
    assert!(coast.coasting, "{coast:?}");
    assert_eq!(coast.fault, None);
    let w = status(coast);
    assert!(
        w.has(StatusWord::COASTING | StatusWord::ACTIVE) && !w.has(StatusWord::FAULT),
        "{w:?}"
    );
    assert_eq!(dropped.iter().filter(|r| r.coasting).count(), 1);
    assert!(dropped.iter().all(|r| r.fault.is_none()));
    assert!(dropped[i..]
        .iter()
        .all(|r| status(r).has(StatusWord::ACTIVE)));
    // Continuous: the coasted command is the reference's within 0.01 m/s^2 (1 % of the
    // acceleration limit), and a second later the two runs agree within 1e-3 m/s^2.
    let (c, c0) = (
        coast.outputs.acceleration_command,
        reference[i].outputs.acceleration_command,
    );
    assert!(c0.abs() > 0.05, "the move is under way: command {c0}");
    assert!((c - c0).abs() < 0.01, "coast {c} vs reference {c0}");
    let step = (c - dropped[i - 1].outputs.acceleration_command).abs();
    let ref_step = (c0 - reference[i - 1].outputs.acceleration_command).abs();
    assert!(step <= ref_step + 0.01, "jump {step} vs {ref_step}");
    let later = i + 100;
    let d = (dropped[later].outputs.acceleration_command
        - reference[later].outputs.acceleration_command)
        .abs();
    assert!(d < 1e-3, "{d} m/s^2 apart 1 s later");
    assert_eq!(counter(&h, "antisway_coasting_cycles_total"), 1.0);
    assert_eq!(faults(&h, "modbus_timeout"), 0.0);
}

/// A 200 ms outage: coast for at most `cycle.max_coast_ms` (50 ms), FAULT within 50 ms +
/// one cycle of the last good read, bypass, then recovery 200 ms after the link is back.
#[test]
fn a_200_ms_outage_faults_within_the_coast_window_and_recovers() {
    let mut h = harness(ENABLE);
    active(&mut h);
    h.run(1.0);
    let last_good = h.time() - 0.01;
    h.drop_replies(20); // 200 ms of requests without a reply
    let outage = h.run(0.2);
    let coasted = outage.iter().take_while(|r| r.coasting).count();
    let first_fault = outage.iter().position(|r| r.fault.is_some()).unwrap();
    assert_eq!(first_fault, coasted, "coast, then FAULT: nothing between");
    let fault_at = last_good + 0.01 * (first_fault + 1) as f64;
    // Within max_coast_ms + one cycle; here exactly 50 ms: the read due 50 ms after the last
    // good one would act on data 51 ms old at its write (1 ms latency), past the 50 ms TTL.
    assert!(
        fault_at - last_good <= 0.05 + 0.01 + 1e-9,
        "FAULT {} s after the last good read",
        fault_at - last_good
    );
    assert!((fault_at - last_good - 0.05).abs() < 1e-9);
    assert_eq!(coasted, 4, "coasted {coasted} cycles");
    for r in &outage[first_fault..] {
        assert_eq!(r.fault, Some(DaemonFault::PlcTimeout));
        assert!(!status(r).has(StatusWord::ACTIVE) && !status(r).has(StatusWord::COASTING));
        assert_eq!(
            r.outputs.acceleration_command, 0.0,
            "bypass: no read to copy"
        );
    }
    // Back: 200 ms of good inputs, then ACTIVE again.
    let (_, back) = h.run_until(0.1, |r| r.fault.is_none()).unwrap();
    let t = active(&mut h);
    assert!(
        (t - back - 0.2).abs() < 1e-9,
        "ACTIVE {} s after the link came back",
        t - back
    );
    assert_eq!(faults(&h, "modbus_timeout"), 1.0, "one transition");
    assert_eq!(
        counter(&h, "antisway_coasting_cycles_total"),
        coasted as f64
    );
}

/// The positioning signals on the wire: registers 14/16/18 and control word bit 2 reach
/// the controller inputs; NaN means none / unknown and never faults.
#[test]
fn positioning_signals_reach_the_controller_and_nan_means_none() {
    let mut h = harness(ENABLE);
    active(&mut h);
    let r = h.cycle();
    let i = r.inputs.unwrap();
    assert_eq!(
        (
            i.positioning,
            i.target_position,
            i.hoist_target,
            i.hoist_speed
        ),
        (false, None, None, None),
        "the parked crane's program has no target"
    );
    h.force(Signal::TargetPosition, Value::Number(40.0));
    h.force(Signal::HoistTarget, Value::Number(12.5));
    h.force(Signal::HoistSpeed, Value::Number(f64::NAN));
    h.force(Signal::ControlWord, Value::Word(ENABLE | 0b100));
    h.run(0.02);
    let r = h.cycle();
    let i = r.inputs.unwrap();
    assert!(i.positioning && i.enable);
    assert_eq!(
        (i.target_position, i.hoist_target, i.hoist_speed),
        (Some(40.0), Some(12.5), None)
    );
    assert_eq!(r.fault, None);
}

/// The standard 40 m move (50 t, 25 m of rope; `config/scenarios/grid_50t_25m.toml` with a
/// 10 s pause first): residual sway (max |payload - trolley| from 5 s to 30 s after the
/// trolley stops) with the daemon ACTIVE is >= 80% below the same move in bypass, the
/// daemon driving the trolley through the simulated PLC's contract the whole move; and the
/// move meets the tender goal: residual <= 50 mm and transfer <= the rigid-body minimum
/// (19.33 s) + 0.5 T (T the Eq. 47 period at the stop).
#[test]
fn residual_sway_after_the_standard_move_is_80_percent_below_bypass() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/scenarios/grid_50t_25m.toml"
    );
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace("wait = 1.0", "wait = 10.0");
    let scenario = antisway::sim::Scenario::from_toml_str(&text, "standard move").unwrap();
    let run = |control_word: u16| {
        let mut s = Settings::default();
        s.sim.control_word = control_word;
        let scenario = antisway::sim::simulated_plc::apply_overrides(scenario.clone(), &s.sim);
        let mut h = Harness::with_scenario(&s, &scenario).unwrap();
        let (mut samples, mut daemon) = (Vec::new(), Vec::new());
        while h.time() < 105.0 {
            h.cycle();
            let snap = h.snapshot();
            let t = snap.truth;
            samples.push(Sample {
                t: snap.time,
                trolley_position: t.trolley.position,
                trolley_velocity: t.trolley.velocity,
                command: snap.drive_command,
                operator_acceleration: snap.operator_demand,
                lateral_offset: t.lateral_offset,
                sway_angle: t.sway_angle,
                sway_angle_used: f64::NAN,
                frequency_hz: f64::NAN,
                cable_length: t.cable_length,
                mass: t.mass,
                operator_position: t.operator_position,
            });
            daemon.push(snap.source == DriveSource::Daemon);
        }
        let spec = ScoreSpec {
            move_start: 10.0,
            gust_end: None,
            stop_speed: 0.05,
            settle_band: 0.05,
            // 40 m at up to 3 m/s and 0.5 m/s^2: 40/3 + 3/0.5
            operator_move_time: 19.33,
        };
        (compute(&samples, &spec), samples, daemon)
    };
    let (b, _, _) = run(0);
    let (mut c, samples, daemon) = run(ENABLE);
    let params = scenario.crane.params().unwrap();
    c.period_at_stop = antisway::model::Frequencies::from_omega_sq(
        antisway::model::elastic_omega_sq(&params, 25.0, 50e3),
    )
    .period;
    let moving = samples
        .iter()
        .zip(&daemon)
        .filter(|(s, _)| s.t > 10.0 && s.t < c.stop_time);
    let (n, by_daemon) = moving.fold((0, 0), |(n, k), (_, d)| (n + 1, k + usize::from(*d)));
    eprintln!(
        "standard move 50 t / 25 m: bypass peak {:.0} mm residual {:.0} mm (stop {:.2} s); \
         daemon ACTIVE peak {:.0} mm residual {:.0} mm (stop {:.2} s, settle {:?} s, final \
         error {:.3} m): {:.1}% lower; daemon drove {by_daemon}/{n} cycles",
        b.peak_sway * 1e3,
        b.residual_sway * 1e3,
        b.stop_time,
        c.peak_sway * 1e3,
        c.residual_sway * 1e3,
        c.stop_time,
        c.settle_time,
        c.final_position_error,
        100.0 * (1.0 - c.residual_sway / b.residual_sway)
    );
    assert!(b.window_complete && c.window_complete, "runs too short");
    assert!(
        b.residual_sway > 1.0,
        "bypass residual {} m",
        b.residual_sway
    );
    assert_eq!(by_daemon, n, "the daemon drove the whole move");
    assert!(
        c.residual_sway <= 0.2 * b.residual_sway,
        "residual {} m vs bypass {} m",
        c.residual_sway,
        b.residual_sway
    );
    eprintln!(
        "daemon ACTIVE transfer {:.2} s, bound {:.2} s (19.33 s + 0.5 x {:.2} s)",
        c.transfer_time,
        c.transfer_bound(),
        c.period_at_stop
    );
    assert!(c.moved && c.residual_sway <= 0.05, "{c:?}");
    assert!(
        c.transfer_time <= c.transfer_bound(),
        "transfer {:.2} s > {:.2} s",
        c.transfer_time,
        c.transfer_bound()
    );
    assert!(c.meets_goal(0.05));
}

/// Virtual time is crane time: the harness refuses a cycle whose wall period is not its
/// crane period (`cycle.time_scale` other than 1), naming the key.
#[test]
fn the_harness_refuses_a_scaled_cycle_period() {
    let mut s = Settings::default();
    s.cycle.time_scale = 4.0;
    let Err(e) = Harness::new(&s) else {
        panic!("a time scale of 4 was accepted");
    };
    assert!(e.to_string().contains("cycle.time_scale must be 1"), "{e}");
}
