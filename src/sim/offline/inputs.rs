//! The controller's view of the simulated crane's measurements: what the PLC reads, as the
//! controller's input record. It is here, beside the offline runners that put a controller
//! in the loop, and not in `sim/plant`: the plant models the crane and its sensors and
//! knows nothing of the controller that reads them.

use crate::control::ControllerInputs;
use crate::sim::plant::Measurements;

/// The controller's inputs from `m`, with the PLC's anti-sway `enable` and `shadow` bits.
pub fn controller_inputs(m: &Measurements, enable: bool, shadow: bool) -> ControllerInputs {
    ControllerInputs {
        trolley_position: m.trolley_position,
        trolley_velocity: m.trolley_velocity,
        cable_length: m.cable_length,
        mass: m.mass,
        sway_angle: m.sway_angle,
        operator_acceleration: m.operator_acceleration,
        operator_speed_reference: m.operator_speed_reference,
        enable,
        shadow,
        positioning: m.positioning,
        target_position: m.target_position,
        hoist_target: m.hoist_target,
        hoist_speed: m.hoist_speed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::plant::scenario::Scenario;
    use crate::sim::plant::Plant;

    #[test]
    fn the_inputs_are_the_measurements_and_the_two_bits() {
        let s = Scenario::from_toml_str(
            r#"
name = "t"
seed = 5
[payload]
mass = 50000.0
[hoist]
initial_length = 15.0
[sensor]
present = false
[load_cell]
gain_error_percent = 20.0
[[operator.steps]]
travel = { distance = 40.0, speed = 3.0, acceleration = 0.5 }
"#,
            "test",
        )
        .unwrap();
        let m = Plant::new(&s).unwrap().measurements();
        let i = controller_inputs(&m, true, false);
        assert!(i.enable && !i.shadow && i.sway_angle.is_none() && i.cable_length == 15.0);
        assert!((i.mass - 60e3).abs() < 1e-6);
        assert_eq!(i.trolley_position, m.trolley_position);
        assert_eq!(i.operator_speed_reference, m.operator_speed_reference);
        let i = controller_inputs(&m, false, true);
        assert!(!i.enable && i.shadow);
    }
}
