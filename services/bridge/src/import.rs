//! Remote streams onto the local bus. Zenoh hands each received sample to a
//! callback on one of its own threads, which only queues the bytes; the
//! import thread decodes them ([`AnySample::from_bytes`]: the payload's size,
//! finite floats), keeps the fresh ones ([`crate::freshness`]: the sender's
//! time and order), stamps them with their true age on this host's clock and
//! publishes them on `<vehicle>/<stream>`. A thread of its own because
//! iceoryx2 ports stay on the thread that opened them. A bad or stale sample
//! costs a rate-limited warning, never the process. What queued up while the
//! thread was behind goes out as the newest sample of each state stream
//! only. Events and heartbeats (one stream of many processes' beats) all go
//! out, in order.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::Context;
use ipc_types::{monotonic_now_ns, node_with_prefix};
use recorder::{AnyPublisher, AnySample};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

use crate::drops::Drops;
use crate::freshness::Freshness;
use crate::{wire, Route};

/// Samples queued between Zenoh's callbacks and the import thread; beyond
/// that, new ones are dropped and counted.
const QUEUE: usize = 1024;

/// The import thread looks at the shutdown flag at least this often.
const POLL: Duration = Duration::from_millis(100);

/// The running import: the Zenoh subscribers and the thread that publishes
/// what they receive.
#[derive(Debug)]
pub struct Imports {
    subscribers: Vec<Subscriber<()>>,
    thread: JoinHandle<anyhow::Result<()>>,
}

/// One sample as Zenoh delivered it: the index of its route, its payload
/// and its sender's time (ns since the Unix epoch, if stamped).
struct Received {
    index: usize,
    bytes: Vec<u8>,
    sender_wall_ns: Option<u64>,
}

impl Imports {
    /// Opens a bus publisher for each of `routes` (on the import thread),
    /// then subscribes to each route's key expression on `session`; samples
    /// older than `max_age_ns` (ns) on arrival are dropped.
    pub fn start(session: &Session, routes: &[Route], max_age_ns: u64) -> anyhow::Result<Self> {
        let (queue, received) = mpsc::sync_channel::<Received>(QUEUE);
        let overflows: Arc<[AtomicU64]> = routes.iter().map(|_| AtomicU64::new(0)).collect();
        let (opened, publishers_open) = mpsc::channel();
        let importer_routes = routes.to_vec();
        let importer_overflows = Arc::clone(&overflows);
        let thread = std::thread::Builder::new()
            .name("bridge-import".to_owned())
            .spawn(move || -> anyhow::Result<()> {
                let node = node_with_prefix("bridge-import", None)?;
                let publishers = importer_routes
                    .iter()
                    .map(|r| AnyPublisher::open(&node, &r.vehicle, r.stream))
                    .collect::<Result<Vec<_>, _>>()?;
                // The receiver waits for this; a failure before ends the thread with the error.
                let _ = opened.send(());
                let (drops, freshness) =
                    (Drops::new(importer_routes.len()), Freshness::new(importer_routes.len(), max_age_ns));
                Importer { routes: importer_routes, publishers, drops, freshness, overflows: importer_overflows }
                    .run(&received);
                Ok(())
            })
            .context("start the import thread")?;
        if publishers_open.recv().is_err() {
            joined(thread)?;
            anyhow::bail!("the import thread ended before it opened its publishers");
        }
        let mut subscribers = Vec::with_capacity(routes.len());
        for (index, route) in routes.iter().enumerate() {
            let (queue, overflows) = (queue.clone(), Arc::clone(&overflows));
            let subscriber = session
                .declare_subscriber(wire::key_expr(route))
                .callback(move |sample: Sample| {
                    let bytes = sample.payload().to_bytes().into_owned();
                    let sender_wall_ns = sample.timestamp().and_then(|t| wall_ns(t.get_time().to_system_time()));
                    if queue.try_send(Received { index, bytes, sender_wall_ns }).is_err() {
                        overflows[index].fetch_add(1, Ordering::Relaxed);
                    }
                })
                .wait()
                .map_err(|e| anyhow::anyhow!("declare the Zenoh subscriber of {route}: {e}"))?;
            subscribers.push(subscriber);
        }
        Ok(Self { subscribers, thread })
    }

    /// Ends the import: no more samples from Zenoh, the thread joined (it
    /// ends at the shutdown flag, which the caller has set, or once the
    /// subscribers are gone).
    pub fn stop(self) -> anyhow::Result<()> {
        drop(self.subscribers);
        joined(self.thread)
    }
}

/// Whether every sample of `stream` must go out, not only the newest:
/// events (each a command) and heartbeats (many processes share the stream).
fn every_sample_counts(stream: ipc_types::Stream) -> bool {
    matches!(stream, ipc_types::Stream::Events | ipc_types::Stream::Heartbeat)
}

/// `time` as ns since the Unix epoch (`None` before it).
fn wall_ns(time: SystemTime) -> Option<u64> {
    time.duration_since(UNIX_EPOCH).ok().map(|d| d.as_nanos() as u64)
}

/// The thread's result, a panic as an error.
fn joined(thread: JoinHandle<anyhow::Result<()>>) -> anyhow::Result<()> {
    thread.join().map_err(|_| anyhow::anyhow!("the import thread panicked"))?
}

/// The import thread's state: a publisher per route and the drop counts.
struct Importer {
    routes: Vec<Route>,
    publishers: Vec<AnyPublisher>,
    drops: Drops,
    freshness: Freshness,
    /// Samples the callbacks could not queue, per route, not yet warned about.
    overflows: Arc<[AtomicU64]>,
}

impl Importer {
    /// Publishes the queued samples as they come (of a state stream only
    /// the newest queued), until shutdown or until the subscribers are gone.
    fn run(mut self, received: &mpsc::Receiver<Received>) {
        while !runtime::shutdown::requested() {
            match received.recv_timeout(POLL) {
                Ok(first) => {
                    let queued: Vec<Received> = std::iter::once(first).chain(received.try_iter()).collect();
                    let mut newest = vec![usize::MAX; self.routes.len()];
                    for (position, sample) in queued.iter().enumerate() {
                        newest[sample.index] = position;
                    }
                    for (position, sample) in queued.iter().enumerate() {
                        if every_sample_counts(self.routes[sample.index].stream) || newest[sample.index] == position {
                            self.publish(sample);
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            for (index, overflow) in self.overflows.iter().enumerate() {
                let count = overflow.swap(0, Ordering::Relaxed);
                if count > 0 {
                    let reason = "the import queue was full";
                    self.drops.dropped(index, &self.routes[index], count, monotonic_now_ns(), &reason);
                }
            }
        }
    }

    /// Decodes `received` as a sample of its route, and publishes it if
    /// fresh, stamped with its age on this host's clock (the sender's
    /// CLOCK_MONOTONIC means nothing here); a sample that cannot be is dropped.
    fn publish(&mut self, received: &Received) {
        let Received { index, bytes, sender_wall_ns } = received;
        let route = &self.routes[*index];
        let now_ns = monotonic_now_ns();
        let now_wall_ns = wall_ns(SystemTime::now()).unwrap_or(0);
        let published = AnySample::from_bytes(route.stream, bytes).map_err(anyhow::Error::from).and_then(|sample| {
            let age_ns = self.freshness.judge(*index, &sample, *sender_wall_ns, now_wall_ns)?;
            Ok(self.publishers[*index].publish(sample.restamped(now_ns.saturating_sub(age_ns)))?)
        });
        if let Err(e) = published {
            self.drops.dropped(*index, route, 1, now_ns, &e);
        }
    }
}
