//! `flightstack replay`: publishes a recording's samples back onto the bus
//! at the recorded pace (scaled by `--speed`), stamped with the replay's
//! clock, so tail, the model lab or a controller can run against a past
//! flight. The events stream is not replayed: commands from the past must
//! not land, stop or arm anything now. By default onto a bus of its own (a
//! prefix it makes up and prints); onto a shared bus only where no flight
//! process is alive, so a replay never flies a live vehicle.

use std::collections::HashMap;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context;
use ipc_types::{live_node_names, monotonic_now_ns, node_with_prefix, Stream, PREFIX_ENV};
use recorder::{topic_stream, AnyPublisher, AnySample};

/// One recorded sample: when it was logged (ns), its vehicle and the sample.
type Recorded = (u64, String, AnySample);

/// Reads every bus sample of `file` in log-time order; a recording whose
/// recorder was killed (no summary, no end magic) reads up to its last flushed chunk.
pub fn read_recording(file: &Path) -> anyhow::Result<Vec<Recorded>> {
    let bytes = std::fs::read(file).with_context(|| format!("read {}", file.display()))?;
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let mut samples = Vec::new();
    for message in mcap::MessageStream::new_with_options(&bytes, options)? {
        let message = match message {
            Ok(m) => m,
            // A truncated tail (a killed recorder's open chunk) ends the recording.
            Err(e) if !samples.is_empty() => {
                tracing::warn!("recording ends early: {e}");
                break;
            }
            Err(e) => return Err(e).with_context(|| format!("read {}", file.display())),
        };
        let Some((vehicle, stream)) = topic_stream(&message.channel.topic) else { continue };
        let sample = AnySample::from_json(stream, &message.data)
            .with_context(|| format!("{}: a {} message", file.display(), message.channel.topic))?;
        samples.push((message.log_time, vehicle.to_owned(), sample));
    }
    samples.sort_by_key(|(t, _, _)| *t);
    Ok(samples)
}

/// The processes whose nodes make a bus one a vehicle flies on (each names
/// its node after itself).
const FLIGHT_PROCESSES: [&str; 7] =
    ["controller", "waypointer", "mocap", "sim-plant", "radio", "bridge", "bridge-import"];

/// Where a replay publishes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReplayBus {
    /// A bus of its own: this iceoryx2 prefix.
    Own(String),
    /// The shell's bus (`FLIGHTSTACK_IOX_PREFIX`, else iceoryx2's default).
    Shared,
}

impl ReplayBus {
    /// A bus of this replay's own, named after its process id.
    pub fn own() -> Self {
        Self::Own(format!("replay_{}_", std::process::id()))
    }
}

/// Replays `file` at `speed` times the recorded pace onto `bus` until it ends or Ctrl-C.
pub fn run(file: &Path, speed: f64, bus: &ReplayBus) -> anyhow::Result<()> {
    let samples = read_recording(file)?;
    let Some(first) = samples.first().map(|(t, _, _)| *t) else {
        anyhow::bail!("{} holds no bus samples", file.display());
    };
    runtime::shutdown::install();
    let node = match bus {
        ReplayBus::Own(prefix) => {
            eprintln!("replaying onto a bus of its own; watch it with: {PREFIX_ENV}={prefix} flightstack tail");
            node_with_prefix("replay", Some(prefix))?
        }
        ReplayBus::Shared => {
            let node = node_with_prefix("replay", None)?;
            let flying: Vec<String> =
                live_node_names(&node)?.into_iter().filter(|n| FLIGHT_PROCESSES.contains(&n.as_str())).collect();
            anyhow::ensure!(
                flying.is_empty(),
                "--onto-bus: refused, flight processes run on this bus ({}): the replayed commands, setpoints and \
                 poses would reach their vehicle as fresh ones. Replay without --onto-bus (a bus of its own), or \
                 stop the flight first",
                flying.join(", ")
            );
            node
        }
    };
    let mut publishers: HashMap<(String, Stream), AnyPublisher> = HashMap::new();
    let started = Instant::now();
    let mut published = 0u64;
    for (log_time, vehicle, sample) in &samples {
        if runtime::shutdown::requested() {
            break;
        }
        let stream = sample.stream();
        if stream == Stream::Events {
            continue;
        }
        let due = started + Duration::from_secs_f64((log_time - first) as f64 * 1e-9 / speed);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let publisher = match publishers.entry((vehicle.clone(), stream)) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => e.insert(AnyPublisher::open(&node, vehicle, stream)?),
        };
        publisher.publish(sample.restamped(monotonic_now_ns()))?;
        published += 1;
    }
    eprintln!("replayed {published} samples of {} in {:.1} s", file.display(), started.elapsed().as_secs_f64());
    Ok(())
}
