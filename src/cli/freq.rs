//! `antisway freq`: the sway frequency the daemon uses (the formula `controller.frequency_model`
//! selects: Eq. 47 on the statically stretched ropes by default), then for comparison Eq. 1
//! (rigid) vs Eq. 47 (elastic, as published at the unstretched length) vs Eq. 47 on the
//! stretched ropes, and the Eq. 46 stretch frequency, over a grid of cable lengths and masses.
//!
//! The table a person reads leads with the daemon's frequency and names its formula. The CSV
//! keeps the original twelve columns in their positions (scripts read it by position or by
//! name) and appends the daemon's frequency and period; the JSON also names the formula.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use serde::Serialize;

use antisway::model::{
    elastic_omega_sq, rigid_omega_sq, stretch_omega_sq, stretched_elastic_omega_sq,
    stretched_length, CraneParams, Frequencies, FrequencyModel,
};

use super::UsageError;

/// Largest number of values one `--length` or `--mass` argument may expand to.
const MAX_VALUES: usize = 10_000;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Table,
    Csv,
    Json,
}

#[derive(Debug, Args)]
pub struct FreqArgs {
    /// Unstretched cable length(s) [m]: a value, a comma list, or start:stop:step
    /// (stop included), e.g. `25`, `15,25,35`, `15:35:5`.
    #[arg(long, default_value = "25", allow_hyphen_values = true)]
    pub length: String,
    /// Suspended mass(es) [kg] (what the load cell reads), same syntax as --length.
    #[arg(long, default_value = "30000", allow_hyphen_values = true)]
    pub mass: String,
    /// TOML file whose [crane] table sets crane parameters (d, w, r, k, gyration_radius, g);
    /// keys not given keep the paper's values; flags below override the file. Its
    /// `[controller] frequency_model` picks the daemon's formula (default "elastic").
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Trolley sheave spacing [m].
    #[arg(long, allow_hyphen_values = true)]
    pub d: Option<f64>,
    /// Spreader sheave spacing [m].
    #[arg(long, allow_hyphen_values = true)]
    pub w: Option<f64>,
    /// Spreader sheave line to payload centre of mass [m].
    #[arg(long, allow_hyphen_values = true)]
    pub r: Option<f64>,
    /// Stiffness of one hoist cable [N/m].
    #[arg(long, allow_hyphen_values = true)]
    pub k: Option<f64>,
    /// Payload radius of gyration in the sway plane [m].
    #[arg(long, allow_hyphen_values = true)]
    pub gyration_radius: Option<f64>,
    /// Gravitational acceleration [m/s^2].
    #[arg(long, allow_hyphen_values = true)]
    pub g: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// One output row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Row {
    pub length_m: f64,
    pub mass_kg: f64,
    pub eq1_hz: f64,
    pub eq1_period_s: f64,
    pub eq47_hz: f64,
    pub eq47_period_s: f64,
    pub eq46_stretch_hz: f64,
    /// (T_eq47 - T_eq1) / T_eq1 * 100.
    pub period_diff_pct: f64,
    /// Eq. 47 on the statically stretched ropes [Hz].
    pub eq47_stretched_hz: f64,
    /// Eq. 47 on the statically stretched ropes [s].
    pub eq47_stretched_period_s: f64,
    /// The stretched rope length l_s it uses [m].
    pub stretched_length_m: f64,
    /// (T_eq47_stretched - T_eq47) / T_eq47 * 100: what the static stretch adds.
    pub stretched_vs_eq47_pct: f64,
    /// The formula the daemon uses (`controller.frequency_model`).
    pub daemon_model: &'static str,
    /// The sway frequency the daemon uses at this cable length and mass [Hz].
    pub daemon_hz: f64,
    /// Its period [s].
    pub daemon_period_s: f64,
}

