//! The onboard attitude controller of the thesis (chapter 4.1): full-state LQR on
//! (p, q, r, roll, pitch, yaw) plus the feedforward matrix `M_ru`, producing four
//! motor PWM commands (M1..M4, 0..65535).
//!
//! This crate is the single home of the attitude law. It runs on the Crazyflie
//! (linked as a static library into the out-of-tree controller app beside this
//! crate, see `deploy/firmware/app_flightstack_attitude/`) and inside `sim-plant` at 500 Hz
//! (firmware in the loop); the MCU static library that wraps it, with the
//! panic handler, is `deploy/firmware/attitude-lqr-mcu/`. It is `no_std`, allocation-free and uses only `f32`
//! arithmetic so that the MCU build needs no math library.
//!
//! Frames: the public API speaks the bus convention (body FLU rates, ZYX Euler
//! angles of body FLU to world ENU, radians). The thesis law is written in its
//! own frames (body FRD, NED); [`frames`] converts once, at this edge.
#![no_std]

pub mod dispatch;
pub mod ffi;
pub mod frames;
pub mod gains;
pub mod land_plan;
mod law;

pub use law::{AttitudeCommand, AttitudeController, AttitudeState, Gains, MotorPwm, THRUST_CUTOFF_PWM};

/// The attitude loop rate the law was designed for, Hz (thesis chapter 5).
pub const ATTITUDE_RATE_HZ: u32 = 500;
