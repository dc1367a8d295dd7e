//! `flightstack tail [STREAM...] [--json] [--count N] [--stats]`.

use clap::Args;

use crate::tail::{TailMode, TailOptions};

/// Arguments of `flightstack tail`.
#[derive(Debug, Args)]
pub struct TailArgs {
    /// Streams to print, `<vehicle>/<stream>` or `<stream>` (of --vehicle); none lists the live streams.
    streams: Vec<String>,
    /// Vehicle of the streams given without one.
    #[arg(long, default_value = "cf1")]
    vehicle: String,
    /// One JSON object per line instead of readable lines.
    #[arg(long)]
    json: bool,
    /// Stop after this many samples (all streams together).
    #[arg(long)]
    count: Option<u64>,
    /// Print each stream's rate, age and gaps once a second instead of its samples.
    #[arg(long, conflicts_with = "json")]
    stats: bool,
}

/// Runs `flightstack tail`.
pub fn run(args: TailArgs) -> anyhow::Result<()> {
    let mode = match (args.stats, args.json) {
        (true, _) => TailMode::Stats,
        (false, true) => TailMode::Json,
        (false, false) => TailMode::Readable,
    };
    crate::tail::run(&TailOptions { streams: args.streams, vehicle: args.vehicle, mode, count: args.count })
}
