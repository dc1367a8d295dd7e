//! Every stream of the bus seen as one type: [`AnySample`] (with its JSON,
//! JSON schema and repr(C) bytes), [`AnySubscriber`] and [`AnyPublisher`]
//! over all streams of a vehicle, per-stream statistics ([`StreamStats`]),
//! and the MCAP writer ([`McapRecorder`]) the `recorder` process
//! ([`process`]), `flightstack tail`, `launch`, `replay` and the `bridge` share.

#![warn(missing_docs)]

mod foxglove;
mod mcap_out;
pub mod process;
mod repr_c;
mod sample;
mod schema;
mod stats;

pub use mcap_out::{topic_stream, McapRecorder, FLUSH_PERIOD};
pub use repr_c::ReprCError;
pub use sample::{parse_stream_name, AnyPublisher, AnySample, AnySubscriber};
pub use schema::json_schema;
pub use stats::StreamStats;
