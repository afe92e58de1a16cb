//! Coasting through a late or missing read: the inputs the controller steps on are
//! predicted from the last trusted ones. Pure.
//!
//! While ACTIVE the PLC forwards the daemon's command to the drive (in bypass the command
//! is the operator demand, which the drive follows as well), so the trolley is predicted to
//! follow the last command: x += v dt + a dt^2 / 2, v += a dt. The cable length, the mass,
//! the operator demand and the control word are held (as the PLC holds them). The sway
//! measurement is left out, so the observer runs on its model (the sensorless estimate).

use crate::control::ControllerInputs;

/// Rounding slack on the coast window [s].
pub const TIME_SLACK: f64 = 1e-6;

/// The inputs `dt` [s of crane time] after `last`, with the drive following `command`.
pub fn predict(last: &ControllerInputs, command: f64, dt: f64) -> ControllerInputs {
    let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
    let a = if command.is_finite() { command } else { 0.0 };
    ControllerInputs {
        trolley_position: last.trolley_position + last.trolley_velocity * dt + 0.5 * a * dt * dt,
        trolley_velocity: last.trolley_velocity + a * dt,
        sway_angle: None,
        ..*last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trolley_follows_the_last_command_and_the_rest_is_held() {
        let last = ControllerInputs {
            trolley_position: 10.0,
            trolley_velocity: 1.0,
            cable_length: 25.0,
            mass: 30_000.0,
            sway_angle: Some(0.02),
            operator_acceleration: 0.3,
            enable: true,
            ..ControllerInputs::default()
        };
        let p = predict(&last, 0.5, 0.02);
        assert!((p.trolley_position - (10.0 + 0.02 + 0.5 * 0.5 * 0.0004)).abs() < 1e-12);
        assert!((p.trolley_velocity - 1.01).abs() < 1e-12);
        assert_eq!(p.sway_angle, None, "the observer predicts the sway");
        assert_eq!(
            (p.cable_length, p.mass, p.operator_acceleration),
            (25.0, 30_000.0, 0.3)
        );
        assert!(p.enable);
        let q = predict(&last, f64::NAN, f64::NAN);
        assert_eq!((q.trolley_position, q.trolley_velocity), (10.0, 1.0));
    }
}
