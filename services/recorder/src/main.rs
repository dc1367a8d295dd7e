//! `recorder`: every stream of the given vehicles into one MCAP file, until
//! SIGINT/SIGTERM; chunks are flushed every second, so even a killed
//! recorder leaves a readable file.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use ipc_types::{monotonic_now_ns, node_with_prefix, Stream};
use recorder::{AnySubscriber, McapRecorder};
use runtime::DeadlineTimer;

/// How often the subscribers are drained, Hz: well inside the 4-sample
/// queues of the fastest (200 Hz) stream.
const POLL_HZ: f64 = 500.0;

/// Command line of the `recorder` process.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// The MCAP file to write.
    #[arg(long)]
    out: PathBuf,
    /// Vehicles to record (repeat the flag for several).
    #[arg(long = "vehicle", default_value = "cf1")]
    vehicles: Vec<String>,
}

fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::shutdown::install();
    let args = Args::parse();
    let node = node_with_prefix("recorder", None)?;
    let mut subscribers = Vec::new();
    for vehicle in &args.vehicles {
        for &stream in Stream::all() {
            subscribers.push((vehicle.clone(), AnySubscriber::open(&node, vehicle, stream)?));
        }
    }
    let file = File::create(&args.out).with_context(|| format!("create {}", args.out.display()))?;
    let mut recording = McapRecorder::new(BufWriter::new(file))?;
    tracing::info!(out = %args.out.display(), streams = subscribers.len(), "recording");
    let mut timer = DeadlineTimer::at_rate_hz(POLL_HZ);
    while !runtime::shutdown::requested() {
        timer.wait();
        for (vehicle, subscriber) in &subscribers {
            let mut failed = None;
            subscriber.drain(|sample| {
                if failed.is_none() {
                    failed = recording.write(vehicle, &sample, monotonic_now_ns()).err();
                }
            })?;
            if let Some(e) = failed {
                return Err(e);
            }
        }
    }
    let messages = recording.messages();
    recording.finish()?;
    tracing::info!(messages, out = %args.out.display(), "recording finished");
    Ok(())
}
