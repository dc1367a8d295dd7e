//! What the bridge adds to a sample's way, on loopback: a `Pose` published
//! on bus A reaches bus B through bridge A (`--export cf1/pose`), Zenoh over
//! TCP on 127.0.0.1 and bridge B (`--import cf1/pose`), against the direct
//! iceoryx2 hop on bus A, both measured in the same run. Each bus's receiver
//! is a thread of this process blocked on the stream's listener (as the
//! controller waits for poses), so both hops include the same kind of
//! wake-up; the latency is its receive time minus the publish time on
//! CLOCK_MONOTONIC, matched by sequence number (bridge B restamps the
//! header, the sequence stays). Prints the median and p99 of both and their ratio.
//!
//! `cargo bench -p bridge --profile release --bench bridge_hop [-- POSES]`

use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::Context;
use ipc_types::{monotonic_now_ns, node_with_prefix, open_listener, open_publisher, open_subscriber, Pose};
use ipc_types::{SampleHeader, PREFIX_ENV};

/// The vehicle whose pose crosses.
const VEHICLE: &str = "cf1";
/// Poses measured unless the command line says otherwise.
const POSES: usize = 2000;
/// Poses sent before the measured ones: connections, caches.
const WARM_UP: usize = 200;
/// Pause between poses (a 500 Hz stream, faster than mocap's 120 Hz):
/// each hop is measured on its own, not behind a queue.
const PAUSE: Duration = Duration::from_millis(2);
/// How long the two bridges may take to find each other.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(15);

fn main() -> anyhow::Result<()> {
    let poses = match std::env::args().skip(1).find(|a| !a.starts_with('-')) {
        Some(n) => n.parse().context("the number of poses")?,
        None => POSES,
    };
    // Fixed buses, as `flightstack bench`'s hop: a run leaves nothing but
    // iceoryx2's management file of each, which the next run reuses.
    let (bus_a, bus_b) = ("fsbench_bridge_a_", "fsbench_bridge_b_");
    let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let route = format!("{VEHICLE}/pose");
    let exporter = Bridge::start(bus_a, &["--listen", &endpoint, "--export", &route])?;
    let importer = Bridge::start(bus_b, &["--connect", &endpoint, "--import", &route])?;

    let stop = Arc::new(AtomicBool::new(false));
    let direct = Receiver::start(bus_a, &stop)?;
    let bridged = Receiver::start(bus_b, &stop)?;
    let node = node_with_prefix("bench-sender", Some(bus_a))?;
    let publisher = open_publisher::<Pose>(&node, VEHICLE)?;
    let mut sent_ns = Vec::with_capacity(WARM_UP + poses);
    let send = |sent_ns: &mut Vec<u64>| -> anyhow::Result<()> {
        let now = monotonic_now_ns();
        let header = SampleHeader::new(now, sent_ns.len() as u64);
        publisher.publish(Pose::new(header, [0.1, 0.2, 0.3], [1.0, 0.0, 0.0, 0.0], 1, true, 0.004))?;
        sent_ns.push(now);
        std::thread::sleep(PAUSE);
        Ok(())
    };
    // Until the first pose makes it through both bridges, then the warm-up and the measured poses.
    let started = Instant::now();
    while bridged.count.load(Ordering::Relaxed) == 0 {
        anyhow::ensure!(started.elapsed() < CONNECT_TIMEOUT, "no pose through the bridges in {CONNECT_TIMEOUT:?}");
        send(&mut sent_ns)?;
    }
    let first_measured = sent_ns.len() + WARM_UP;
    while sent_ns.len() < first_measured + poses {
        send(&mut sent_ns)?;
    }
    std::thread::sleep(Duration::from_millis(200));
    stop.store(true, Ordering::Relaxed);
    let latencies = |receiver: Receiver| -> anyhow::Result<Hops> {
        let received = receiver.thread.join().map_err(|_| anyhow::anyhow!("a receiver panicked"))??;
        Ok(Hops::of(&received, &sent_ns[first_measured..], first_measured as u64))
    };
    let (direct, bridged) = (latencies(direct)?, latencies(bridged)?);
    exporter.stop()?;
    importer.stop()?;

    println!("bridge hop: {poses} poses at {:.0} Hz on loopback, one run", 1.0 / PAUSE.as_secs_f64());
    println!("  direct, iceoryx2 on bus A:                     {direct}");
    println!("  through both bridges and Zenoh TCP, on bus B:  {bridged}");
    println!(
        "  ratio: median {:.1}x, p99 {:.1}x",
        bridged.median_ms / direct.median_ms,
        bridged.p99_ms / direct.p99_ms
    );
    Ok(())
}

