//! Everything that crosses a flightstack process boundary.
//!
//! * Payloads ([`Pose`], [`PositionCommand`], [`AttitudeSetpoint`],
//!   [`VehicleTelemetry`], [`ControllerTelemetry`], [`FlightEvent`],
//!   [`Heartbeat`]): `#[repr(C)]`, fixed size, no pointers, each starting
//!   with a [`SampleHeader`]. Frames: world ENU, body FLU; SI units, radians,
//!   time in ns of CLOCK_MONOTONIC ([`monotonic_now_ns`]).
//! * Stream names ([`Stream`]): `<vehicle>/<stream>`, built only here.
//! * Typed iceoryx2 ports ([`open_publisher`], [`open_subscriber`],
//!   [`node_with_prefix`]): each stream is a publish-subscribe service plus an
//!   event service of the same name, since a subscriber alone cannot wake a
//!   `WaitSet`; the publisher notifies after every send.
//!
//! # Quality of service
//!
//! | stream | history | queue per subscriber | when the queue is full |
//! |---|---|---|---|
//! | pose, position-command, setpoint, vehicle-telemetry, controller-telemetry, heartbeat | 1 | 4 | the oldest sample is dropped; the publisher never blocks |
//! | events | 0 | 64 | the publisher waits up to 20 ms, then `publish` fails for that subscriber |
//!
//! State streams: consumers want the newest value ([`StreamSubscriber::latest`]),
//! a late subscriber gets the last one at once, and the short queue lets a
//! recorder that wakes on every notification keep every sample. Events are
//! commands: none may be lost or dropped without an error, and none is
//! replayed to a process that starts later. One gap is iceoryx2's: a queue
//! whose subscriber has not yet connected to a new publisher cannot push back,
//! so more than 64 events from that publisher before the subscriber's next
//! `drain` are lost without an error ([`open_subscriber`] connects to the
//! publishers that already exist).
//!
//! Invariant: no NaN or infinity reaches the bus; [`StreamPublisher::publish`]
//! refuses such samples.

#![warn(missing_docs)]

mod bus;
mod error;
mod header;
mod payload;
mod payloads;
mod qos;
mod stream;

pub use bus::{
    cleanup_dead_nodes, link_alive, list_streams, live_node_names, node_with_prefix, open_listener, open_publisher,
    open_subscriber, BusListener, BusNode, DeadNodeCleanup, StreamPublisher, StreamSubscriber, PREFIX_ENV,
};
pub use error::{BusError, IpcSource, PayloadError};
pub use header::{monotonic_now_ns, SampleHeader};
pub use payload::Payload;
pub use payloads::*;
pub use stream::{validate_vehicle_name, Stream, MAX_VEHICLE_NAME_LEN};
