//! `antisway check-config [--config FILE]`: load and validate the settings exactly as
//! `antisway run` would, then print the effective settings as TOML (exit 0) or every problem,
//! each naming its key (exit 2).

use std::path::PathBuf;

use clap::Args;

use antisway::settings::{self, FileLayer};

#[derive(Debug, Args)]
pub struct CheckConfigArgs {
    /// Settings file (TOML). Default: /etc/antisway/antisway.toml if present, else
    /// config/default.toml if present, else built-in defaults. ANTISWAY__SECTION__KEY
    /// environment variables override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

/// Loads the settings, mapping every settings error to exit code 2. Every command loads
/// them here, with the simulator's check of `sim.scenario_file` (the settings tree sits
/// below the simulator and cannot read a scenario itself).
pub fn load(config: Option<&std::path::Path>) -> anyhow::Result<settings::Loaded> {
    settings::load_with(config, &antisway::sim::plc::sim_config::check_scenario_file)
        .map_err(|e| super::UsageError(format!("invalid settings (nothing started):\n{e}")).into())
}

pub fn run(args: CheckConfigArgs) -> anyhow::Result<()> {
    let loaded = load(args.config.as_deref())?;
    let source = match &loaded.file {
        FileLayer::Explicit(p) => format!("defaults + {} (--config) + environment", p.display()),
        FileLayer::Found(p) => format!("defaults + {} + environment", p.display()),
        FileLayer::None => "defaults + environment (no settings file found)".to_string(),
    };
    let toml = loaded
        .settings
        .to_toml()
        .map_err(|e| anyhow::anyhow!("cannot print the settings: {e}"))?;
    println!("# antisway effective settings: OK\n# layers: {source}\n\n{toml}");
    Ok(())
}