pub fn run(args: FreqArgs) -> anyhow::Result<()> {
    let params = crane_params(&args)?;
    let model = match &args.config {
        Some(path) => frequency_model_from_file(path)?,
        None => FrequencyModel::default(),
    };
    let lengths = parse_values("--length", &args.length)?;
    let masses = parse_values("--mass", &args.mass)?;
    let rows = rows(&params, model, &lengths, &masses)?;
    let text = match args.format {
        Format::Table => table(model, &rows),
        Format::Csv => csv(&rows),
        Format::Json => serde_json::to_string_pretty(&rows).context("encoding JSON")? + "\n",
    };
    print!("{text}");
    Ok(())
}

/// The paper's crane, overlaid with the `[crane]` table of `--config`, then the flags.
pub fn crane_params(args: &FreqArgs) -> anyhow::Result<CraneParams> {
    let mut p = match &args.config {
        Some(path) => crane_from_file(path)?,
        None => CraneParams::default(),
    };
    let flags = [
        (&mut p.d, args.d),
        (&mut p.w, args.w),
        (&mut p.r, args.r),
        (&mut p.k, args.k),
        (&mut p.gyration_radius, args.gyration_radius),
        (&mut p.g, args.g),
    ];
    for (field, flag) in flags {
        if let Some(v) = flag {
            *field = v;
        }
    }
    p.validated()
        .map_err(|e| UsageError(format!("crane parameters: {e}")).into())
}

/// The TOML document of `--config`.
fn read_toml(path: &Path) -> Result<toml::Table, UsageError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| UsageError(format!("--config {}: cannot read: {e}", path.display())))?;
    toml::from_str(&text)
        .map_err(|e| UsageError(format!("--config {}: not valid TOML: {e}", path.display())))
}

/// The `[controller] frequency_model` of a TOML file: the formula the daemon run with that
/// file uses (the default when the key is not given).
pub fn frequency_model_from_file(path: &Path) -> anyhow::Result<FrequencyModel> {
    let doc = read_toml(path)?;
    let Some(value) = doc
        .get("controller")
        .and_then(|c| c.as_table())
        .and_then(|c| c.get("frequency_model"))
    else {
        return Ok(FrequencyModel::default());
    };
    value.clone().try_into::<FrequencyModel>().map_err(|_| {
        UsageError(format!(
            "--config {}: controller.frequency_model: expected \"elastic\", \
             \"elastic_unstretched\" or \"rigid\", got {value}",
            path.display()
        ))
        .into()
    })
}

/// What the daemon's formula is, in words.
fn model_description(model: FrequencyModel) -> &'static str {
    match model {
        FrequencyModel::Elastic => "Eq. 47 on the statically stretched ropes, length l_s",
        FrequencyModel::ElasticUnstretched => "Eq. 47 as published, at the unstretched length",
        FrequencyModel::Rigid => "Eq. 1, rigid ropes",
    }
}

/// Reads the `[crane]` table of a TOML file (other tables are ignored: the same file can be
/// the daemon's configuration).
pub fn crane_from_file(path: &Path) -> anyhow::Result<CraneParams> {
    let doc = read_toml(path)?;
    let mut merged = match toml::Value::try_from(CraneParams::default())
        .context("encoding the default crane parameters")?
    {
        toml::Value::Table(t) => t,
        _ => anyhow::bail!("default crane parameters did not encode as a table"),
    };
    match doc.get("crane") {
        None => {}
        Some(toml::Value::Table(t)) => {
            for (k, v) in t {
                // Integers are fine where a float is expected: `k = 1000000`.
                let v = match v {
                    toml::Value::Integer(i) => toml::Value::Float(*i as f64),
                    other => other.clone(),
                };
                merged.insert(k.clone(), v);
            }
        }
        Some(_) => {
            return Err(UsageError(format!(
                "--config {}: `crane` must be a table ([crane])",
                path.display()
            ))
            .into())
        }
    }
    toml::Value::Table(merged)
        .try_into::<CraneParams>()
        .map_err(|e| {
            UsageError(format!(
                "--config {}: [crane]: {}",
                path.display(),
                e.message()
            ))
            .into()
        })
}

