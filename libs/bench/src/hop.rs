//! One hop of a `Pose` between two processes: iceoryx2 (zero-copy sample,
//! then the stream's event) against UDP loopback carrying as many bytes.
//! The receiving peer is a second process (`flightstack bench --peer ...`),
//! which reads each sample's send time and sequence number from its first 16
//! bytes (the header: a timestamp on the bus clock, CLOCK_MONOTONIC, shared
//! by both processes) and reports one latency per sample it received (a
//! state stream keeps only the newest few samples: a peer descheduled for
//! milliseconds loses some, which are counted). Each transport is measured two ways:
//! the peer blocked until woken (how the controller waits for a pose), and
//! the peer polling in a loop (the transport alone, no scheduler wake-up).

use std::io::{BufRead, BufReader, Write};
use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use anyhow::{bail, Context};
use ipc_types::{
    monotonic_now_ns, node_with_prefix, open_listener, open_publisher, open_subscriber, Pose, SampleHeader,
};

/// The vehicle name of the benchmark's stream.
const VEHICLE: &str = "bench";
/// Samples sent before the measured ones: connection set-up and cold caches.
const WARM_UP: usize = 200;
/// Pause between samples: each hop is measured on its own, not a queue.
const PAUSE: Duration = Duration::from_micros(500);
/// The peer gives up after this long without a sample.
const SILENCE: Duration = Duration::from_secs(2);
/// The sender gives up on a peer that says nothing for this long.
const PEER_TIMEOUT: Duration = Duration::from_secs(10);

/// What carries the hop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// An iceoryx2 publish-subscribe sample plus its event.
    Iceoryx2,
    /// A UDP datagram on loopback.
    Udp,
}

/// How the receiving peer waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waiting {
    /// Blocked in the kernel until the sample (its event, its datagram) arrives.
    Woken,
    /// Spinning on a non-blocking receive.
    Polling,
}

impl Transport {
    /// The peer's command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Udp => "udp",
        }
    }

    /// Parses [`Transport::name`].
    pub fn parse(name: &str) -> Option<Self> {
        [Transport::Iceoryx2, Transport::Udp].into_iter().find(|t| t.name() == name)
    }
}

impl Waiting {
    /// The peer's command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Waiting::Woken => "woken",
            Waiting::Polling => "polling",
        }
    }

    /// Parses [`Waiting::name`].
    pub fn parse(name: &str) -> Option<Self> {
        [Waiting::Woken, Waiting::Polling].into_iter().find(|w| w.name() == name)
    }
}

/// What a hop measurement saw.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Hops {
    /// One latency per measured sample received, ns.
    pub latencies_ns: Vec<u64>,
    /// Measured samples sent but not received.
    pub lost: usize,
}

/// Measures `count` hops over `transport` to a peer started by `peer`
/// (given the peer's arguments: transport, waiting, count).
pub fn measure(
    transport: Transport,
    waiting: Waiting,
    count: usize,
    peer: impl Fn(&[String]) -> Command,
) -> anyhow::Result<Hops> {
    let total = count + WARM_UP;
    let args = [transport.name().to_owned(), waiting.name().to_owned(), total.to_string()];
    let mut child = peer(&args).stdin(Stdio::null()).stdout(Stdio::piped()).spawn().context("start the hop peer")?;
    let result = drive(&mut child, transport, total);
    if result.is_err() {
        let _ = child.kill();
    }
    let _ = child.wait();
    if transport == Transport::Iceoryx2 {
        // What a killed peer left on the benchmark's bus.
        ipc_types::cleanup_dead_nodes(&node_with_prefix("bench-cleanup", None)?);
    }
    let received = result?;
    let latencies_ns: Vec<u64> =
        received.iter().filter(|(sequence, _)| *sequence >= WARM_UP as u64).map(|&(_, latency)| latency).collect();
    anyhow::ensure!(!latencies_ns.is_empty(), "the peer received none of {count} hops");
    Ok(Hops { lost: count.saturating_sub(latencies_ns.len()), latencies_ns })
}

/// The lines the peer prints, read on a thread of their own so that a
/// silent peer costs a timeout, not a hang.
fn peer_lines(child: &mut Child) -> anyhow::Result<mpsc::Receiver<std::io::Result<String>>> {
    let stdout = child.stdout.take().context("the peer's stdout")?;
    let (lines, received) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            if lines.send(line).is_err() {
                return;
            }
        }
    });
    Ok(received)
}

