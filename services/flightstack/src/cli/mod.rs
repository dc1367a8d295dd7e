//! Command-line parsing and dispatch.

mod bench_cmd;
mod event_cmd;
mod experiment_cmd;
mod gains_cmd;
mod launch_cmd;
mod model_cmd;
mod replay_cmd;
mod sim_cmd;
mod tail_cmd;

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
    /// Start every process of a profile (default deploy/sim.toml: the
    /// simulator, MRAC-RBF, the ground-effect cycles) on the iceoryx2 bus;
    /// stop them on Ctrl-C or after --duration and print the summary.
    Launch(launch_cmd::LaunchArgs),
    /// List the live streams, or print their samples as they arrive
    /// (--json lines, --count N), or their rate, age and gaps (--stats).
    Tail(tail_cmd::TailArgs),
    /// Send a flight event to a running stack: land-now or emergency-stop.
    Event(event_cmd::EventArgs),
    /// Publish an MCAP recording back onto the bus at its recorded pace (--speed X).
    Replay(replay_cmd::ReplayArgs),
    /// Design the onboard attitude gains (LQR + feedforward, thesis ch. 4.1),
    /// compare them with the thesis's and write the firmware's gains file.
    Gains(gains_cmd::GainsArgs),
    /// Fly the thesis's ground-effect experiment in lockstep with each
    /// controller and score it with the thesis's indices (Tables 5.1, 5.2).
    Experiment(experiment_cmd::ExperimentArgs),
    /// The model lab: compare a vehicle model with flight logs, find where it
    /// fails and which physical effect is missing, add it, watch the error fall.
    Model {
        #[command(subcommand)]
        command: model_cmd::ModelCommand,
    },
    /// Measure the stack on this machine in one run: the bus hop against UDP,
    /// NatNet datagram to setpoint, the controller's period idle and loaded
    /// with and without SCHED_FIFO, memory and CPU per process, 1 to 8
    /// vehicles; each against its target (--short: about a minute).
    Bench(bench_cmd::BenchArgs),
    /// The plant simulator in lockstep (no processes, faster than real time).
    Sim {
        #[command(subcommand)]
        command: sim_cmd::SimCommand,
    },
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Launch(args) => launch_cmd::run(args),
        Command::Tail(args) => tail_cmd::run(args),
        Command::Event(args) => event_cmd::run(args),
        Command::Replay(args) => replay_cmd::run(args),
        Command::Gains(args) => gains_cmd::run(args),
        Command::Sim { command } => sim_cmd::run(command),
        Command::Experiment(args) => experiment_cmd::run(args),
        Command::Model { command } => model_cmd::run(command),
        Command::Bench(args) => bench_cmd::run(args),
    }
}
