//! `flightstack replay FILE.mcap [--speed X]`.

use std::path::PathBuf;

use clap::Args;

/// Arguments of `flightstack replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The MCAP recording (`flightstack launch --record`, or a killed recorder's partial file).
    file: PathBuf,
    /// Playback speed: 1 is as recorded, 2 twice as fast.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
}

/// Runs `flightstack replay`.
pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.speed.is_finite() && args.speed > 0.0, "--speed must be above 0, got {}", args.speed);
    crate::replay::run(&args.file, args.speed)
}
