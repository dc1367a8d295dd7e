//! `flightstack launch [PROFILE] [--duration S] [--record FILE.mcap] [--json FILE]`.

use std::path::PathBuf;

use clap::Args;

use launch::defaults::{DefaultFiles, DEFAULT_PROFILE};
use launch::LaunchOptions;

/// Arguments of `flightstack launch`.
#[derive(Debug, Args)]
pub struct LaunchArgs {
    /// Profile file (TOML); without it the built-in copy of deploy/sim.toml:
    /// the simulator, MRAC-RBF, the ground-effect cycles.
    profile: Option<PathBuf>,
    /// Stop every process after this many seconds (else on Ctrl-C).
    #[arg(long)]
    duration: Option<f64>,
    /// Also start the recorder, writing every stream to this MCAP file.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Write the summary (stream rates, tracking indices) as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Runs `flightstack launch`; fails when a process failed.
pub fn run(args: LaunchArgs) -> anyhow::Result<()> {
    if let Some(d) = args.duration {
        anyhow::ensure!(d.is_finite() && d > 0.0, "--duration must be a number of seconds above 0, got {d}");
    }
    // Ctrl-C from here on stops the launch cleanly, so the defaults' copy is removed.
    runtime::shutdown::install();
    // Kept until the processes have ended: they read the files by path.
    let defaults = match args.profile {
        Some(_) => None,
        None => Some(DefaultFiles::write()?),
    };
    let profile = match (&args.profile, &defaults) {
        (Some(file), _) => file.clone(),
        (None, Some(files)) => {
            eprintln!("flying the built-in {DEFAULT_PROFILE} (copied to {} for the run)", files.dir().display());
            files.profile()
        }
        (None, None) => unreachable!("the defaults are written without a profile"),
    };
    let shown_as = defaults.as_ref().map(|_| format!("{DEFAULT_PROFILE} (built in)"));
    let options = LaunchOptions {
        profile,
        shown_as,
        duration_s: args.duration,
        record: args.record,
        json: args.json,
        quiet: false,
    };
    anyhow::ensure!(launch::run(&options)?.all_ok(), "a process failed (see the summary)");
    Ok(())
}
