//! The payloads, one module per stream.

mod attitude_setpoint;
mod controller_telemetry;
mod failsafe_state;
mod flight_event;
mod heartbeat;
mod pose;
mod position_command;
mod sim_truth;
mod vehicle_telemetry;

pub use attitude_setpoint::AttitudeSetpoint;
pub use controller_telemetry::{ComputeTrigger, ControllerKind, ControllerTelemetry, MAX_ADAPTIVE_WEIGHTS};
pub use failsafe_state::{FailsafeAction, FailsafeReason, FailsafeState};
pub use flight_event::{FlightEvent, FlightEventKind};
pub use heartbeat::{Heartbeat, ProcessState, PROCESS_NAME_LEN};
pub use pose::Pose;
pub use position_command::{FlightPhase, PositionCommand};
pub use sim_truth::SimTruth;
pub use vehicle_telemetry::VehicleTelemetry;
