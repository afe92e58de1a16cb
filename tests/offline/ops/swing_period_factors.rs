//! The nonlinear factors the calibration multiplies the linear periods by
//! (`calibrate::reference::factors`): the two-rope suspension's free sway, released in the
//! sway's mode shape, timed by the calibration's own estimator. Asserts, on the default
//! crane and on a soft-rope, heavy-payload one (k = 0.6e6 N/m, J x 1.5):
//! - small swings (5 mrad): stretched Eq. 47 is at most 0.15 % short of the nonlinear
//!   model, and the rotation mode's closed form (the larger root of the same eigenproblem)
//!   within 0.5 % of its timed period;
//! - large swings (0.1 rad): the period lengthens by c A^2 with c between the pendulum's
//!   1/16 and 1/8 (printed: 0.07..0.11).

use antisway::calibrate::reference::factors;
use antisway::model::CraneParams;

#[test]
fn nonlinear_factors_match_the_linear_model_at_small_swings_and_lengthen_large_ones() {
    let soft = CraneParams {
        k: 0.6e6,
        gyration_radius: CraneParams::default().gyration_radius * 1.5_f64.sqrt(),
        ..CraneParams::default()
    };
    let mut failures = Vec::new();
    for (name, crane) in [("default", CraneParams::default()), ("soft", soft)] {
        for &(l, m) in &[(15.0, 65_000.0), (35.0, 20_000.0)] {
            let small = factors(&crane, 0.0, l, m, 0.005, 80.0).unwrap();
            let large = factors(&crane, 0.0, l, m, 0.1, 80.0).unwrap();
            let c = (large.sway / small.sway - 1.0) / 0.01;
            eprintln!(
                "{name} {l} m {:.0} t: T_nl / T_47 {:.5} (5 mrad), {:.5} (0.1 rad): c = {c:.4}; rotation T_nl / T_lin {:.4} (5 mrad), {:.4} (0.1 rad)",
                m / 1000.0,
                small.sway,
                large.sway,
                small.rotation,
                large.rotation
            );
            if !(1.0..=1.0015).contains(&small.sway) {
                failures.push(format!("{name} {l} m: sway factor {}", small.sway));
            }
            if !(0.995..=1.005).contains(&small.rotation) {
                failures.push(format!("{name} {l} m: rotation factor {}", small.rotation));
            }
            if !((1.0 / 16.0..=1.0 / 8.0).contains(&c)) {
                failures.push(format!("{name} {l} m: c {c}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
