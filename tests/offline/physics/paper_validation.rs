//! The paper's validation (Masoud 2008, Figs. 4-6) reproduced through the public study API:
//! nonlinear model, square trolley pulse, 900 s, FFT peak picking.

use antisway::model::CraneParams;
use antisway::study::{paper_cases, run_case, Case, CaseResult, Figure, PulseSpec, StudySettings};
use rayon::prelude::*;

fn run_all() -> Vec<CaseResult> {
    let p = CraneParams::default();
    let s = StudySettings::default();
    paper_cases()
        .into_par_iter()
        .map(|c| run_case(&p, c, &s).unwrap())
        .collect()
}

#[test]
fn paper_figures_4_5_6_are_reproduced() {
    let results = run_all();
    assert_eq!(results.len(), 18);

    // Fig. 4: the sway peaks the paper read off its spectra at 25 m.
    for (mass, paper_hz) in [(30e3, 0.102), (80e3, 0.100)] {
        let r = results
            .iter()
            .find(|r| r.case.figure == Figure::Fig4 && r.case.mass == mass)
            .unwrap();
        let err = (r.sway_sim_hz - paper_hz).abs() / paper_hz;
        assert!(
            err < 0.02,
            "Fig. 4, {mass} kg: simulated {} Hz vs paper {paper_hz} Hz",
            r.sway_sim_hz
        );
    }
    // The heavier payload sways slower, as the paper's two spectra show.
    let f4: Vec<_> = results
        .iter()
        .filter(|r| r.case.figure == Figure::Fig4)
        .collect();
    assert!(f4[1].sway_sim_hz < f4[0].sway_sim_hz);

    // Figs. 5 and 6: Eq. 47 tracks the simulation, Eq. 1 does not, at every point; Eq. 47
    // on the stretched ropes is closer still (measured: worst -0.082 % at 15 m / 50 t, against
    // -0.912 % for the published form; docs/model.md).
    let sweeps: Vec<_> = results
        .iter()
        .filter(|r| r.case.figure != Figure::Fig4)
        .collect();
    assert_eq!(sweeps.len(), 16);
    for r in &sweeps {
        let (lo, m) = (r.case.length, r.case.mass);
        assert!(
            r.eq47_error_pct().abs() < 1.5,
            "{lo} m {m} kg: Eq. 47 period error {:.3} %",
            r.eq47_error_pct()
        );
        let stretched = r.eq47_stretched_error_pct();
        assert!(
            stretched.abs() <= 0.2,
            "{lo} m {m} kg: stretched Eq. 47 period error {stretched:.3} %"
        );
        assert!(
            stretched.abs() < r.eq47_error_pct().abs() / 4.0,
            "{lo} m {m} kg: stretched {stretched:.3} % not well inside published {:.3} %",
            r.eq47_error_pct()
        );
        // Both elastic forms are still slightly short (the residual grows with m / lo).
        assert!(stretched < 0.0 && r.eq47_error_pct() < stretched);
        assert!(
            r.eq1_error_pct().abs() > 4.0,
            "{lo} m {m} kg: Eq. 1 period error only {:.3} %",
            r.eq1_error_pct()
        );
        // The paper's magnitudes (Fig. 5: ~7.6 s at 15 m to ~11.8 s at 35 m; Fig. 6:
        // ~10.5 s at 20 t to ~11.1 s at 80 t).
        assert!(
            (7.0..12.5).contains(&r.sway_sim_period()),
            "{}",
            r.sway_sim_period()
        );
    }
    // Period rises with cable length (Fig. 5) and, gently, with mass (Fig. 6).
    for fig in [Figure::Fig5, Figure::Fig6] {
        let periods: Vec<f64> = sweeps
            .iter()
            .filter(|r| r.case.figure == fig)
            .map(|r| r.sway_sim_period())
            .collect();
        assert!(
            periods.windows(2).all(|w| w[1] > w[0]),
            "{fig:?}: {periods:?}"
        );
    }
}

/// Beyond the paper's two sweeps: the corners and centre of the operating range (15/25/35 m x
/// 20/50/80 t), where the published Eq. 47 is worst (heavy payload, short ropes). The
/// stretched form stays within 0.2 % and at least 4 times closer than the published one at
/// every point.
#[test]
fn stretched_eq47_holds_over_the_operating_grid() {
    let p = CraneParams::default();
    let s = StudySettings::default();
    let cases: Vec<Case> = [15.0, 25.0, 35.0]
        .into_iter()
        .flat_map(|length| {
            [20e3, 50e3, 80e3].into_iter().map(move |mass| Case {
                figure: Figure::Fig5,
                length,
                mass,
            })
        })
        .collect();
    let results: Vec<CaseResult> = cases
        .into_par_iter()
        .map(|c| run_case(&p, c, &s).unwrap())
        .collect();
    let mut worst_published = 0.0f64;
    let mut worst_stretched = 0.0f64;
    for r in &results {
        let (lo, m) = (r.case.length, r.case.mass);
        let (published, stretched) = (r.eq47_error_pct(), r.eq47_stretched_error_pct());
        assert!(
            stretched.abs() <= 0.2 && stretched.abs() < published.abs() / 4.0,
            "{lo} m {m} kg: stretched {stretched:.3} % vs published {published:.3} %"
        );
        worst_published = worst_published.max(published.abs());
        worst_stretched = worst_stretched.max(stretched.abs());
    }
    // 80 t on 15 m: the published form is off by well over 1 %.
    assert!(worst_published > 1.2, "{worst_published}");
    assert!(worst_stretched < 0.2, "{worst_stretched}");
}

