//! The payload-rotation pumping of lower_then_raise measured (docs/tuning.md, "Lower then
//! raise"): the default controller on a scenario, 6 s envelopes of the trolley speed, the
//! payload rotation, the rope bounce and the lateral offset, and Hann-windowed spectra.
//!
//! `cargo run --profile test --example rotation_pumping -- FILE SENSOR MODE DURATION`:
//! SENSOR `plant` (the simulator's sensor), `offset` (the spreader's lateral offset over the
//! static rope length: no bounce in the ratio), `pipe` (the plant's angle through the same
//! 20 ms pipeline as `offset`), `com` (the payload's centre of mass over the static length).
//! Environment: `PRE_Q` a notch of that Q at |w_r - w_b| on the reading before the
//! controller (`PRE_FROM` from that time [s] on), `INJ_A` / `INJ_F` a sine [rad] / [Hz] added
//! to the reading (the loop's response to a sensor tone), `NOTCH_Q`, `TONE_Q`, `BW` the
//! observer settings (`TONE_Q=0`: the controller's own tone notch off), `BYPASS` the
//! controller not enabled, `FROM` the spectrum's start [s], `ALL` every spectrum line,
//! `DUMP` the time series.
use std::collections::VecDeque;

use antisway::control::{Controller, ControllerSettings};
use antisway::sim::closed_loop::LoopController;
use antisway::sim::offline::inputs::controller_inputs;
use antisway::sim::offline::judged::Judged;
use antisway::sim::sensor::Gaussian;
use antisway::sim::{Plant, Scenario, ScenarioOverrides, TravelMode};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let file = args
        .get(1)
        .cloned()
        .unwrap_or("config/scenarios/lower_then_raise.toml".into());
    let sensor = args.get(2).cloned().unwrap_or("plant".into());
    let mode = args.get(3).cloned().unwrap_or("joystick".into());
    let dur: f64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(112.0);
    let base = Scenario::from_file(std::path::Path::new(&file)).unwrap();
    let o = ScenarioOverrides {
        mode: Some(if mode == "target" {
            TravelMode::Target
        } else {
            TravelMode::Joystick
        }),
        ..ScenarioOverrides::default()
    };
    let s = o.apply(&base).unwrap();
    let mut settings = ControllerSettings {
        operator_ramp: s.operator.ramp,
        ..ControllerSettings::default()
    };
    let envf = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(q) = envf("NOTCH_Q") {
        settings.observer.rotation_notch_q = q;
    }
    if let Some(q) = envf("TONE_Q") {
        settings.observer.tone_notch_q = q;
    }
    if let Some(q) = envf("BW") {
        settings.observer.two_dof_bandwidth_ratio = q;
    }
    let enable = std::env::var("BYPASS").is_err();
    let params = s.crane.params().unwrap();
    let cycle = s.simulation.cycle_period;
    let c = Controller::new(params, settings, cycle).unwrap();
    let mut c = Judged::new(c, params);
    let mut plant = Plant::new(&s).unwrap();
    let n = (dur / cycle).ceil() as usize;
    let mut q: VecDeque<f64> = VecDeque::new();
    let mut g = Gaussian::new(99);
    let mut rows = Vec::new();
    let mut held = 0.0;
    let mut pre = antisway::control::sense::notch::Notch::default();
    let pre_q = envf("PRE_Q");
    let pre_from = envf("PRE_FROM").unwrap_or(0.0);
    let inj_a = envf("INJ_A").unwrap_or(0.0);
    let inj_f = envf("INJ_F").unwrap_or(0.27);
    let mm = s.payload.mass;
    let wr = antisway::model::rotation_omega_sq(&params, 15.0, mm).sqrt();
    let wb = antisway::model::stretch_omega_sq(&params, mm).sqrt();
    eprintln!(
        "rotation {:.3} Hz bounce {:.3} Hz diff {:.3} Hz",
        wr / std::f64::consts::TAU,
        wb / std::f64::consts::TAU,
        (wr - wb) / std::f64::consts::TAU
    );
    for k in 0..=n {
        let mut m = plant.measurements();
        let t = plant.truth();
        let model = plant.model();
        let eq = model.equilibrium(t.trolley.position, t.cable_length);
        let r = model.params.r;
        let fx = t.payload.x - r * t.payload.theta.sin();
        let fy = t.payload.y + r * t.payload.theta.cos();
        let z_static = -(eq.y + r);
        let alt = match sensor.as_str() {
            // F's lateral offset over the static line length: no bounce in the ratio
            "offset" => Some(((fx - t.trolley.position) / z_static).atan()),
            // the plant's centre-line angle through the same 20 ms pipeline as "offset"
            "pipe" => Some((fx - t.trolley.position).atan2(-fy)),
            // the payload centre of mass over the static length to the centre of mass
            "com" => Some((t.lateral_offset / (z_static + r)).atan()),
            _ => None,
        };
        if let Some(a) = alt {
            if k % 2 == 0 {
                q.push_back(a + 0.0005 * g.sample());
                if q.len() > 2 {
                    held = q.pop_front().unwrap();
                }
            }
            m.sway_angle = Some(held);
        }
        if let (Some(q), Some(y)) = (pre_q, m.sway_angle) {
            let f = pre.filter(y, (wr - wb).abs(), q, cycle);
            if t.time >= pre_from {
                m.sway_angle = Some(f);
            }
        }
        if let Some(y) = m.sway_angle {
            m.sway_angle = Some(y + inj_a * (std::f64::consts::TAU * inj_f * t.time).sin());
        }
        let out = c.cycle(&controller_inputs(&m, enable, false), cycle);
        rows.push([
            t.time,
            t.trolley.velocity,
            out.acceleration,
            m.sway_angle.unwrap_or(f64::NAN),
            t.sway_angle,
            t.payload.theta,
            t.payload.y - eq.y,
            t.lateral_offset,
            out.sway_angle,
            t.cable_length,
            t.trolley.position - t.operator_position,
        ]);
        plant.step(out.acceleration, cycle);
    }
    let dump = std::env::var("DUMP").is_ok();
    if dump {
        for r in &rows {
            println!(
                "{:.2} {:.5} {:.5} {:.6} {:.6} {:.6} {:.5} {:.5} {:.6} {:.3} {:.4}",
                r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], r[10]
            );
        }
        return;
    }
    // envelopes per 6 s window
    println!(
        "window   |v|max[cm/s] theta_amp[mrad] bounce_amp[mm] offset_amp[mm] cmd_amp  pos-op[mm]"
    );
    let mut t0 = 0.0;
    while t0 < dur {
        let w: Vec<&[f64; 11]> = rows
            .iter()
            .filter(|r| r[0] >= t0 && r[0] < t0 + 6.0)
            .collect();
        let amp = |i: usize| {
            let mx = w.iter().map(|r| r[i]).fold(f64::MIN, f64::max);
            let mn = w.iter().map(|r| r[i]).fold(f64::MAX, f64::min);
            0.5 * (mx - mn)
        };
        let vmax = w.iter().map(|r| r[1].abs()).fold(0.0, f64::max);
        println!(
            "{:5.0}-{:3.0} {:8.2} {:10.2} {:10.2} {:10.1} {:8.3} {:8.1}",
            t0,
            t0 + 6.0,
            vmax * 100.0,
            amp(5) * 1e3,
            amp(6) * 1e3,
            amp(7) * 1e3,
            amp(2),
            w.last().map_or(0.0, |r| r[10] * 1e3)
        );
        t0 += 6.0;
    }
    // spectra over [a, b]
    let a: f64 = std::env::var("FROM")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(50.0);
    let b: f64 = dur;
    let w: Vec<&[f64; 11]> = rows.iter().filter(|r| r[0] >= a && r[0] < b).collect();
    let dft = |i: usize, f: f64| {
        let mean = w.iter().map(|r| r[i]).sum::<f64>() / w.len() as f64;
        let (mut re, mut im) = (0.0, 0.0);
        for r in &w {
            let ph = std::f64::consts::TAU * f * r[0];
            // Hann window
            let x = (r[0] - a) / (b - a);
            let h = 0.5 - 0.5 * (std::f64::consts::TAU * x).cos();
            re += h * (r[i] - mean) * ph.cos();
            im += h * (r[i] - mean) * ph.sin();
        }
        4.0 * (re * re + im * im).sqrt() / w.len() as f64
    };
    println!("spectrum {a}..{b} s: f[Hz]  sensor[mrad] true_angle[mrad] cmd[m/s2] vel[cm/s] theta[mrad] bounce[mm] obs[mrad]");
    let mut f = 0.02;
    while f < 2.6 {
        let s = dft(3, f);
        let c = dft(2, f);
        if s > 2e-5 || c > 2e-3 || std::env::var("ALL").is_ok() {
            println!(
                "{:5.2} {:9.3} {:9.3} {:9.4} {:8.2} {:8.2} {:8.2} {:8.3}",
                f,
                s * 1e3,
                dft(4, f) * 1e3,
                c,
                dft(1, f) * 100.0,
                dft(5, f) * 1e3,
                dft(6, f) * 1e3,
                dft(8, f) * 1e3
            );
        }
        f += 0.01;
    }
}
