//! Local streams out to Zenoh: per exported route a bus subscriber and a
//! Zenoh publisher; [`Exports::pass_on`] puts every new sample on Zenoh as
//! soon as it is read. The process wakes it on the streams' listeners
//! ([`listeners`], `runtime::wake_loop`), as the controller wakes on poses.

use ipc_types::{monotonic_now_ns, BusError, BusListener, BusNode};
use recorder::{AnySample, AnySubscriber};
use zenoh::pubsub::Publisher;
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
        Ok(Self { routes: routes.to_vec(), subscribers, publishers, drops: Drops::new(routes.len()) })
    }

    /// Puts every sample that arrived on the exported streams since the last
    /// call on Zenoh, oldest first. A sample Zenoh refuses is dropped with a
    /// rate-limited warning; a bus error ends the bridge.
    pub fn pass_on(&mut self) -> Result<(), BusError> {
        for (index, (subscriber, publisher)) in self.subscribers.iter().zip(&self.publishers).enumerate() {
            let (route, drops) = (&self.routes[index], &mut self.drops);
            subscriber.drain(|sample: AnySample| {
                if let Err(e) = publisher.put(sample.to_bytes()).wait() {
                    drops.dropped(index, route, 1, monotonic_now_ns(), &e);
                }
            })?;
        }
        Ok(())
    }
}
