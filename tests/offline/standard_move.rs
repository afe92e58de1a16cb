//! The standard move of the harness tests: 50 t on 25 m of rope, 40 m at 3 m/s and
//! 0.5 m/s^2 with the sway sensor (`config/scenarios/grid_50t_25m.toml`), after a 2 s pause.
#![allow(dead_code)]

use antisway::sim::Scenario;

/// The standard move, in positioning mode or not.
pub fn standard_move(positioning: bool) -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/scenarios/grid_50t_25m.toml"
    );
    let text = std::fs::read_to_string(path)
        .expect("the scenario file")
        .replace("wait = 1.0", "wait = 2.0");
    let mut s = Scenario::from_toml_str(&text, "standard move").expect("the scenario parses");
    s.operator.positioning = positioning;
    s
}