/// The study runs with 5 ms RK4 steps for speed. The sway peak must not move against a
/// 1 ms run by more than a small fraction of the 0.2 % resolution target.
#[test]
fn five_ms_step_gives_the_same_peaks_as_one_ms() {
    let p = CraneParams::default();
    let case = Case {
        figure: Figure::Fig4,
        length: 15.0,
        mass: 20e3,
    };
    let coarse = StudySettings::default();
    let fine = StudySettings {
        pulse: PulseSpec {
            step: 0.001,
            ..coarse.pulse
        },
        ..coarse
    };
    let a = run_case(&p, case, &coarse).unwrap();
    let b = run_case(&p, case, &fine).unwrap();
    let sway = (a.sway_sim_hz - b.sway_sim_hz).abs() / b.sway_sim_hz;
    let stretch = (a.stretch_sim_hz - b.stretch_sim_hz).abs() / b.stretch_sim_hz;
    assert!(sway < 2e-4, "sway 5 ms vs 1 ms: {sway:e}");
    assert!(stretch < 2e-4, "stretch 5 ms vs 1 ms: {stretch:e}");
}

#[test]
fn bad_study_settings_are_named_errors() {
    let p = CraneParams::default();
    let case = paper_cases()[0];
    let s = StudySettings {
        pulse: PulseSpec {
            step: 0.5,
            ..PulseSpec::default()
        },
        ..StudySettings::default()
    };
    let e = run_case(&p, case, &s).unwrap_err();
    assert!(e.to_string().contains("step"), "{e}");
    let short = Case {
        length: 1.0,
        ..case
    };
    let e = run_case(&p, short, &StudySettings::default()).unwrap_err();
    assert!(e.to_string().contains("too short"), "{e}");
}

/// `antisway study` through the binary: a short run writes the table, CSVs and SVGs; a bad
/// setting exits 2 naming it.
#[test]
fn study_command_writes_outputs_and_rejects_bad_settings() {
    let dir = std::env::temp_dir().join(format!("antisway-study-{}", std::process::id()));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_antisway"))
        .args(["study", "--duration", "120", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8(o.stdout).unwrap();
    assert_eq!(table.lines().count(), 19, "{table}");
    for f in [
        "summary.csv",
        "fig4_spectrum.csv",
        "fig5_period_vs_length.csv",
        "fig6_period_vs_mass.csv",
        "fig4_spectrum.svg",
        "fig4_vertical_spectrum.svg",
        "fig5_period_vs_length.svg",
        "fig6_period_vs_mass.svg",
    ] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(text.len() > 200, "{f} is nearly empty");
    }
    let summary = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 19);
    // The three sway formulas side by side: the table's header, the CSVs' columns (the
    // stretched ones appended, the older columns where they were) and the plot legends.
    let header = table.lines().next().unwrap();
    for col in ["Eq47 T", "Eq47s T", "Eq1 T", "err47s%"] {
        assert!(header.contains(col), "{header}");
    }
    let columns: Vec<&str> = summary.lines().next().unwrap().split(',').collect();
    assert_eq!(columns[5], "eq47_period_s");
    assert_eq!(columns[7], "eq1_period_s");
    assert_eq!(
        &columns[12..],
        [
            "eq47_stretched_period_s",
            "eq47_stretched_error_pct",
            "stretched_length_m"
        ]
    );
    for stem in ["fig5_period_vs_length", "fig6_period_vs_mass"] {
        let csv = std::fs::read_to_string(dir.join(format!("{stem}.csv"))).unwrap();
        assert!(
            csv.starts_with(
                "x,simulated_period_s,eq47_period_s,eq1_period_s,eq47_error_pct,eq1_error_pct,\
                 eq47_stretched_period_s,eq47_stretched_error_pct\n"
            ),
            "{stem}: {csv}"
        );
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        for legend in ["as published", "stretched ropes", "Eq. 1", "simulated"] {
            assert!(svg.contains(legend), "{stem}.svg lacks {legend}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();

    let o = std::process::Command::new(env!("CARGO_BIN_EXE_antisway"))
        .args(["study", "--step", "0.5", "--out"])
        .arg(std::env::temp_dir().join("antisway-study-never"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("step"));
}
