//! `recorder`: every stream of the given vehicles into one MCAP file, until
//! SIGINT/SIGTERM; chunks are flushed every second, so even a killed
//! recorder leaves a readable file. A write error (a full disk, a file-size
//! limit) ends it with an error naming the file and exit status 1; the
//! chunks flushed before stay readable.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use crate::{AnySubscriber, McapRecorder};
use anyhow::Context;
use clap::Parser;
use ipc_types::{monotonic_now_ns, node_with_prefix, ProcessState, Stream};
use runtime::{DeadlineTimer, HeartbeatSender};

/// How often the subscribers are drained, Hz: well inside the 8-sample
/// queues of the fastest stream (setpoints, about 320 Hz).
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

/// Runs the `recorder` process: its command line from this process's
/// arguments, until SIGINT/SIGTERM.
pub fn main() {
    runtime::init_logging();
    runtime::realtime::apply_from_env();
    runtime::shutdown::install();
    ignore_file_size_signal();
    if let Err(e) = run(&Args::parse()) {
        tracing::error!("{e:#}");
        std::process::exit(1);
    }
}

/// Past an RLIMIT_FSIZE limit the kernel kills a writer with SIGXFSZ;
/// ignored, the write fails with EFBIG and the recorder ends cleanly.
fn ignore_file_size_signal() {
    // SAFETY: setting a signal's disposition to SIG_IGN installs no handler
    // code and affects only how this process treats SIGXFSZ.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

fn run(args: &Args) -> anyhow::Result<()> {
    let node = node_with_prefix("recorder", None)?;
    let mut subscribers = Vec::new();
    let mut heartbeats = Vec::new();
    for vehicle in &args.vehicles {
        for &stream in Stream::all() {
            subscribers.push((vehicle.clone(), AnySubscriber::open(&node, vehicle, stream)?));
        }
        heartbeats.push(HeartbeatSender::open(&node, vehicle, "recorder")?);
    }
    let out = args.out.display();
    let file = File::create(&args.out).with_context(|| format!("create {out}"))?;
    let mut recording = McapRecorder::new(BufWriter::new(file)).with_context(|| format!("write {out}"))?;
    tracing::info!(%out, streams = subscribers.len(), "recording");
    let mut timer = DeadlineTimer::at_rate_hz(POLL_HZ);
    while !runtime::shutdown::requested() {
        timer.wait();
        for heartbeat in &mut heartbeats {
            heartbeat.beat(ProcessState::Running);
        }
        for (vehicle, subscriber) in &subscribers {
            let mut failed = None;
            subscriber.drain(|sample| {
                if failed.is_none() {
                    failed = recording.write(vehicle, &sample, monotonic_now_ns()).err();
                }
            })?;
            if let Some(e) = failed {
                return Err(e.context(format!("write {out}: recording stopped, the chunks flushed before read back")));
            }
        }
    }
    let messages = recording.messages();
    recording.finish().with_context(|| format!("finish {out}"))?;
    tracing::info!(messages, %out, "recording finished");
    Ok(())
}
