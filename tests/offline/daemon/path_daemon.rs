//! Path mode through the daemon's cycle core and the PLC contract: the simulated PLC
//! serves the ship profile block and requests the move (control word bit 3 with registers
//! 14 and 16), the daemon plans off its cycle (the harness delivers the plan 0.2 s later),
//! writes the hoist speed command with status bit 14, and the PLC forwards it to the hoist.
//! Scored on the plant's truth: the true clearance from the load's corners, the landing.

use antisway::plc::StatusWord;
use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::simulated_plc::apply_overrides;
use antisway::sim::Scenario;

const ENABLE: u16 = 0b001;

fn scenario(name: &str) -> Scenario {
    let path = format!(
        "{}/config/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap();
    Scenario::from_toml_str(&text, name).unwrap()
}

/// What one daemon path move measured.
#[derive(Debug)]
struct DaemonPath {
    cycle_time: f64,
    least_clearance: f64,
    residual: f64,
    end_error: f64,
    landing_speed: f64,
    active_cycles: usize,
    /// Bit 14 written without ACTIVE, or a hoist command written without bit 14.
    contract_breaches: usize,
    largest_command: f64,
    plans: usize,
}

fn run(name: &str) -> DaemonPath {
    let mut s = Settings::default();
    s.sim.control_word = ENABLE;
    let sc = apply_overrides(scenario(name), &s.sim);
    let sec = sc.path.clone().unwrap();
    let mut h = Harness::with_scenario(&s, &sc).unwrap();
    let target_length = h.plc().path().unwrap().target_length;
    let landing_height = s.path.landing_height;
    let mut out = DaemonPath {
        cycle_time: f64::NAN,
        least_clearance: f64::INFINITY,
        residual: 0.0,
        end_error: f64::NAN,
        landing_speed: 0.0,
        active_cycles: 0,
        contract_breaches: 0,
        largest_command: 0.0,
        plans: 0,
    };
    let mut lowering_seen = false;
    for _ in 0..(120.0 / 0.01) as usize {
        let r = h.cycle();
        if std::env::var("PATH_TRACE").is_ok() && (h.time() * 100.0).round() as u64 % 50 == 0 {
            println!(
                "t {:.2} status {:#06x} path {:?} {:?} hoist {:.3} mode {:?} fault {:?}",
                h.time(),
                r.outputs.status_word.bits(),
                r.path.state,
                r.path.reason,
                r.outputs.hoist_speed_command,
                r.mode,
                r.fault
            );
            if h.time() < 1.1 {
                println!("{:?}", h.snapshot().measurements);
            }
        }
        let w = r.outputs.status_word;
        let v = r.outputs.hoist_speed_command;
        if w.has(StatusWord::PATH_ACTIVE) {
            out.active_cycles += 1;
            if !w.forwardable() {
                out.contract_breaches += 1;
            }
        } else if v != 0.0 {
            out.contract_breaches += 1;
        }
        out.largest_command = out.largest_command.max(v.abs());
        let snap = h.snapshot();
        let truth = snap.truth;
        let p = h.plc().path().unwrap();
        if snap.time >= sec.request_at {
            out.least_clearance = out.least_clearance.min(p.clearance);
        }
        lowering_seen |= truth.hoist_rate > 0.05;
        let landing = lowering_seen && truth.cable_length >= target_length - landing_height;
        if landing && out.cycle_time.is_nan() {
            out.residual = out.residual.max(truth.lateral_offset.abs());
            out.landing_speed = out.landing_speed.max(truth.hoist_rate);
        }
        if out.cycle_time.is_nan()
            && lowering_seen
            && (truth.trolley.position - sec.target).abs() <= 0.02
            && truth.trolley.velocity.abs() <= 0.01
            && (truth.cable_length - target_length).abs() <= 0.01
            && truth.hoist_rate.abs() <= 0.01
        {
            out.cycle_time = snap.time - sec.request_at;
            out.end_error = (truth.payload.x - sec.target).abs();
            break;
        }
    }
    out.plans = h.path_plans().len();
    out
}

/// The six profile scenarios through the daemon: every move clear by the clearance on the
/// plant's truth, landed within 50 mm of sway and 20 mm of the target, at the landing
/// speed, with bit 14 and the hoist command only on forwardable writes, and no slower than
/// the offline run of the same plan by more than the plan's latency and a few scans.
#[test]
fn the_daemon_runs_path_moves_through_the_plc_contract() {
    // (scenario, the offline run's cycle time [s], docs/path.md "Measured")
    let names = [
        ("path_quay_to_ship_65t", 41.53),
        ("path_ship_to_quay_20t", 36.57),
        ("path_hatch_cover_20t_sensorless", 35.26),
        ("path_short_over_stack_65t", 27.56),
        ("path_long_ship_to_quay_65t_sensorless", 43.60),
        ("path_short_20t_sensorless", 27.88),
    ];
    let only = std::env::var("PATH_ONLY").ok();
    let mut failures = Vec::new();
    for (name, offline) in names {
        if only.as_deref().is_some_and(|o| !name.contains(o)) {
            continue;
        }
        let r = run(name);
        println!("{name}: {r:?}");
        let checks = [
            ("one plan", r.plans == 1),
            ("bit 14 seen", r.active_cycles > 100),
            ("no contract breach", r.contract_breaches == 0),
            ("hoist command within 3 m/s", r.largest_command <= 3.0),
            ("true clearance >= 0.5 m", r.least_clearance >= 0.5),
            ("residual <= 50 mm", r.residual <= 0.050),
            ("end error <= 20 mm", r.end_error <= 0.020),
            ("landing <= 0.3 m/s (+1 mm/s)", r.landing_speed <= 0.301),
            (
                "cycle time within 1 s of the offline run",
                r.cycle_time <= offline + 1.0,
            ),
        ];
        for (what, ok) in checks {
            if !ok {
                failures.push(format!("{name}: {what}: {r:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
