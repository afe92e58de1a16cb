//! exploration
use antisway::calibrate::{measure, predicted_rotation_period, PeriodOptions};
use antisway::model::{sway_modal, CraneParams, FrequencyModel, Hoist, NonlinearModel, Trolley};

fn sim(p: &CraneParams, lo: f64, m: f64, phi0: f64, dt: f64) -> antisway::calibrate::FreeSway {
    let model = NonlinearModel::new(*p, m).unwrap();
    let modal = sway_modal(p, FrequencyModel::Elastic, lo, m);
    let mut s = model.displaced(0.0, lo, phi0, modal.v_theta * phi0);
    let mut t = 0.0;
    let (mut ts, mut ys) = (Vec::new(), Vec::new());
    let every = (0.01 / dt).round() as usize;
    let mut i = 0;
    while t < 80.0 {
        if i % every == 0 {
            ts.push(t);
            ys.push(model.sway_angle(&s, 0.0));
        }
        model.step(&mut s, Trolley::at_rest(0.0), Hoist::fixed(lo), dt);
        t += dt;
        i += 1;
    }
    let opts = PeriodOptions {
        expected_period: modal.period,
        expected_rotation_period: predicted_rotation_period(p, 0.0, lo, m),
        ..PeriodOptions::default()
    };
    measure(&ts, &ys, &opts).unwrap()
}

#[test]
fn explore() {
    for &(k, rgf) in &[(1e6, 1.0), (0.6e6, 1.5)] {
        let p = CraneParams {
            k,
            gyration_radius: CraneParams::default().gyration_radius * f64::sqrt(rgf),
            ..CraneParams::default()
        };
        for &lo in &[15.0, 25.0, 35.0] {
            for &m in &[20e3, 65e3] {
                let s0 = sim(&p, lo, m, 0.01, 0.002);
                let s1 = sim(&p, lo, m, 0.01, 0.001);
                let teq = sway_modal(&p, FrequencyModel::Elastic, lo, m).period;
                let trot = predicted_rotation_period(&p, 0.0, lo, m);
                let mut line = format!("k {k} J x{rgf} {lo} m {m} kg: T0 {:.5} (dt1ms {:.5}) eq47 {:+.4} % rot lin {trot:.4} |", s0.period, s1.period, (teq/s0.period-1.0)*100.0);
                for &a in &[0.05, 0.1, 0.2, 0.3] {
                    let sa = sim(&p, lo, m, a, 0.002);
                    let rot = sa.rotation.map_or("none".to_string(), |r| {
                        format!(
                            "{:.4}({:+.2}%) {:.1}mrad x{:.0}",
                            r.period,
                            (r.period / trot - 1.0) * 100.0,
                            r.amplitude * 1e3,
                            r.prominence
                        )
                    });
                    line += &format!(
                        " {a}: c={:.4} A={:.3} rot {rot};",
                        (sa.period / s0.period - 1.0) / sa.mean_square_amplitude,
                        sa.mean_square_amplitude.sqrt()
                    );
                }
                eprintln!("{line}");
            }
        }
    }
}
