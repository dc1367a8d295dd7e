//! The plant simulator as a real-time process ([`process`]): the
//! `sim-plant` library's physics and firmware loop on absolute deadlines,
//! with the bus and the simulated Motive around them.

#![warn(missing_docs)]

pub mod member;
pub mod process;
