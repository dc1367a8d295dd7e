//! `flightstack replay FILE.mcap [--speed X] [--onto-bus]`.

use std::path::PathBuf;

use clap::Args;

use crate::replay::ReplayBus;

/// Arguments of `flightstack replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The MCAP recording (`flightstack launch --record`, or a killed recorder's partial file).
    file: PathBuf,
    /// Playback speed: 1 is as recorded, 2 twice as fast.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Replay onto this shell's bus (`FLIGHTSTACK_IOX_PREFIX`, else
    /// iceoryx2's default) instead of a bus of its own: refused while a
    /// flight process (controller, waypointer, mocap, sim-plant, radio,
    /// bridge) runs there, since the replayed commands, setpoints and poses
    /// would reach a live vehicle as fresh ones.
    #[arg(long)]
    onto_bus: bool,
}

/// Runs `flightstack replay`.
pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.speed.is_finite() && args.speed > 0.0, "--speed must be above 0, got {}", args.speed);
    let bus = if args.onto_bus { ReplayBus::Shared } else { ReplayBus::own() };
    crate::replay::run(&args.file, args.speed, &bus)
}
