//! Typed publishers and subscribers and untyped listeners: each opens a
//! stream's publish-subscribe service together with its paired event service
//! of the same name, with the quality of service from [`crate::qos`]. A
//! publisher notifies the stream's listeners after every sample; a process
//! that waits for samples opens a listener beside its subscriber, one that
//! polls opens none (and costs the publisher no notification).

use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::{BackpressureAction, BackpressureInfo};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::error::IpcSource;
use crate::qos::EVENT_DELIVERY_TIMEOUT;
use crate::{BusError, Payload};

/// An iceoryx2 node on the flightstack bus, as [`node_with_prefix`] creates it;
/// services outside `ipc-types` name it by this alias, not by iceoryx2's types.
pub type BusNode = Node<ipc::Service>;

/// The iceoryx2 listener of a stream's event service, as [`open_listener`]
/// returns it: what a `WaitSet` attaches.
pub type BusListener = Listener<ipc::Service>;

/// Environment variable read by [`node_with_prefix`] when no prefix is given.
pub const PREFIX_ENV: &str = "FLIGHTSTACK_IOX_PREFIX";

/// Creates an iceoryx2 IPC node named `name` whose shared-memory and file
/// names all start with a prefix, so separate buses (parallel tests, two
/// simulations) never see each other.
///
/// The prefix is `prefix` if given, else `$FLIGHTSTACK_IOX_PREFIX` if set and
/// non-empty, else iceoryx2's configured one (`iox2_` by default). All other
/// settings come from iceoryx2's global config.
pub fn node_with_prefix(name: &str, prefix: Option<&str>) -> Result<Node<ipc::Service>, BusError> {
    let prefix = match prefix {
        Some(p) => Some(p.to_owned()),
        None => std::env::var(PREFIX_ENV).ok().filter(|p| !p.is_empty()),
    };
    let mut config = Config::global_config().clone();
    if let Some(prefix) = prefix {
        config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|_| BusError::InvalidPrefix { prefix })?;
    }
    let node_error = |source: IpcSource| BusError::Node { name: name.to_owned(), source };
    let node_name = NodeName::new(name).map_err(|e| node_error(e.into()))?;
    NodeBuilder::new().name(&node_name).config(&config).create::<ipc::Service>().map_err(|e| node_error(e.into()))
}

/// What [`cleanup_dead_nodes`] did: nodes of processes that died without
/// cleaning up (SIGKILL, a crash) on this bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DeadNodeCleanup {
    /// Dead nodes whose resources were removed.
    pub cleaned: u64,
    /// Dead nodes that could not be removed (no permission, or another process is removing them).
    pub failed: u64,
}

/// Removes the shared memory, ports and service registrations of every dead
/// node on `node`'s bus (its prefix): what a process killed with SIGKILL
/// left behind, so a relaunch on the same prefix finds free publisher and
/// subscriber slots and no queue that nobody drains. iceoryx2 also does this
/// when a node is created (its default config); call it again after a
/// process of a running stack died.
pub fn cleanup_dead_nodes(node: &Node<ipc::Service>) -> DeadNodeCleanup {
    let state = node.try_cleanup_dead_nodes();
    DeadNodeCleanup { cleaned: state.cleanups, failed: state.failed_cleanups }
}

/// Publishes `T` on its stream and wakes the stream's listeners after each sample.
#[derive(Debug)]
pub struct StreamPublisher<T: Payload> {
    service: String,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
}

/// Receives `T` from its stream; to be woken when a sample arrives, wait on
/// the stream's [`open_listener`].
#[derive(Debug)]
pub struct StreamSubscriber<T: Payload> {
    service: String,
    subscriber: Subscriber<ipc::Service, T, ()>,
}

