//! [`AnySample`]: one sample of any stream, so code that handles every stream
//! (recorder, tail, replay, launch's summary, the bridge) is written once.

use ipc_types::{
    open_listener, open_publisher, open_subscriber, AttitudeSetpoint, BusError, BusListener, BusNode,
    ControllerTelemetry, FailsafeState, FlightEvent, Heartbeat, Payload, Pose, PositionCommand, SampleHeader, SimTruth,
    Stream, StreamPublisher, StreamSubscriber, VehicleTelemetry,
};

use crate::repr_c::{self, ReprCError};

/// Declares `AnySample`, `AnySubscriber` and `AnyPublisher` over every payload.
macro_rules! every_stream {
    ($($variant:ident => $payload:ty),+ $(,)?) => {
        /// One sample of any stream.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum AnySample {
            $(#[doc = concat!("A [`", stringify!($payload), "`].")] $variant($payload),)+
        }

        /// A subscriber to one stream, whichever it is.
        #[derive(Debug)]
        pub enum AnySubscriber {
            $(#[doc = concat!("Of [`", stringify!($payload), "`].")] $variant(StreamSubscriber<$payload>),)+
        }

        /// A publisher on one stream, whichever it is.
        #[derive(Debug)]
        pub enum AnyPublisher {
            $(#[doc = concat!("Of [`", stringify!($payload), "`].")] $variant(StreamPublisher<$payload>),)+
        }

        impl AnySample {
            /// The stream the sample travels on.
            pub fn stream(&self) -> Stream {
                match self { $(Self::$variant(_) => <$payload>::STREAM,)+ }
            }

            /// The sample's timestamp (ns) and sequence number.
            pub fn header(&self) -> SampleHeader {
                match self { $(Self::$variant(s) => *s.header(),)+ }
            }

            /// The same sample stamped with `timestamp_ns` (ns), sequence kept.
            pub fn restamped(self, timestamp_ns: u64) -> Self {
                match self { $(Self::$variant(mut s) => { s.header.timestamp_ns = timestamp_ns; Self::$variant(s) })+ }
            }

            /// The sample as JSON, field names as in `ipc-types`.
            pub fn to_json(&self) -> serde_json::Value {
                match self { $(Self::$variant(s) => serde_json::to_value(s),)+ }
                    .expect("payloads are plain numbers and arrays")
            }

            /// Parses `json` as a sample of `stream`.
            pub fn from_json(stream: Stream, json: &[u8]) -> Result<Self, serde_json::Error> {
                Ok(match stream { $(<$payload>::STREAM => Self::$variant(serde_json::from_slice(json)?),)+ })
            }

            /// The default (all-zero) sample of `stream`, whose JSON shape is the stream's schema.
            pub fn default_of(stream: Stream) -> Self {
                match stream { $(<$payload>::STREAM => Self::$variant(<$payload>::default()),)+ }
            }

            /// The schema name of the stream's payload, e.g. `flightstack.Pose`.
            pub fn type_name(stream: Stream) -> &'static str {
                match stream { $(<$payload>::STREAM => concat!("flightstack.", stringify!($variant)),)+ }
            }

            /// The size of the stream's payload, bytes: its repr(C) struct's.
            pub fn size_of(stream: Stream) -> usize {
                match stream { $(<$payload>::STREAM => size_of::<$payload>(),)+ }
            }

            /// The sample's repr(C) bytes, little-endian, padding zeroed
            /// ([`AnySample::size_of`] long): the struct the bus carries, as
            /// the `bridge` sends it.
            pub fn to_bytes(&self) -> Vec<u8> {
                match self { $(Self::$variant(s) => repr_c::to_bytes(s),)+ }
            }

            /// Reads a sample of `stream` from its repr(C) bytes
            /// ([`AnySample::to_bytes`]); bytes of another size, or holding a
            /// NaN or infinite float (which the bus refuses), are an error.
            pub fn from_bytes(stream: Stream, bytes: &[u8]) -> Result<Self, ReprCError> {
                Ok(match stream { $(<$payload>::STREAM => Self::$variant(repr_c::from_bytes(bytes)?),)+ })
            }

            /// The Python `struct` format of the stream's bytes, e.g.
            /// `<2Q7dfiB7x` for a pose (`x`: a padding byte).
            pub fn struct_format(stream: Stream) -> String {
                match stream { $(<$payload>::STREAM => repr_c::struct_format::<$payload>(),)+ }
            }
        }

        impl AnySubscriber {
            /// Subscribes to `stream` of `vehicle`.
            pub fn open(node: &BusNode, vehicle: &str, stream: Stream) -> Result<Self, BusError> {
                Ok(match stream { $(<$payload>::STREAM => Self::$variant(open_subscriber(node, vehicle)?),)+ })
            }

            /// Hands every queued sample, oldest first, to `f`; returns how many.
            pub fn drain(&self, mut f: impl FnMut(AnySample)) -> Result<usize, BusError> {
                match self { $(Self::$variant(s) => s.drain(|x| f(AnySample::$variant(x))),)+ }
            }

            /// The service name, `<vehicle>/<stream>`.
            pub fn service_name(&self) -> &str {
                match self { $(Self::$variant(s) => s.service_name(),)+ }
            }

            /// Opens a listener notified after every sample on `stream` of
            /// `vehicle` ([`ipc_types::open_listener`]), for a process that
            /// waits for samples rather than polling.
            pub fn open_listener(node: &BusNode, vehicle: &str, stream: Stream) -> Result<BusListener, BusError> {
                match stream { $(<$payload>::STREAM => open_listener::<$payload>(node, vehicle),)+ }
            }
        }

        impl AnyPublisher {
            /// Opens a publisher on `stream` of `vehicle`.
            pub fn open(node: &BusNode, vehicle: &str, stream: Stream) -> Result<Self, BusError> {
                Ok(match stream { $(<$payload>::STREAM => Self::$variant(open_publisher(node, vehicle)?),)+ })
            }

            /// Publishes `sample`; returns `Ok(false)` without sending when the
            /// sample belongs to another stream than this publisher's.
            pub fn publish(&self, sample: AnySample) -> Result<bool, BusError> {
                match (self, sample) {
                    $((Self::$variant(p), AnySample::$variant(s)) => p.publish(s).map(|_| true),)+
                    _ => Ok(false),
                }
            }
        }
    };
}

every_stream! {
    Pose => Pose,
    PositionCommand => PositionCommand,
    AttitudeSetpoint => AttitudeSetpoint,
    VehicleTelemetry => VehicleTelemetry,
    ControllerTelemetry => ControllerTelemetry,
    FlightEvent => FlightEvent,
    Heartbeat => Heartbeat,
    FailsafeState => FailsafeState,
    SimTruth => SimTruth,
}

/// Splits a service name `<vehicle>/<stream>` into the vehicle and the stream.
pub fn parse_stream_name(name: &str) -> Option<(&str, Stream)> {
    let (vehicle, suffix) = name.rsplit_once('/')?;
    let stream = Stream::all().iter().copied().find(|s| s.suffix() == suffix)?;
    ipc_types::validate_vehicle_name(vehicle).ok()?;
    Some((vehicle, stream))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stream_round_trips_through_json() {
        for &stream in Stream::all() {
            let sample = AnySample::default_of(stream);
            assert_eq!(sample.stream(), stream);
            let json = serde_json::to_vec(&sample.to_json()).unwrap();
            assert_eq!(AnySample::from_json(stream, &json).unwrap(), sample, "{stream:?}");
        }
        let pose = Pose::new(SampleHeader::new(5, 6), [1.0, 2.0, 3.0], [1.0, 0.0, 0.0, 0.0], 1, true, 0.004);
        let json = serde_json::to_vec(&AnySample::Pose(pose).to_json()).unwrap();
        assert_eq!(AnySample::from_json(Stream::Pose, &json).unwrap(), AnySample::Pose(pose));
        assert!(AnySample::from_json(Stream::Pose, b"{}").is_err());
    }

    #[test]
    fn stream_names_parse() {
        assert_eq!(parse_stream_name("cf1/setpoint"), Some(("cf1", Stream::Setpoint)));
        assert_eq!(parse_stream_name("cf1/position-command"), Some(("cf1", Stream::PositionCommand)));
        assert_eq!(parse_stream_name("cf1/nothing"), None);
        assert_eq!(parse_stream_name("setpoint"), None);
        assert_eq!(parse_stream_name("CF/setpoint"), None);
    }
}