/// Parses `25`, `15,25,35`, `15:35:5` or a comma list mixing both into values.
pub fn parse_values(flag: &str, text: &str) -> Result<Vec<f64>, UsageError> {
    let bad = |why: String| UsageError(format!("{flag} {text:?}: {why}"));
    let num = |s: &str| -> Result<f64, UsageError> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| bad(format!("{:?} is not a number", s.trim())))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(bad(format!("{v} is not a finite number")))
        }
    };
    let mut out = Vec::new();
    for item in text.split(',') {
        let parts: Vec<&str> = item.split(':').collect();
        match parts.as_slice() {
            [one] => out.push(num(one)?),
            [start, stop, step] => {
                let (start, stop, step) = (num(start)?, num(stop)?, num(step)?);
                if step <= 0.0 {
                    return Err(bad(format!("range step must be > 0, got {step}")));
                }
                if stop < start {
                    return Err(bad(format!(
                        "range stop {stop} is below start {start} (use start:stop:step)"
                    )));
                }
                let n = ((stop - start) / step + 1e-9).floor();
                if n >= MAX_VALUES as f64 {
                    return Err(bad(format!("range has more than {MAX_VALUES} values")));
                }
                out.extend((0..=n as usize).map(|i| start + step * i as f64));
            }
            _ => {
                return Err(bad(format!(
                    "{:?} is neither a number nor start:stop:step",
                    item.trim()
                )))
            }
        }
        if out.len() > MAX_VALUES {
            return Err(bad(format!("more than {MAX_VALUES} values")));
        }
    }
    Ok(out)
}

/// One row per (length, mass), lengths outermost, with the daemon's frequency from `model`.
/// Rejects an operating point the formulas cannot take, naming it.
pub fn rows(
    p: &CraneParams,
    model: FrequencyModel,
    lengths: &[f64],
    masses: &[f64],
) -> Result<Vec<Row>, UsageError> {
    let mut out = Vec::with_capacity(lengths.len() * masses.len());
    for &lo in lengths {
        for &m in masses {
            p.check_operating_point(lo, m)
                .map_err(|e| UsageError(format!("--length {lo} --mass {m}: {e}")))?;
            let rigid = Frequencies::from_omega_sq(rigid_omega_sq(p, lo));
            let elastic = Frequencies::from_omega_sq(elastic_omega_sq(p, lo, m));
            let stretch = Frequencies::from_omega_sq(stretch_omega_sq(p, m));
            let stretched = Frequencies::from_omega_sq(stretched_elastic_omega_sq(p, lo, m));
            let daemon = Frequencies::from_omega_sq(model.omega_sq(p, lo, m));
            out.push(Row {
                length_m: lo,
                mass_kg: m,
                eq1_hz: rigid.hz,
                eq1_period_s: rigid.period,
                eq47_hz: elastic.hz,
                eq47_period_s: elastic.period,
                eq46_stretch_hz: stretch.hz,
                period_diff_pct: (elastic.period / rigid.period - 1.0) * 100.0,
                eq47_stretched_hz: stretched.hz,
                eq47_stretched_period_s: stretched.period,
                stretched_length_m: stretched_length(p, lo, m),
                stretched_vs_eq47_pct: (stretched.period / elastic.period - 1.0) * 100.0,
                daemon_model: model.name(),
                daemon_hz: daemon.hz,
                daemon_period_s: daemon.period,
            });
        }
    }
    Ok(out)
}