/// Opens (or creates) the publish-subscribe and event services of `T`'s
/// stream for `vehicle` and a publisher plus notifier on them.
///
/// State streams never block the publisher: a subscriber's full queue drops
/// its oldest sample. On the events stream a full queue makes `publish` wait
/// up to 20 ms for the subscriber to read, then fail with an error, so events
/// are not dropped silently (see [`open_subscriber`] for the one iceoryx2 gap).
pub fn open_publisher<T: Payload>(node: &Node<ipc::Service>, vehicle: &str) -> Result<StreamPublisher<T>, BusError> {
    let (service, pubsub, events) = open_services::<T>(node, vehicle)?;
    let builder = pubsub.publisher_builder();
    let builder = if T::STREAM.qos().overwrite_oldest {
        builder.backpressure_strategy(BackpressureStrategy::DiscardData)
    } else {
        builder.backpressure_strategy(BackpressureStrategy::RetryUntilDelivered).set_backpressure_handler(
            |info: &BackpressureInfo| {
                if info.elapsed_time < EVENT_DELIVERY_TIMEOUT {
                    BackpressureAction::Retry
                } else {
                    BackpressureAction::DiscardDataAndFail
                }
            },
        )
    };
    let publisher = builder.create().map_err(ipc_error(&service, "create publisher"))?;
    let notifier = events.notifier_builder().create().map_err(ipc_error(&service, "create notifier"))?;
    Ok(StreamPublisher { service, publisher, notifier })
}

/// Opens (or creates) the publish-subscribe and event services of `T`'s
/// stream for `vehicle` and a subscriber on them, and connects it to the
/// publishers that exist already.
///
/// A publisher that appears later is connected by this subscriber's next
/// [`StreamSubscriber::drain`] or [`StreamSubscriber::latest`]; events it
/// sends beyond the first 64 before then are lost without an error (an
/// iceoryx2 limit: an unconnected queue cannot push back). Drain promptly.
pub fn open_subscriber<T: Payload>(node: &Node<ipc::Service>, vehicle: &str) -> Result<StreamSubscriber<T>, BusError> {
    let (service, pubsub, _) = open_services::<T>(node, vehicle)?;
    let subscriber = pubsub
        .subscriber_builder()
        .buffer_size(T::STREAM.qos().buffer)
        .create()
        .map_err(ipc_error(&service, "create subscriber"))?;
    // Connect to the publishers that exist now: until a subscriber connects,
    // a publisher cannot tell that its queue is full, and on the events
    // stream it would then drop samples without an error.
    subscriber.has_samples().map_err(ipc_error(&service, "connect to publishers"))?;
    Ok(StreamSubscriber { service, subscriber })
}

/// Opens (or creates) the event service of `T`'s stream for `vehicle` and a
/// listener on it: notified after every sample published on the stream, for
/// a `WaitSet` to wake on (the samples are read with a [`StreamSubscriber`]).
/// Whoever waits on it clears its notifications (`try_wait`).
pub fn open_listener<T: Payload>(node: &Node<ipc::Service>, vehicle: &str) -> Result<BusListener, BusError> {
    let (service, _, events) = open_services::<T>(node, vehicle)?;
    events.listener_builder().create().map_err(ipc_error(&service, "create listener"))
}

impl<T: Payload> StreamPublisher<T> {
    /// Sends `sample` to every subscriber, then notifies every listener;
    /// returns how many subscribers got it.
    ///
    /// A sample with a non-finite float is refused ([`BusError::NonFinite`])
    /// and nothing is sent. On the events stream a subscriber whose queue
    /// stays full for 20 ms does not get the sample and this returns an error;
    /// the other subscribers still get it and are notified.
    pub fn publish(&self, sample: T) -> Result<usize, BusError> {
        if !sample.is_finite() {
            return Err(BusError::NonFinite { service: self.service.clone(), sample: format!("{sample:?}") });
        }
        let sent =
            self.publisher.loan_uninit().map_err(ipc_error(&self.service, "loan sample"))?.write_payload(sample).send();
        // Wake the listeners even if one subscriber could not be served: the
        // others did receive the sample.
        let notified = self.notifier.notify();
        let delivered = sent.map_err(ipc_error(&self.service, "send sample"))?;
        notified.map_err(ipc_error(&self.service, "notify listeners"))?;
        Ok(delivered)
    }

    /// The iceoryx2 service name, `<vehicle>/<stream>`.
    pub fn service_name(&self) -> &str {
        &self.service
    }
}

