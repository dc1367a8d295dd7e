//! The bus beyond one machine, over Zenoh: chosen local streams exported
//! (each sample put on `flightstack/<vehicle>/<stream>`, [`export`]), chosen
//! remote streams imported onto the local bus as `<vehicle>/<stream>`
//! ([`import`]). Which streams: [`Routes`]; which imports are allowed:
//! [`access`]; which imported samples are fresh: [`freshness`]; how a sample
//! looks on Zenoh: [`wire`]; the Zenoh options: [`session`]; bad samples:
//! [`drops`]; the process: [`process`].

#![warn(missing_docs)]

pub mod access;
pub mod drops;
pub mod export;
pub mod freshness;
pub mod import;
pub mod process;
pub mod routes;
pub mod session;
pub mod wire;

pub use routes::{Route, Routes};
