//! Soak: 24 h of crane time through the daemon's cycle core and the simulated PLC in the
//! deterministic harness (virtual time, so a CI-sized run): a repeating container cycle out
//! and back (hoisting, positioning and joystick moves, load changes), with sway-sensor
//! dropouts, lost links, frozen PLC heartbeats and NaN cable readings injected at random
//! (seeded). Asserted over every one of the 8.64 million cycles: the written command is
//! finite and within `controller.limits.max_acceleration`; ACTIVE never with FAULT; never
//! ACTIVE on a cycle with a fault; every fault episode recovers to ACTIVE once its cause
//! clears; no `inconsistent_input` or `mode_flapping` fault (nothing injected disagrees:
//! a false alarm of the consistency checks); no `authority_exceeded` fault (nothing
//! injected sends the trolley anywhere: the controller running away); the process's resident memory grows by at most 2 MB from hour 1 to hour 24.
//! `SOAK_HOURS=N` changes the length (docs/reliability.md has the figures).

use antisway::control::{FaultReason, Mode};
use antisway::daemon::DaemonFault;
use antisway::plc::{Signal, StatusWord as W, Value};
use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::sim_registers::faults;
use antisway::sim::Scenario;

const PROGRAM: &str = r#"
name = "soak_cycle"
description = "container cycle out and back: lift, travel with hoisting, set down, return"
seed = 11
[payload]
mass = 10000.0
[hoist]
initial_length = 30.0
[sensor]
noise = 0.0005
latency = 0.02
sample_period = 0.02
[load_cell]
noise = 200.0
[operator]
repeat = true
[[operator.steps]]
mass = 40000.0
wait = 3.0
[[operator.steps]]
hoist = { to = 15.0, speed = 1.5 }
[[operator.steps]]
travel = { distance = 40.0, speed = 3.0, acceleration = 0.5 }
hoist = { to = 22.0, speed = 1.0, delay = 8.0 }
[[operator.steps]]
hoist = { to = 30.0, speed = 1.0 }
[[operator.steps]]
mass = 10000.0
wait = 5.0
[[operator.steps]]
hoist = { to = 18.0, speed = 1.5 }
[[operator.steps]]
travel = { distance = -40.0, speed = 3.0, acceleration = 0.5 }
positioning = true
[[operator.steps]]
hoist = { to = 30.0, speed = 1.0 }
[[operator.steps]]
wait = 10.0
"#;

/// xorshift64*: a deterministic stream for the fault schedule.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Injected {
    SensorDropout,
    LinkDown,
    HeartbeatFrozen,
    CableNan,
}

fn rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

