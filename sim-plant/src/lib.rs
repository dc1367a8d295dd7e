//! The Crazyflie plant simulator as a library: the physical effects on a
//! vehicle (the `vehicle` crate describes it), the force model, rigid-body integration with ground
//! contact, sensor models, and the lockstep harness that runs the firmware
//! attitude loop ([`attitude_lqr`]) in the loop.
//!
//! Frames: world ENU, body FLU, SI units (docs/file-formats.md, Conventions). The crate does no
//! I/O besides reading the files it is asked to read, and never touches the bus.

pub mod checks;
pub mod commander_watchdog;
pub mod contact;
pub mod effects;
pub mod firmware_setpoint;
pub mod fleet;
pub mod forces;
pub mod linearize;
pub mod lockstep;
pub mod onboard_land;
pub mod plant;
pub mod plant_file;
pub mod rigid_body;
pub mod rotor;
pub mod sensors;
pub mod state;
