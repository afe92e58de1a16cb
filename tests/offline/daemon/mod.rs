//! The daemon's cycle core against the simulated PLC in the deterministic harness (virtual
//! time): the PLC contract, the hazard table, input trust (one trust authority), the
//! operator's intent.

mod contract_cycles;
mod hazard_table;
mod hoist_envelope;
mod input_consistency;
mod one_trust;
mod operator_intent;
mod path_daemon;

use antisway::settings::Settings;
use antisway::sim::offline::harness::Harness;
use antisway::sim::Scenario;
use antisway::telemetry::Metrics;

/// The daemon with its defaults against the parked simulated crane (container-cycle crane:
/// 10 t spreader on 30 m of rope), operator demand 0, anti-sway requested, its metrics
/// counted.
pub(crate) fn parked() -> Harness {
    let mut s = Settings::default();
    s.sim.operator_demand = Some(0.0);
    s.sim.control_word = 0b001;
    let metrics =
        antisway::daemon::publish::daemon_metrics(std::time::Duration::from_millis(10)).unwrap();
    Harness::new(&s).unwrap().with_metrics(metrics)
}

/// One series of the harness's metrics; panics if it is not exported (a renamed metric
/// must fail the comparison, not read as 0).
pub(crate) fn counter(h: &Harness, series: &str) -> f64 {
    let m: &Metrics = h.metrics().expect("the harness counts");
    m.encode()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .find_map(|l| {
            let (name, v) = l.rsplit_once(' ')?;
            (name == series).then(|| v.parse().ok()).flatten()
        })
        .unwrap_or_else(|| panic!("no series {series}"))
}

/// A shipped scenario file (`config/scenarios/NAME.toml`).
pub(crate) fn scenario(name: &str) -> Scenario {
    let path = format!(
        "{}/config/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).expect("the scenario file");
    Scenario::from_toml_str(&text, name).expect("the scenario parses")
}
