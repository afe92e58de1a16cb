//! Root analysis of s^2 (1 + kc e^(-s tau)) + w^2 = 0 over (kc, tau/T): writes
//! docs/img/damping_map.svg (decay rate of the rightmost root vs tau/T for several kc),
//! docs/img/damping_ratio.svg (damping ratio of the pendulum root) and
//! docs/img/stability_boundary.svg (largest stable kc vs tau/T), and prints a table.
//!
//!     cargo run --release --example damping_map

use std::path::Path;

use antisway::control::feedback::tuning::analyse;
use antisway::plot::{write_svg, Chart, Series};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let kcs = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8];
    let cs: Vec<f64> = (1..=98).map(|i| f64::from(i) * 0.005).collect();
    let mut decay = Vec::new();
    let mut ratio = Vec::new();
    for &kc in &kcs {
        let mut d = Vec::new();
        let mut z = Vec::new();
        for &c in &cs {
            if let Some(r) = analyse(kc, c) {
                d.push((c, -r.abscissa));
                z.push((c, r.damping));
            }
        }
        decay.push(Series::line(format!("kc = {kc}"), d));
        ratio.push(Series::line(format!("kc = {kc}"), z));
    }
    decay.push(Series::line(
        "stability boundary (decay = 0)",
        vec![(0.0, 0.0), (0.5, 0.0)],
    ));
    std::fs::create_dir_all("docs/img")?;
    write_svg(
        Path::new("docs/img/damping_map.svg"),
        Chart {
            title: "SSC loop: decay rate of the rightmost root, -Re(s)/w",
            x_label: "delay fraction tau/T",
            y_label: "-Re(s_rightmost) / w (negative = unstable)",
        },
        &decay,
    )?;
    write_svg(
        Path::new("docs/img/damping_ratio.svg"),
        Chart {
            title: "SSC loop: damping ratio of the pendulum root",
            x_label: "delay fraction tau/T",
            y_label: "zeta = -Re(s)/|s|",
        },
        &ratio,
    )?;
    // Stability boundary: the largest stable kc for each c (bisection on kc).
    let mut boundary = Vec::new();
    for &c in &cs {
        let stable = |k: f64| analyse(k, c).map(|r| r.stable()).unwrap_or(false);
        if !stable(0.01) {
            continue;
        }
        let (mut lo, mut hi) = (0.01, 0.999);
        if stable(hi) {
            boundary.push((c, hi));
            continue;
        }
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if stable(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        boundary.push((c, lo));
    }
    let chosen = vec![(0.2, 0.6)];
    write_svg(
        Path::new("docs/img/stability_boundary.svg"),
        Chart {
            title: "SSC loop: largest stable gain kc vs tau/T",
            x_label: "delay fraction tau/T",
            y_label: "kc at the stability boundary",
        },
        &[
            Series::line("stability boundary", boundary.clone()),
            Series::points("chosen default (kc 0.6, tau/T 0.2)", chosen),
        ],
    )?;
    println!("tau/T  kc_max");
    for (c, k) in boundary.iter().step_by(5) {
        println!("{c:5.3}  {k:5.3}");
    }
    println!("\ntau/T {}", kcs.map(|k| format!("   kc={k:<4}")).join(""));
    for &c in cs.iter().step_by(5) {
        let row: Vec<String> = kcs
            .iter()
            .map(|&k| match analyse(k, c) {
                Some(r) => format!(" {:5.3}/{:5.3}", r.damping, -r.abscissa),
                None => "      --    ".into(),
            })
            .collect();
        println!("{c:5.3} {}", row.join(""));
    }
    Ok(())
}
