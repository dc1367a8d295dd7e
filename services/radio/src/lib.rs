//! The Crazyradio link of flightstack.
//!
//! * [`convert`]: bus setpoints and poses to crazyflie-lib's arguments and the
//!   CRTP bytes they become, and log values back (once, tested).
//! * [`downlink`]: whether the link carries anything (so nothing is queued into an outage).
//! * [`service`]: the setpoint gate, connecting, log blocks, telemetry.
//! * [`sim_link`]: a simulated Crazyflie at the link level, a
//!   `crazyflie_link::ConnectionTrait` backed by `sim_plant::lockstep::Simulation`,
//!   so the radio path runs through the real crazyflie-lib code without hardware.

pub mod convert;
pub mod downlink;
pub mod service;
pub mod sim_link;
