//! Stream names: the one place that turns a vehicle and a stream into an
//! iceoryx2 service name.

use crate::BusError;

/// Longest vehicle name accepted, bytes.
pub const MAX_VEHICLE_NAME_LEN: usize = 64;

/// One stream of the bus. Each is an iceoryx2 publish-subscribe service plus
/// an event service of the same name, `<vehicle>/<suffix>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stream {
    /// Motion-capture pose ([`crate::Pose`]), `<vehicle>/pose`.
    Pose,
    /// Waypointer output ([`crate::PositionCommand`]), `<vehicle>/position-command`.
    PositionCommand,
    /// Attitude and thrust setpoint ([`crate::AttitudeSetpoint`]), `<vehicle>/setpoint`.
    Setpoint,
    /// Vehicle-reported state ([`crate::VehicleTelemetry`]), `<vehicle>/vehicle-telemetry`.
    VehicleTelemetry,
    /// Controller internals ([`crate::ControllerTelemetry`]), `<vehicle>/controller-telemetry`.
    ControllerTelemetry,
    /// Lossless command queue ([`crate::FlightEvent`]), `<vehicle>/events`.
    Events,
    /// Process liveness ([`crate::Heartbeat`]), `<vehicle>/heartbeat`.
    Heartbeat,
    /// The failsafe supervisor's action ([`crate::FailsafeState`]), `<vehicle>/failsafe`.
    Failsafe,
    /// SIMULATION ONLY: the plant's true state ([`crate::SimTruth`]), `<vehicle>/truth`.
    Truth,
}

impl Stream {
    /// Every stream, in pipeline order.
    pub fn all() -> &'static [Stream] {
        &[
            Stream::Pose,
            Stream::PositionCommand,
            Stream::Setpoint,
            Stream::VehicleTelemetry,
            Stream::ControllerTelemetry,
            Stream::Events,
            Stream::Heartbeat,
            Stream::Failsafe,
            Stream::Truth,
        ]
    }

    /// The stream's part of the service name, e.g. `"pose"`.
    pub fn suffix(&self) -> &'static str {
        match self {
            Stream::Pose => "pose",
            Stream::PositionCommand => "position-command",
            Stream::Setpoint => "setpoint",
            Stream::VehicleTelemetry => "vehicle-telemetry",
            Stream::ControllerTelemetry => "controller-telemetry",
            Stream::Events => "events",
            Stream::Heartbeat => "heartbeat",
            Stream::Failsafe => "failsafe",
            Stream::Truth => "truth",
        }
    }

    /// The iceoryx2 service name `<vehicle>/<suffix>`; the vehicle name is
    /// checked with [`validate_vehicle_name`].
    pub fn service_name(&self, vehicle: &str) -> Result<String, BusError> {
        validate_vehicle_name(vehicle)?;
        Ok(format!("{vehicle}/{}", self.suffix()))
    }
}

/// Accepts 1..=64 bytes of `[a-z0-9_-]`; anything else is [`BusError::InvalidVehicleName`].
pub fn validate_vehicle_name(vehicle: &str) -> Result<(), BusError> {
    let reason = if vehicle.is_empty() {
        Some("is empty")
    } else if vehicle.len() > MAX_VEHICLE_NAME_LEN {
        Some("is longer than 64 bytes")
    } else if !vehicle.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_' || b == b'-') {
        Some("may only contain a-z, 0-9, '_' and '-'")
    } else {
        None
    };
    match reason {
        Some(reason) => Err(BusError::InvalidVehicleName { name: vehicle.to_owned(), reason }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        AttitudeSetpoint, ControllerTelemetry, FailsafeState, FlightEvent, Heartbeat, Payload, Pose, PositionCommand,
        SimTruth, VehicleTelemetry,
    };

    #[test]
    fn service_names_include_the_vehicle() {
        let names: Vec<String> = Stream::all().iter().map(|s| s.service_name("cf1").unwrap()).collect();
        assert_eq!(
            names,
            [
                "cf1/pose",
                "cf1/position-command",
                "cf1/setpoint",
                "cf1/vehicle-telemetry",
                "cf1/controller-telemetry",
                "cf1/events",
                "cf1/heartbeat",
                "cf1/failsafe",
                "cf1/truth",
            ]
        );
    }

    #[test]
    fn vehicle_names_are_validated() {
        for good in ["cf1", "crazyflie_2-a", "0", &"x".repeat(64)] {
            assert!(validate_vehicle_name(good).is_ok(), "{good:?}");
        }
        for bad in ["", "CF1", "cf 1", "cf/1", "cf.1", "ü", &"x".repeat(65)] {
            assert!(matches!(Stream::Pose.service_name(bad), Err(BusError::InvalidVehicleName { .. })), "{bad:?}");
        }
    }

    #[test]
    fn every_stream_has_exactly_one_payload() {
        let mapped = [
            Pose::STREAM,
            PositionCommand::STREAM,
            AttitudeSetpoint::STREAM,
            VehicleTelemetry::STREAM,
            ControllerTelemetry::STREAM,
            FlightEvent::STREAM,
            Heartbeat::STREAM,
            FailsafeState::STREAM,
            SimTruth::STREAM,
        ];
        assert_eq!(mapped, Stream::all());
    }
}
