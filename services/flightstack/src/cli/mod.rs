//! Command-line parsing and dispatch.

mod experiment_cmd;
mod gains_cmd;
mod sim_cmd;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// flightstack: fly a Crazyflie from the lab PC, or its simulator, and compare
/// the vehicle model with what it measured.
#[derive(Debug, Parser)]
#[command(version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Design the onboard attitude gains (LQR + feedforward, thesis ch. 4.1),
    /// compare them with the thesis's and write the firmware's gains file.
    Gains(gains_cmd::GainsArgs),
    /// Fly the thesis's ground-effect experiment in lockstep with each
    /// controller and score it with the thesis's indices (Tables 5.1, 5.2).
    Experiment(experiment_cmd::ExperimentArgs),
    /// The plant simulator in lockstep (no processes, faster than real time).
    Sim {
        #[command(subcommand)]
        command: sim_cmd::SimCommand,
    },
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Gains(args) => gains_cmd::run(args),
        Command::Sim { command } => sim_cmd::run(command),
        Command::Experiment(args) => experiment_cmd::run(args),
    }
}

/// The repository root this binary was built from (for default file paths).
pub fn repository_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}