impl<T: Payload> StreamSubscriber<T> {
    /// Takes every queued sample and returns the newest, or `None` if none
    /// arrived since the last call.
    pub fn latest(&self) -> Result<Option<T>, BusError> {
        let mut newest = None;
        self.drain(|sample| newest = Some(sample))?;
        Ok(newest)
    }

    /// Hands every queued sample, oldest first, to `f` and returns how many
    /// there were.
    pub fn drain(&self, mut f: impl FnMut(T)) -> Result<usize, BusError> {
        let mut count = 0;
        while let Some(sample) = self.subscriber.receive().map_err(ipc_error(&self.service, "receive sample"))? {
            f(*sample.payload());
            count += 1;
        }
        Ok(count)
    }

    /// The iceoryx2 service name, `<vehicle>/<stream>`.
    pub fn service_name(&self) -> &str {
        &self.service
    }
}

/// The names of the publish-subscribe services on `node`'s bus (its
/// prefix), sorted: the live streams, `<vehicle>/<stream>`.
pub fn list_streams(node: &Node<ipc::Service>) -> Result<Vec<String>, BusError> {
    let mut names = Vec::new();
    ipc::Service::list(node.config(), |service| {
        let config = &service.static_details;
        if matches!(
            config.messaging_pattern(),
            iceoryx2::service::static_config::messaging_pattern::MessagingPattern::PublishSubscribe(_)
        ) {
            names.push(config.name().to_string());
        }
        CallbackProgression::Continue
    })
    .map_err(ipc_error("*", "list services"))?;
    names.sort();
    Ok(names)
}

/// The node names of the link processes, the ones that fly a vehicle (each
/// process names its node after itself).
pub const LINK_NODE_NAMES: [&str; 2] = ["radio", "sim-plant"];

/// Whether a link process is alive on `node`'s bus.
pub fn link_alive(node: &Node<ipc::Service>) -> Result<bool, BusError> {
    Ok(live_node_names(node)?.iter().any(|n| LINK_NODE_NAMES.contains(&n.as_str())))
}

/// The names of the nodes alive on `node`'s bus (its prefix), sorted, `node`
/// itself among them: which processes are running there (each names its
/// node after itself: `controller`, `sim-plant`, ...). Nodes of dead
/// processes are left out.
pub fn live_node_names(node: &Node<ipc::Service>) -> Result<Vec<String>, BusError> {
    let mut names = Vec::new();
    Node::<ipc::Service>::list(node.config(), |state| {
        if let NodeState::Alive(view) = state {
            if let Some(details) = view.details() {
                names.push(details.name().as_str().to_owned());
            }
        }
        CallbackProgression::Continue
    })
    .map_err(ipc_error("*", "list nodes"))?;
    names.sort();
    Ok(names)
}

type Services<T> = (String, publish_subscribe::PortFactory<ipc::Service, T, ()>, event::PortFactory<ipc::Service>);

/// Opens or creates both services of `T`'s stream with the stream's QoS.
fn open_services<T: Payload>(node: &Node<ipc::Service>, vehicle: &str) -> Result<Services<T>, BusError> {
    let service = T::STREAM.service_name(vehicle)?;
    let name = ServiceName::new(&service).map_err(ipc_error(&service, "use the service name"))?;
    let qos = T::STREAM.qos();
    let pubsub = node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .enable_safe_overflow(qos.overwrite_oldest)
        .history_size(qos.history)
        .subscriber_max_buffer_size(qos.buffer)
        .max_publishers(qos.max_publishers)
        .max_subscribers(qos.max_subscribers)
        .open_or_create()
        .map_err(ipc_error(&service, "open publish-subscribe service"))?;
    let events = node
        .service_builder(&name)
        .event()
        .max_notifiers(qos.max_publishers)
        .max_listeners(qos.max_subscribers)
        .open_or_create()
        .map_err(ipc_error(&service, "open event service"))?;
    Ok((service, pubsub, events))
}

/// Wraps an iceoryx2 error into [`BusError::Ipc`] for `service` and `action`.
fn ipc_error<'a, E>(service: &'a str, action: &'static str) -> impl FnOnce(E) -> BusError + 'a
where
    E: std::error::Error + Send + Sync + 'static,
{
    move |source| BusError::Ipc { service: service.to_owned(), action, source: Box::new(source) }
}
