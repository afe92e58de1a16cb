//! `antisway freq`: to be completed (table of Eq. 1 / 46 / 47).

use clap::Args;

#[derive(Debug, Args)]
pub struct FreqArgs {
    /// Unstretched cable length(s) [m].
    #[arg(long, default_value = "25")]
    pub length: String,
    /// Suspended mass(es) [kg].
    #[arg(long, default_value = "30000")]
    pub mass: String,
}

pub fn run(args: FreqArgs) -> anyhow::Result<()> {
    use antisway::model::{elastic_omega_sq, rigid_omega_sq, CraneParams, Frequencies};
    let p = CraneParams::default();
    let lo: f64 = args
        .length
        .parse()
        .map_err(|_| super::UsageError(format!("--length: not a number: {}", args.length)))?;
    let m: f64 = args
        .mass
        .parse()
        .map_err(|_| super::UsageError(format!("--mass: not a number: {}", args.mass)))?;
    p.check_operating_point(lo, m)
        .map_err(|e| super::UsageError(e.to_string()))?;
    let e = Frequencies::from_omega_sq(elastic_omega_sq(&p, lo, m));
    let r = Frequencies::from_omega_sq(rigid_omega_sq(&p, lo));
    println!(
        "{lo} m {m} kg: Eq.47 {:.6} Hz ({:.5} s), Eq.1 {:.6} Hz ({:.5} s)",
        e.hz, e.period, r.hz, r.period
    );
    Ok(())
}
