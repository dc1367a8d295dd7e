//! The 200 Hz position controller as a library: the thesis PID on x, y and
//! altitude plus model reference adaptive control on altitude. The
//! real-time controller process ([`process`], the one module that touches
//! the bus) and the lockstep experiment call this same code; the rest does
//! no I/O.

pub mod config;
pub mod hover_estimate;
pub mod lyapunov;
pub mod mrac;
pub mod pid;
pub mod pose_gate;
pub mod position;
pub mod process;
pub mod reference_model;
pub mod regressors;
pub mod supervised;
pub mod velocity;

pub use config::ControllerConfig;
pub use position::{ControlOutput, ControllerChoice, PositionController};
pub use supervised::{ExternalInputs, SupervisedController, SupervisedOutput, LAND_BELOW_FLOOR_M};
