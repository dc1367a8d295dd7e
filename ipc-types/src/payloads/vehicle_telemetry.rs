//! State reported by the vehicle (stream `vehicle-telemetry`).

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::impl_payload;
use crate::{SampleHeader, Stream};

/// What the vehicle (or the plant simulator) reports about itself.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::VehicleTelemetry")]
pub struct VehicleTelemetry {
    /// Timestamp (ns) and sequence number.
    pub header: SampleHeader,
    /// Estimated roll, rad (ZYX Euler, body FLU to world ENU).
    pub roll_rad: f32,
    /// Estimated pitch, rad (ZYX Euler, body FLU to world ENU).
    pub pitch_rad: f32,
    /// Estimated yaw, rad (ZYX Euler, body FLU to world ENU).
    pub yaw_rad: f32,
    /// Body rates p, q, r about body FLU x, y, z, rad/s.
    pub body_rates_radps: [f32; 3],
    /// Battery voltage, V.
    pub battery_v: f32,
    /// Radio link quality: the share of packets acknowledged, 0 (lost) ..= 1
    /// (no packet loss); 1 where there is no radio.
    pub link_quality: f32,
    /// Round trip of a link-service echo, ms, measured once a second; 0
    /// where there is no radio or no echo came back yet.
    pub link_latency_ms: f32,
    /// Motor commands M1..M4, PWM counts 0..65535.
    pub motor_pwm: [u16; 4],
}

impl_payload!(
    VehicleTelemetry,
    Stream::VehicleTelemetry,
    [roll_rad, pitch_rad, yaw_rad, body_rates_radps, battery_v, link_quality, link_latency_ms]
);
