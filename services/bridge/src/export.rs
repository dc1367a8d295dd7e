//! Local streams out to Zenoh: per exported route a bus subscriber and a
//! Zenoh publisher; [`Exports::pass_on`] puts every new sample on Zenoh as
//! soon as it is read, with the sample's own time on this machine's wall
//! clock as its Zenoh timestamp (what an importer judges its age by). The process wakes it on the streams' listeners
//! ([`listeners`], `runtime::wake_loop`), as the controller wakes on poses.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use ipc_types::{monotonic_now_ns, BusError, BusListener, BusNode};
use recorder::{AnySample, AnySubscriber};
use zenoh::pubsub::Publisher;
use zenoh::time::{Timestamp, TimestampId, NTP64};
use zenoh::{Session, Wait};

use crate::drops::Drops;
use crate::{wire, Route};

/// The exported routes' subscribers and Zenoh publishers.
#[derive(Debug)]
pub struct Exports {
    routes: Vec<Route>,
    subscribers: Vec<AnySubscriber>,
    publishers: Vec<Publisher<'static>>,
    drops: Drops,
    /// The session's id, the timestamps' origin.
    id: TimestampId,
}

/// One listener per route, notified after every sample on it: what the
/// process waits on.
pub fn listeners(node: &BusNode, routes: &[Route]) -> Result<Vec<BusListener>, BusError> {
    routes.iter().map(|r| AnySubscriber::open_listener(node, &r.vehicle, r.stream)).collect()
}

impl Exports {
    /// Subscribes to each of `routes` on the local bus and declares its
    /// Zenoh publisher on `session` ([`wire::key_expr`]; express, so no
    /// sample waits to be batched with the next).
    pub fn open(node: &BusNode, session: &Session, routes: &[Route]) -> anyhow::Result<Self> {
        let mut subscribers = Vec::with_capacity(routes.len());
        let mut publishers = Vec::with_capacity(routes.len());
        for route in routes {
            subscribers.push(AnySubscriber::open(node, &route.vehicle, route.stream)?);
            let publisher = session
                .declare_publisher(wire::key_expr(route))
                .encoding(wire::encoding(route.stream))
                .congestion_control(wire::congestion_control(route.stream))
                .express(true)
                .wait()
                .map_err(|e| anyhow::anyhow!("declare the Zenoh publisher of {route}: {e}"))?;
            publishers.push(publisher);
        }
        let id = session.zid().into();
        Ok(Self { routes: routes.to_vec(), subscribers, publishers, drops: Drops::new(routes.len()), id })
    }

    /// Puts every sample that arrived on the exported streams since the last
    /// call on Zenoh, oldest first. A sample Zenoh refuses is dropped with a
    /// rate-limited warning; a bus error ends the bridge.
    pub fn pass_on(&mut self) -> Result<(), BusError> {
        for (index, (subscriber, publisher)) in self.subscribers.iter().zip(&self.publishers).enumerate() {
            let (route, drops, id) = (&self.routes[index], &mut self.drops, self.id);
            subscriber.drain(|sample: AnySample| {
                let sent = timestamp(sample.header().timestamp_ns, monotonic_now_ns(), SystemTime::now(), id);
                if let Err(e) = publisher.put(sample.to_bytes()).timestamp(sent).wait() {
                    drops.dropped(index, route, 1, monotonic_now_ns(), &e);
                }
            })?;
        }
        Ok(())
    }
}

/// The Zenoh timestamp of a sample stamped `sample_ns` on this machine's
/// CLOCK_MONOTONIC, read at `now_ns` (same clock) and `now_wall`: the
/// sample's own time on the wall clock.
fn timestamp(sample_ns: u64, now_ns: u64, now_wall: SystemTime, id: TimestampId) -> Timestamp {
    let since_epoch = now_wall.duration_since(UNIX_EPOCH).unwrap_or_default();
    let sample_wall = since_epoch.saturating_sub(Duration::from_nanos(now_ns.saturating_sub(sample_ns)));
    Timestamp::new(NTP64::from(sample_wall), id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_from_40_ms_ago_is_stamped_40_ms_before_the_wall_clock_now() {
        let now_wall = UNIX_EPOCH + Duration::from_secs(1_800_000_000);
        let id = TimestampId::try_from([1u8; 16]).unwrap();
        let stamped = timestamp(5_000_000_000, 5_040_000_000, now_wall, id);
        let age = now_wall.duration_since(stamped.get_time().to_system_time()).unwrap();
        assert!(age.abs_diff(Duration::from_millis(40)) < Duration::from_micros(1), "{age:?}");
    }
}
