//! `antisway freq` through the built binary: numbers, formats, crane overrides, exit codes.

use std::process::{Command, Output};

fn freq(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_antisway"))
        .arg("freq")
        .args(args)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn csv_rows(o: &Output) -> Vec<Vec<f64>> {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = stdout(o);
    let mut lines = text.lines();
    // The original eight columns keep their names and positions; the stretched Eq. 47
    // columns are appended, then the daemon's frequency and period.
    assert_eq!(
        lines.next().unwrap(),
        "length_m,mass_kg,eq1_hz,eq1_period_s,eq47_hz,eq47_period_s,eq46_stretch_hz,period_diff_pct,\
         eq47_stretched_hz,eq47_stretched_period_s,stretched_length_m,stretched_vs_eq47_pct,\
         daemon_hz,daemon_period_s"
    );
    lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

#[test]
fn fig5_range_matches_the_paper_and_eq1() {
    let rows = csv_rows(&freq(&[
        "--length", "15:35:5", "--mass", "50000", "--format", "csv",
    ]));
    assert_eq!(rows.len(), 5);
    assert_eq!(
        rows.iter().map(|r| r[0]).collect::<Vec<_>>(),
        vec![15.0, 20.0, 25.0, 30.0, 35.0]
    );
    // Eq. 47 periods: 7.628 s at 15 m, 11.761 s at 35 m (paper's Fig. 5 about 7.6 and 11.8).
    assert!(close(rows[0][5], 7.62785, 2e-6), "{:?}", rows[0]);
    assert!(close(rows[4][5], 11.7614, 2e-6), "{:?}", rows[4]);
    // Eq. 1 at 15 m: 6.527 s, independent of mass.
    assert!(close(rows[0][3], 6.52659, 2e-6), "{:?}", rows[0]);
    for r in &rows {
        // Frequency and period are consistent, the % difference is the period ratio.
        assert!(close(r[2] * r[3], 1.0, 1e-5) && close(r[4] * r[5], 1.0, 1e-5));
        assert!(close(r[7], (r[5] / r[3] - 1.0) * 100.0, 1e-4));
        // Eq. 46: sqrt(2k/m) / 2 pi = 1.00658 Hz at 50 t.
        assert!(close(r[6], 1.00658, 1e-5));
        // Stretched Eq. 47: each rope longer by about m g / (2k) = 0.245 m at 50 t (a little
        // more: the rope is slanted), the period longer than the published Eq. 47.
        assert!(close(r[8] * r[9], 1.0, 1e-5));
        let stretch = r[10] - r[0];
        assert!((0.2452..0.2455).contains(&stretch), "{r:?}");
        // (six significant digits in the periods: 1e-3 of a percent)
        assert!((r[11] - (r[9] / r[5] - 1.0) * 100.0).abs() < 2e-3, "{r:?}");
        assert!(r[9] > r[5]);
    }
    // 7.6917 s at 15 m and 11.8032 s at 35 m: within 0.1 % of the nonlinear model's FFT
    // periods (7.6980 s and 11.8053 s, `antisway study`), where the published Eq. 47 is off
    // by 0.91 % and 0.37 %.
    assert!(close(rows[0][9], 7.69170, 2e-6), "{:?}", rows[0]);
    assert!(close(rows[4][9], 11.8032, 2e-6), "{:?}", rows[4]);
    assert!(close(rows[0][9], 7.6980, 1e-3) && !close(rows[0][5], 7.6980, 5e-3));
    assert!(close(rows[4][9], 11.8053, 1e-3));
}

#[test]
fn lists_of_masses_and_json_agree() {
    let rows = csv_rows(&freq(&[
        "--length",
        "30",
        "--mass",
        "20000,80000",
        "--format",
        "csv",
    ]));
    assert!(close(rows[0][5], 10.5449, 2e-6) && close(rows[1][5], 11.0488, 2e-6));
    assert!(close(rows[0][3], 10.0919, 2e-6) && rows[0][3] == rows[1][3]);
    let o = freq(&[
        "--length",
        "30",
        "--mass",
        "20000,80000",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let t = v[1]["eq47_period_s"].as_f64().unwrap();
    assert!(close(t, 11.0488, 1e-5), "{t}");
    let ts = v[1]["eq47_stretched_period_s"].as_f64().unwrap();
    assert!(
        close(ts, rows[1][9], 1e-5) && close(ts, 11.1199, 1e-5),
        "{ts}"
    );
    assert!(close(
        v[1]["stretched_length_m"].as_f64().unwrap(),
        30.39246,
        1e-6
    ));
    // Fig. 6 ends: 20 t stretches the rope 0.098 m, 80 t 0.392 m.
    assert!(close(rows[0][10], 30.09811, 1e-6), "{:?}", rows[0]);
}

/// The table's header line and its first data row, split into cells.
fn table_head(o: &Output) -> (String, Vec<String>, Vec<String>) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = stdout(o);
    let mut lines = text.lines();
    let legend = lines.next().unwrap_or_default().to_string();
    // Titles are separated by two spaces or more; a title has single spaces inside.
    let titles: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split("  ")
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .map(String::from)
        .collect();
    let first: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split_whitespace()
        .map(String::from)
        .collect();
    (legend, titles, first)
}

#[test]
fn table_leads_with_the_daemons_frequency_and_names_its_formula() {
    let o = freq(&["--length", "25", "--mass", "30000"]);
    let text = stdout(&o);
    let (legend, titles, first) = table_head(&o);
    assert!(
        legend.starts_with(
            "DAEMON = the sway frequency the daemon uses: Eq. 47 on the statically stretched ropes"
        ) && legend.contains("frequency_model = \"elastic\""),
        "{text}"
    );
    assert_eq!(
        &titles[..6],
        [
            "length [m]",
            "mass [kg]",
            "DAEMON [Hz]",
            "DAEMON T [s]",
            "Eq.47s [Hz]",
            "Eq.47s T [s]"
        ],
        "{text}"
    );
    assert_eq!(titles.len(), first.len(), "{text}");
    // 25 m / 30 t: the daemon's 9.73068 s (0.102768 Hz) on a 25.14718 m rope, the published
    // Eq. 47 9.70036 s (0.103089 Hz), Eq. 1 9.05286 s.
    let col = |t: &str| -> &str {
        let i = titles
            .iter()
            .position(|x| x == t)
            .unwrap_or_else(|| panic!("no {t} in {text}"));
        &first[i]
    };
    assert_eq!(col("DAEMON T [s]"), "9.73068", "{text}");
    assert_eq!(col("DAEMON [Hz]"), "0.102768", "{text}");
    assert_eq!(col("Eq.47s T [s]"), "9.73068", "{text}");
    assert_eq!(col("Eq.47 T [s]"), "9.70036", "{text}");
    assert_eq!(col("Eq.47 [Hz]"), "0.103089", "{text}");
    assert_eq!(col("Eq.1 T [s]"), "9.05286", "{text}");
    assert_eq!(col("l_s [m]"), "25.14718", "{text}");
}

#[test]
fn the_commissioning_check_25_m_50_t_reads_0_100_hz_in_the_lead_column() {
    // README / docs/commissioning.md: the dashboard's frequency at 25 m / 50 t is ~0.100 Hz.
    let o = freq(&["--length", "25", "--mass", "50000"]);
    let (_, titles, first) = table_head(&o);
    assert_eq!(titles[2], "DAEMON [Hz]");
    let hz: f64 = first[2].parse().unwrap();
    assert!((0.1004..=0.1005).contains(&hz), "{hz}");
}

#[test]
fn the_daemon_column_follows_the_configured_frequency_model() {
    let dir = std::env::temp_dir().join(format!("antisway-freq-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (model, title, legend) in [
        ("rigid", "Eq.1 T [s]", "Eq. 1, rigid ropes"),
        (
            "elastic_unstretched",
            "Eq.47 T [s]",
            "Eq. 47 as published, at the unstretched length",
        ),
        (
            "elastic",
            "Eq.47s T [s]",
            "Eq. 47 on the statically stretched ropes",
        ),
    ] {
        let cfg = dir.join(format!("{model}.toml"));
        std::fs::write(
            &cfg,
            format!("[controller]\nfrequency_model = \"{model}\"\n"),
        )
        .unwrap();
        let args = [
            "--config",
            cfg.to_str().unwrap(),
            "--length",
            "25",
            "--mass",
            "50000",
        ];
        let o = freq(&args);
        let (l, titles, first) = table_head(&o);
        assert!(
            l.contains(legend) && l.contains(&format!("\"{model}\"")),
            "{l}"
        );
        let i = titles.iter().position(|t| t == title).unwrap();
        assert_eq!(first[3], first[i], "{model}: {titles:?} {first:?}");
        let mut csv_args = args.to_vec();
        csv_args.extend(["--format", "csv"]);
        let rows = csv_rows(&freq(&csv_args));
        let expected = match model {
            "rigid" => rows[0][3],
            "elastic_unstretched" => rows[0][5],
            _ => rows[0][9],
        };
        assert!(close(rows[0][13], expected, 1e-9) && close(rows[0][12] * rows[0][13], 1.0, 1e-5));
        let o = freq(&[csv_args[..2].to_vec(), vec!["--format", "json"]].concat());
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(v[0]["daemon_model"], model);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn crane_parameters_from_flags_and_config_file() {
    let stiff = csv_rows(&freq(&["--k", "2e6", "--format", "csv"]));
    let dir = std::env::temp_dir().join(format!("antisway-freq-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("crane.toml");
    std::fs::write(&cfg, "[crane]\nk = 2000000\n\n[other]\nignored = true\n").unwrap();
    let from_file = csv_rows(&freq(&[
        "--config",
        cfg.to_str().unwrap(),
        "--format",
        "csv",
    ]));
    assert_eq!(stiff, from_file);
    // Stiffer cables: Eq. 47 closer to Eq. 1, Eq. 46 higher by sqrt(2).
    let base = csv_rows(&freq(&["--format", "csv"]));
    assert!(stiff[0][7] < base[0][7]);
    assert!(close(stiff[0][6], base[0][6] * 2f64.sqrt(), 1e-5));
    // A flag overrides the file.
    let back = csv_rows(&freq(&[
        "--config",
        cfg.to_str().unwrap(),
        "--k",
        "1e6",
        "--format",
        "csv",
    ]));
    assert_eq!(back, base);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_arguments_exit_2_with_a_message_naming_them() {
    let dir = std::env::temp_dir().join(format!("antisway-freq-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let typo = dir.join("typo.toml");
    std::fs::write(&typo, "[crane]\nstiffness = 1e6\n").unwrap();
    let bad_model = dir.join("model.toml");
    std::fs::write(&bad_model, "[controller]\nfrequency_model = \"eq47\"\n").unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--length", "abc"], "--length"),
        (vec!["--length", "35:15:5"], "below start"),
        (vec!["--mass", "10:20:0"], "step"),
        (vec!["--mass", "-5"], "mass"),
        (vec!["--length", "1.5"], "too short"),
        (vec!["--k", "0"], "k must be greater than zero"),
        (vec!["--d", "1.0"], "sheave"),
        (
            vec!["--config", "/nonexistent/antisway.toml"],
            "cannot read",
        ),
        (vec!["--config", typo.to_str().unwrap()], "stiffness"),
        (
            vec!["--config", bad_model.to_str().unwrap()],
            "controller.frequency_model",
        ),
        (vec!["--format", "xml"], "xml"),
    ];
    for (args, needle) in cases {
        let o = freq(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?} printed a partial table");
    }
    std::fs::remove_dir_all(&dir).ok();
}