/// Sends `total` samples to the running peer and reads its (sequence, latency ns) pairs.
fn drive(child: &mut Child, transport: Transport, total: usize) -> anyhow::Result<Vec<(u64, u64)>> {
    let lines = peer_lines(child)?;
    let next_line = |what: &str| -> anyhow::Result<String> {
        Ok(lines
            .recv_timeout(PEER_TIMEOUT)
            .with_context(|| format!("no {what} from the peer within {PEER_TIMEOUT:?}"))??)
    };
    let ready = next_line("ready line")?;
    match transport {
        Transport::Iceoryx2 => {
            let node = node_with_prefix("bench-sender", None)?;
            let publisher = open_publisher::<Pose>(&node, VEHICLE)?;
            for sequence in 0..total as u64 {
                publisher.publish(pose_now(sequence))?;
                std::thread::sleep(PAUSE);
            }
        }
        Transport::Udp => {
            let port: u16 = ready.strip_prefix("ready ").context("the peer's port")?.parse()?;
            let socket = UdpSocket::bind("127.0.0.1:0")?;
            socket.connect(("127.0.0.1", port))?;
            let mut datagram = [0u8; std::mem::size_of::<Pose>()];
            for sequence in 0..total as u64 {
                datagram[..8].copy_from_slice(&monotonic_now_ns().to_le_bytes());
                datagram[8..16].copy_from_slice(&sequence.to_le_bytes());
                socket.send(&datagram)?;
                std::thread::sleep(PAUSE);
            }
        }
    }
    let report = next_line("report")?;
    report
        .split_whitespace()
        .map(|pair| {
            let (sequence, latency) = pair.split_once(':').context("a sequence:latency pair from the peer")?;
            Ok((sequence.parse()?, latency.parse()?))
        })
        .collect()
}

fn pose_now(sequence: u64) -> Pose {
    Pose::new(SampleHeader::now(sequence), [0.0; 3], [1.0, 0.0, 0.0, 0.0], 1, true, 0.0)
}

/// The peer: receives samples over `transport`, waiting as `waiting`, until
/// the last of `total` or 2 s without one; prints `ready` (for UDP `ready
/// <port>`), then one line of `sequence:latency_ns` for each sample received.
pub fn serve_peer(transport: Transport, waiting: Waiting, total: usize) -> anyhow::Result<()> {
    let last = total as u64 - 1;
    let mut received: Vec<(u64, u64)> = Vec::with_capacity(total);
    let done = |received: &[(u64, u64)]| received.last().is_some_and(|&(sequence, _)| sequence >= last);
    let mut out = std::io::stdout();
    match transport {
        Transport::Iceoryx2 => {
            let node = node_with_prefix("bench-peer", None)?;
            let subscriber = open_subscriber::<Pose>(&node, VEHICLE)?;
            let listener = open_listener::<Pose>(&node, VEHICLE)?;
            writeln!(out, "ready")?;
            out.flush()?;
            let mut last_progress = std::time::Instant::now();
            while !done(&received) && last_progress.elapsed() < SILENCE {
                if waiting == Waiting::Woken {
                    listener.timed_wait(|_| {}, SILENCE).context("wait for the sample's event")?;
                }
                let count = subscriber.drain(|pose| {
                    let latency = monotonic_now_ns().saturating_sub(pose.header.timestamp_ns);
                    received.push((pose.header.sequence, latency));
                })?;
                if count > 0 {
                    last_progress = std::time::Instant::now();
                }
            }
        }
        Transport::Udp => {
            let socket = UdpSocket::bind("127.0.0.1:0")?;
            socket.set_nonblocking(waiting == Waiting::Polling)?;
            socket.set_read_timeout(Some(SILENCE))?;
            writeln!(out, "ready {}", socket.local_addr()?.port())?;
            out.flush()?;
            let mut datagram = [0u8; 1500];
            let mut last_progress = std::time::Instant::now();
            while !done(&received) && last_progress.elapsed() < SILENCE {
                match socket.recv(&mut datagram) {
                    Ok(len) if len >= 16 => {
                        let field = |at: usize| u64::from_le_bytes(datagram[at..at + 8].try_into().expect("8 bytes"));
                        received.push((field(8), monotonic_now_ns().saturating_sub(field(0))));
                        last_progress = std::time::Instant::now();
                    }
                    Ok(len) => bail!("a {len}-byte datagram"),
                    Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
                    Err(e) => return Err(e).context("receive a datagram"),
                }
            }
        }
    }
    let line: Vec<String> = received.iter().map(|(sequence, latency)| format!("{sequence}:{latency}")).collect();
    writeln!(out, "{}", line.join(" "))?;
    Ok(())
}