/// One `bridge` process on its own bus.
struct Bridge(Child);

impl Bridge {
    /// Starts the `bridge` built beside this bench on bus `prefix`, with
    /// `args` (no multicast scouting: only the given endpoints).
    fn start(prefix: &str, args: &[&str]) -> anyhow::Result<Self> {
        let child = Command::new(env!("CARGO_BIN_EXE_bridge"))
            .args(args)
            .env(PREFIX_ENV, prefix)
            .env("RUST_LOG", "warn,iceoryx2_bb_loggers=error")
            .stdin(Stdio::null())
            .spawn()
            .context("start the bridge")?;
        Ok(Self(child))
    }

    /// SIGTERM, then its exit status, which must be success.
    fn stop(mut self) -> anyhow::Result<()> {
        // SAFETY: kill(2) on our own child, not yet reaped.
        unsafe { libc::kill(self.0.id() as libc::pid_t, libc::SIGTERM) };
        let status = self.0.wait()?;
        anyhow::ensure!(status.success(), "the bridge ended with {status}");
        Ok(())
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// A thread receiving `cf1/pose` on one bus, woken by its listener, until
/// told to stop: (sequence, receive time ns) of each pose.
struct Receiver {
    /// Poses received so far.
    count: Arc<AtomicUsize>,
    thread: JoinHandle<anyhow::Result<Vec<(u64, u64)>>>,
}

impl Receiver {
    fn start(prefix: &str, stop: &Arc<AtomicBool>) -> anyhow::Result<Self> {
        let (prefix, stop, count) = (prefix.to_owned(), Arc::clone(stop), Arc::new(AtomicUsize::new(0)));
        let counted = Arc::clone(&count);
        let (ready, opened) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || -> anyhow::Result<Vec<(u64, u64)>> {
            let node = node_with_prefix("bench-receiver", Some(&prefix))?;
            // What a killed run left on this bus.
            ipc_types::cleanup_dead_nodes(&node);
            let subscriber = open_subscriber::<Pose>(&node, VEHICLE)?;
            let listener = open_listener::<Pose>(&node, VEHICLE)?;
            let _ = ready.send(());
            let mut received = Vec::new();
            while !stop.load(Ordering::Relaxed) {
                listener.timed_wait(|_| {}, Duration::from_millis(100)).context("wait for a pose")?;
                subscriber.drain(|pose| received.push((pose.header.sequence, monotonic_now_ns())))?;
                counted.store(received.len(), Ordering::Relaxed);
            }
            Ok(received)
        });
        // The subscriber exists before the first pose is sent.
        opened.recv().context("the receiver thread ended before it subscribed")?;
        Ok(Self { count, thread })
    }
}

/// The latencies of one hop, ms.
struct Hops {
    median_ms: f64,
    p99_ms: f64,
    lost: usize,
}

impl Hops {
    /// From the received (sequence, time ns) and the send times of the
    /// measured poses, the first of which had sequence `first`.
    fn of(received: &[(u64, u64)], sent_ns: &[u64], first: u64) -> Self {
        let mut latencies: Vec<u64> = received
            .iter()
            .filter_map(|&(sequence, at)| {
                let sent = sent_ns.get(usize::try_from(sequence.checked_sub(first)?).ok()?)?;
                Some(at.saturating_sub(*sent))
            })
            .collect();
        latencies.sort_unstable();
        let ms = |q: f64| match latencies.len() {
            0 => f64::NAN,
            n => latencies[((q * n as f64).ceil() as usize).clamp(1, n) - 1] as f64 * 1e-6,
        };
        Self { median_ms: ms(0.5), p99_ms: ms(0.99), lost: sent_ns.len().saturating_sub(latencies.len()) }
    }
}

impl std::fmt::Display for Hops {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "median {:.3} ms, p99 {:.3} ms ({} lost)", self.median_ms, self.p99_ms, self.lost)
    }
}
