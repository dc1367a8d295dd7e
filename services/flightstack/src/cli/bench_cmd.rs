//! `flightstack bench [--short] [--json FILE]`.

use std::path::PathBuf;
use std::process::Command;

use anyhow::Context;
use bench::hop::{Transport, Waiting};
use clap::Args;

/// Arguments of `flightstack bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// A short run (about a minute, fewer samples), as CI runs it.
    #[arg(long)]
    short: bool,
    /// Also write every figure as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Internal: be the receiving process of a hop measurement.
    #[arg(long, hide = true, num_args = 3, value_names = ["TRANSPORT", "WAITING", "COUNT"])]
    peer: Option<Vec<String>>,
}

/// Runs `flightstack bench` (or, with `--peer`, one hop measurement's receiver).
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    if let Some(peer) = &args.peer {
        let transport = Transport::parse(&peer[0]).with_context(|| format!("--peer: no transport {:?}", peer[0]))?;
        let waiting = Waiting::parse(&peer[1]).with_context(|| format!("--peer: no way of waiting {:?}", peer[1]))?;
        let count = peer[2].parse().with_context(|| format!("--peer: {:?} is no count", peer[2]))?;
        return bench::hop::serve_peer(transport, waiting, count);
    }
    let length = if args.short { bench::Length::Short } else { bench::Length::Full };
    let exe = std::env::current_exe().context("find the flightstack executable for the hop's peer")?;
    let peer = |peer_args: &[String]| {
        let mut command = Command::new(&exe);
        command.arg("bench").arg("--peer").args(peer_args);
        command
    };
    let report = bench::run(length, peer, |what| eprintln!("[bench] {what}"))?;
    bench::print(&report);
    if let Some(file) = &args.json {
        std::fs::write(file, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("write {}", file.display()))?;
    }
    Ok(())
}
