//! The Crazyradio link of flightstack.
//!
//! * [`convert`]: bus setpoints and poses to crazyflie-lib's arguments and the
//!   CRTP bytes they become, and log values back (once, tested).
//! * [`downlink`]: whether the link carries anything (so nothing is queued into an outage).
//! * [`service`]: the setpoint gate, connecting, log blocks, telemetry.
//! * [`sim_link`]: a simulated Crazyflie at the link level, a
//!   `crazyflie_link::ConnectionTrait` backed by `sim_plant::lockstep::Simulation`,
//!   so the radio path runs through the real crazyflie-lib code without hardware;
//!   [`sim_udp`] serves it over UDP and [`sim_vehicle_args`] builds it from the command line.
//! * [`udp_link`]: `udp://`, cflib's UDP driver protocol (firmware SITL), and
//!   [`link_status`], the open/closed state our links share.

#![warn(missing_docs)]

pub mod arming;
pub mod convert;
pub mod downlink;
pub mod link_status;
pub mod service;
pub mod sim_link;
pub mod sim_udp;
pub mod sim_vehicle_args;
pub mod udp_link;
