//! The failsafe supervisor, after PX4's commander failsafe framework: one
//! action at a time with a strict precedence ([`Action`], in order), each
//! raised by a clear condition on the inputs and held until its own clear
//! condition holds, every change with a [`Reason`].
//!
//! Pure and deterministic: no I/O and no clock. Time is an input
//! ([`Inputs::now_ns`]), so the same code runs in the 200 Hz controller
//! process and in the lockstep harness, and its unit tests script inputs
//! over time and assert the action at each step.
//!
//! * [`Supervisor`]: the state machine.
//! * [`Geofence`]: the box and speed limit that give [`FenceState`].
//! * [`BlindDescent`]: the open-loop descent flown without a position, and
//!   its duration (the supervisor's motors-off deadline).

#![warn(missing_docs)]

mod blind_descent;
mod geofence;
mod limits;
mod separation;
mod supervisor;

pub use blind_descent::{BlindDescent, BlindDescentParams};
pub use geofence::{FenceState, Geofence};
pub use ipc_types::{FailsafeAction as Action, FailsafeReason as Reason};
pub use limits::{FailsafeLimits, InvalidLimit};
pub use separation::{
    descent_floor_m, landing_spot_clear, level_path_clear, sidestep, SeparationState, LEVEL_BAND_M, SIDESTEP_MARGIN_M,
};
pub use supervisor::{Decision, Inputs, OperatorRequest, Supervisor};