/// `x` with `digits` significant digits, fixed notation.
fn sig(x: f64, digits: i32) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (digits - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// Number of CSV columns.
const COLUMNS: usize = 14;

const HEADERS: [&str; COLUMNS] = [
    "length_m",
    "mass_kg",
    "eq1_hz",
    "eq1_period_s",
    "eq47_hz",
    "eq47_period_s",
    "eq46_stretch_hz",
    "period_diff_pct",
    "eq47_stretched_hz",
    "eq47_stretched_period_s",
    "stretched_length_m",
    "stretched_vs_eq47_pct",
    "daemon_hz",
    "daemon_period_s",
];

/// Table titles, in the order of [`HEADERS`].
const TITLES: [&str; COLUMNS] = [
    "length [m]",
    "mass [kg]",
    "Eq.1 [Hz]",
    "Eq.1 T [s]",
    "Eq.47 [Hz]",
    "Eq.47 T [s]",
    "Eq.46 stretch [Hz]",
    "T47 vs T1 [%]",
    "Eq.47s [Hz]",
    "Eq.47s T [s]",
    "l_s [m]",
    "T47s vs T47 [%]",
    "DAEMON [Hz]",
    "DAEMON T [s]",
];

/// The table's column order (indices into [`HEADERS`]): the operating point, the daemon's
/// frequency and period, then the formulas compared.
const TABLE_ORDER: [usize; COLUMNS] = [0, 1, 12, 13, 8, 9, 4, 5, 2, 3, 6, 10, 11, 7];

fn cells(r: &Row) -> [String; COLUMNS] {
    [
        format!("{}", r.length_m),
        format!("{}", r.mass_kg),
        sig(r.eq1_hz, 6),
        sig(r.eq1_period_s, 6),
        sig(r.eq47_hz, 6),
        sig(r.eq47_period_s, 6),
        sig(r.eq46_stretch_hz, 6),
        format!("{:.4}", r.period_diff_pct),
        sig(r.eq47_stretched_hz, 6),
        sig(r.eq47_stretched_period_s, 6),
        sig(r.stretched_length_m, 7),
        format!("{:.4}", r.stretched_vs_eq47_pct),
        sig(r.daemon_hz, 6),
        sig(r.daemon_period_s, 6),
    ]
}

fn csv(rows: &[Row]) -> String {
    let mut s = HEADERS.join(",") + "\n";
    for r in rows {
        s += &(cells(r).join(",") + "\n");
    }
    s
}

fn table(model: FrequencyModel, rows: &[Row]) -> String {
    let titles: Vec<&str> = TABLE_ORDER.iter().map(|&i| TITLES[i]).collect();
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let c = cells(r);
            TABLE_ORDER.iter().map(|&i| c[i].clone()).collect()
        })
        .collect();
    let width: Vec<usize> = (0..COLUMNS)
        .map(|i| {
            body.iter()
                .map(|c| c[i].len())
                .chain([titles[i].len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "DAEMON = the sway frequency the daemon uses: {} \
         (controller.frequency_model = \"{}\"). The other columns compare the formulas.",
        model_description(model),
        model.name()
    );
    let line = |s: &mut String, c: &[&str]| {
        let parts: Vec<String> = c
            .iter()
            .zip(&width)
            .map(|(v, w)| format!("{v:>w$}"))
            .collect();
        let _ = writeln!(s, "{}", parts.join("  "));
    };
    line(&mut s, &titles);
    for c in &body {
        let refs: Vec<&str> = c.iter().map(String::as_str).collect();
        line(&mut s, &refs);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_lists_and_ranges() {
        assert_eq!(parse_values("--length", "25").unwrap(), vec![25.0]);
        assert_eq!(
            parse_values("--length", "15:35:5").unwrap(),
            vec![15.0, 20.0, 25.0, 30.0, 35.0]
        );
        assert_eq!(
            parse_values("--mass", "20000, 30000,40000:60000:10000").unwrap(),
            vec![20e3, 30e3, 40e3, 50e3, 60e3]
        );
        // 0.1 steps do not lose the stop value to rounding.
        assert_eq!(parse_values("--length", "1:2:0.1").unwrap().len(), 11);
        for bad in [
            "",
            "x",
            "1:2",
            "5:1:1",
            "1:5:0",
            "1:5:-1",
            "nan",
            "1:1e9:1e-3",
        ] {
            let e = parse_values("--length", bad).unwrap_err();
            assert!(e.0.starts_with("--length"), "{bad}: {e}");
        }
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.102_345_67, 6), "0.102346");
        assert_eq!(sig(9.700_234, 6), "9.70023");
        assert_eq!(sig(11.761_23, 6), "11.7612");
        assert_eq!(sig(0.015_812_34, 6), "0.0158123");
    }
}
