//! The `antisway` command line: one binary, one subcommand per job.
#![forbid(unsafe_code)]

mod cli;

use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

/// Anti-sway control for quay-side container cranes.
#[derive(Debug, Parser)]
#[command(name = "antisway", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Sway and stretch frequencies: Eq. 1 (rigid) vs Eq. 47 (elastic) vs Eq. 46.
    Freq(cli::freq::FreqArgs),
    /// The daemon: Modbus TCP to the PLC, control cycle, metrics on HTTP (systemd runs this).
    Run(cli::run::RunArgs),
    /// Simulated PLC + daemon on loopback: a container move in bypass, then with anti-sway.
    Demo(cli::demo::DemoArgs),
    /// Fit the crane's sway model (k, J, rope-length offset) to recorded free sways.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Ask a running daemon's /healthz (or /readyz): exit 0 when it answers ok (container
    /// health checks; no curl needed).
    Health(cli::health::HealthArgs),
    /// Validate the settings and print the effective values (exit 2 with the key named).
    CheckConfig(cli::check_config::CheckConfigArgs),
    /// The simulated crane PLC: a Modbus TCP server backed by the nonlinear plant.
    Sim(cli::sim::SimArgs),
    /// Offline closed-loop runs of the controller variants on the nonlinear model.
    Simulate(cli::simulate::SimulateArgs),
    /// Reproduce the paper's validation (Figs. 4-6): nonlinear model, pulse, FFT, plots.
    Study(cli::study::StudyArgs),
    /// Print the shell completion script (bash, zsh, fish, elvish, powershell) to stdout.
    Completions(cli::generate::CompletionsArgs),
    /// Print the antisway(1) manual page (roff) to stdout.
    #[command(hide = true)]
    Manpage(cli::generate::ManpageArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Freq(args) => cli::freq::run(args),
        Command::Run(args) => cli::run::run(args),
        Command::CheckConfig(args) => cli::check_config::run(args),
        Command::Calibrate(args) => cli::calibrate::run(args),
        Command::Health(args) => cli::health::run(args),
        Command::Demo(args) => cli::demo::run(args),
        Command::Simulate(args) => cli::simulate::run(args),
        Command::Sim(args) => cli::sim::run(args),
        Command::Study(args) => cli::study::run(args),
        Command::Completions(args) => cli::generate::completions(args, Cli::command()),
        Command::Manpage(args) => cli::generate::manpage(args, Cli::command()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("antisway: error: {}", cli::error_line(&e));
            ExitCode::from(cli::exit_code(&e))
        }
    }
}
