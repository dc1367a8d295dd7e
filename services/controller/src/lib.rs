//! The 200 Hz position controller as a library: the thesis PID on x, y and
//! altitude plus model reference adaptive control on altitude. The
//! real-time controller process and the lockstep experiment call this same
//! code; it does no I/O and never touches the bus itself.

pub mod config;
pub mod hover_estimate;
pub mod lyapunov;
pub mod mrac;
pub mod pid;
pub mod pose_gate;
pub mod position;
pub mod reference_model;
pub mod regressors;
pub mod supervised;
pub mod velocity;

pub use config::ControllerConfig;
pub use position::{ControlOutput, ControllerChoice, PositionController};
pub use supervised::{ExternalInputs, SupervisedController, SupervisedOutput};