#[test]
fn twenty_four_hours_of_crane_time_with_faults_write_nothing_unsafe() {
    // Process-wide measurement: no other test of this binary beside it (main.rs).
    let _alone = crate::alone();
    let hours: f64 = std::env::var("SOAK_HOURS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(24.0);
    let mut s = Settings::default();
    s.sim.control_word = 1;
    let scenario = Scenario::from_toml_str(PROGRAM, "soak").unwrap();
    let scenario = antisway::sim::sim_config::apply_overrides(scenario, &s.sim);
    let mut h = Harness::with_scenario(&s, &scenario).unwrap();
    let limit = s.controller.limits.max_acceleration;
    let end = hours * 3600.0;
    let mut rng = Rng(0x5EED_50AC);
    // Next fault in 5..15 min; each lasts 0.1..3 s.
    let mut next_fault = 300.0 + 600.0 * rng.next();
    let mut active_fault: Option<(Injected, f64)> = None;
    let (mut cycles, mut bad_writes, mut active_with_fault) = (0u64, 0u64, 0u64);
    let (mut injected, mut episodes, mut recovered) = (0u64, 0u64, 0u64);
    let mut in_episode = false;
    let mut false_alarms = 0u64;
    let mut authority = 0u64;
    let mut max_abs: f64 = 0.0;
    let mut rss_1h = None;
    while h.time() < end {
        let t = h.time();
        // Start or clear an injected fault.
        match active_fault {
            Some((kind, until)) if t >= until => {
                match kind {
                    Injected::SensorDropout => h.release(Signal::SwayAngle),
                    Injected::LinkDown => h.set_link_up(true),
                    Injected::HeartbeatFrozen | Injected::CableNan => h.set_faults(0),
                }
                active_fault = None;
                next_fault = t + 300.0 + 600.0 * rng.next();
            }
            None if t >= next_fault => {
                let kind = match (rng.next() * 4.0) as u32 {
                    0 => Injected::SensorDropout,
                    1 => Injected::LinkDown,
                    2 => Injected::HeartbeatFrozen,
                    _ => Injected::CableNan,
                };
                match kind {
                    Injected::SensorDropout => h.force(Signal::SwayAngle, Value::Number(f64::NAN)),
                    Injected::LinkDown => h.set_link_up(false),
                    Injected::HeartbeatFrozen => h.set_faults(faults::FREEZE_HEARTBEAT),
                    Injected::CableNan => h.set_faults(faults::CABLE_NAN),
                }
                injected += 1;
                active_fault = Some((kind, t + 0.1 + 2.9 * rng.next()));
            }
            _ => {}
        }
        let r = h.cycle();
        cycles += 1;
        let c = r.outputs.acceleration_command;
        let w = r.outputs.status_word;
        if !c.is_finite() || c.abs() > limit + 1e-12 {
            bad_writes += 1;
        }
        max_abs = max_abs.max(c.abs());
        if matches!(
            r.fault,
            Some(DaemonFault::InconsistentInput(_) | DaemonFault::ModeFlapping)
        ) {
            false_alarms += 1;
        }
        // Nothing injected moves the trolley away from the operator or the plan: an
        // authority_exceeded fault here is the controller running away (before the
        // simulator re-established the physics at each set-down, an undamped, spinning
        // payload drove it out of the envelope 16 400 times in 24 h).
        if r.fault == Some(DaemonFault::Controller(FaultReason::AuthorityExceeded)) {
            authority += 1;
        }
        if w.has(W::ACTIVE) && (w.has(W::FAULT) || r.fault.is_some()) {
            active_with_fault += 1;
        }
        if r.mode == Mode::Fault && !in_episode {
            in_episode = true;
            episodes += 1;
        } else if r.mode == Mode::Active && in_episode {
            in_episode = false;
            recovered += 1;
        }
        if rss_1h.is_none() && t >= 3600.0 {
            rss_1h = rss_kb();
        }
    }
    // Let the last fault clear, then the daemon must be ACTIVE again.
    if let Some((kind, _)) = active_fault {
        match kind {
            Injected::SensorDropout => h.release(Signal::SwayAngle),
            Injected::LinkDown => h.set_link_up(true),
            _ => h.set_faults(0),
        }
    }
    let back = h.run_until(5.0, |r| r.mode == Mode::Active);
    if in_episode && back.is_some() {
        recovered += 1;
    }
    let rss_end = rss_kb();
    eprintln!(
        "soak {hours} h of crane time: {cycles} cycles, {injected} faults injected, {episodes} FAULT episodes, \
         {recovered} recovered, {bad_writes} bad writes, {active_with_fault} ACTIVE with a fault, \
         {false_alarms} cycles with an inconsistent_input or mode_flapping fault, \
         {authority} cycles with authority_exceeded, \
         largest |command| {max_abs:.3} m/s^2 (limit {limit}), RSS {rss_1h:?} kB at 1 h -> {rss_end:?} kB at the end"
    );
    assert_eq!(bad_writes, 0);
    assert_eq!(false_alarms, 0, "consistency false alarms");
    assert_eq!(authority, 0, "cycles refused by the authority envelope");
    assert_eq!(active_with_fault, 0);
    assert!(injected > 0);
    assert_eq!(episodes, recovered, "every FAULT episode recovers");
    assert!(back.is_some(), "ACTIVE again after the last fault cleared");
    if let (Some(a), Some(b)) = (rss_1h, rss_end) {
        assert!(b <= a + 2048, "RSS grew {a} -> {b} kB");
    }
}
