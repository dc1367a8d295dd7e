//! `flightstack tail`: lists the live streams, or prints samples as they
//! arrive (readable or JSON lines), or each stream's rate, age and gaps.
//! It only subscribes: state streams drop a slow reader's oldest samples,
//! so tailing never slows a publisher.

use std::io::Write;
use std::time::{Duration, Instant};

use anyhow::Context;
use ipc_types::{list_streams, monotonic_now_ns, node_with_prefix, Stream};
use recorder::{parse_stream_name, AnySample, AnySubscriber, StreamStats};
use runtime::DeadlineTimer;

/// How often the subscribers are drained, Hz.
const POLL_HZ: f64 = 500.0;

/// What `tail` prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TailMode {
    /// One readable line per sample.
    Readable,
    /// One JSON object per line per sample.
    Json,
    /// Rate, age and gaps per stream, once a second.
    Stats,
}

/// The tail's options.
#[derive(Debug, Clone)]
pub struct TailOptions {
    /// Streams, `<vehicle>/<stream>` or `<stream>`; empty lists them.
    pub streams: Vec<String>,
    /// Vehicle of streams given without one.
    pub vehicle: String,
    /// What to print.
    pub mode: TailMode,
    /// Stop after this many samples.
    pub count: Option<u64>,
}

/// Resolves `name` to a vehicle and stream.
fn resolve(name: &str, vehicle: &str) -> anyhow::Result<(String, Stream)> {
    let full = if name.contains('/') { name.to_owned() } else { format!("{vehicle}/{name}") };
    let (vehicle, stream) = parse_stream_name(&full).with_context(|| {
        let known: Vec<&str> = Stream::all().iter().map(|s| s.suffix()).collect();
        format!("{name:?} is no stream; streams are <vehicle>/{{{}}}", known.join(","))
    })?;
    Ok((vehicle.to_owned(), stream))
}

/// One readable line: stream, time (s), sequence, then the fields.
fn readable(name: &str, sample: &AnySample) -> String {
    let header = sample.header();
    let mut json = sample.to_json();
    if let Some(fields) = json.as_object_mut() {
        fields.remove("header");
    }
    format!("{name:<28} t={:.6} seq={:<8} {json}", header.timestamp_ns as f64 * 1e-9, header.sequence)
}

/// Runs the tail until Ctrl-C or `--count`.
pub fn run(options: &TailOptions) -> anyhow::Result<()> {
    let node = node_with_prefix("tail", None)?;
    if options.streams.is_empty() {
        for name in list_streams(&node)? {
            println!("{name}");
        }
        return Ok(());
    }
    let subscribers = options
        .streams
        .iter()
        .map(|name| {
            let (vehicle, stream) = resolve(name, &options.vehicle)?;
            Ok((format!("{vehicle}/{}", stream.suffix()), AnySubscriber::open(&node, &vehicle, stream)?))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    runtime::shutdown::install();
    let mut stats = vec![StreamStats::default(); subscribers.len()];
    let mut printed = 0u64;
    let mut last_report = Instant::now();
    let mut timer = DeadlineTimer::at_rate_hz(POLL_HZ);
    let stdout = std::io::stdout();
    while !runtime::shutdown::requested() {
        timer.wait();
        let mut out = stdout.lock();
        for ((name, subscriber), stats) in subscribers.iter().zip(&mut stats) {
            let mut write_error = None;
            subscriber.drain(|sample| {
                stats.observe(&sample.header());
                if options.mode == TailMode::Stats || options.count.is_some_and(|n| printed >= n) {
                    return;
                }
                let line = match options.mode {
                    TailMode::Json => {
                        let mut json = sample.to_json();
                        json["stream"] = serde_json::json!(name);
                        json.to_string()
                    }
                    _ => readable(name, &sample),
                };
                write_error = write_error.take().or(writeln!(out, "{line}").err());
                printed += 1;
            })?;
            if let Some(e) = write_error {
                // A closed pipe (e.g. `| head`) ends the tail quietly.
                return if e.kind() == std::io::ErrorKind::BrokenPipe { Ok(()) } else { Err(e.into()) };
            }
        }
        out.flush().ok();
        if options.count.is_some_and(|n| printed >= n) {
            return Ok(());
        }
        if options.mode == TailMode::Stats && last_report.elapsed() >= Duration::from_secs(1) {
            last_report = Instant::now();
            let now = monotonic_now_ns();
            for ((name, _), s) in subscribers.iter().zip(&stats) {
                writeln!(
                    out,
                    "{name:<28} rate {:>8.2} Hz  age {:>8.1} ms  largest gap {:>7.1} ms  missed {}  count {}",
                    s.rate_hz(),
                    if s.count == 0 { f64::NAN } else { s.age_s(now) * 1e3 },
                    s.largest_gap_s() * 1e3,
                    s.sequence_gaps,
                    s.count
                )?;
            }
            printed += 1;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_names_resolve_with_and_without_a_vehicle() {
        assert_eq!(resolve("setpoint", "cf2").unwrap(), ("cf2".to_owned(), Stream::Setpoint));
        assert_eq!(resolve("cf1/pose", "cf2").unwrap(), ("cf1".to_owned(), Stream::Pose));
        assert!(format!("{:#}", resolve("cf1/speed", "cf1").unwrap_err()).contains("position-command"));
    }
}
