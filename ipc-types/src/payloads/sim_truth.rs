//! The simulated vehicle's true state (stream `truth`): simulation only.

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::impl_payload;
use crate::{SampleHeader, Stream};

/// SIMULATION ONLY: what the plant simulator's vehicle really does, without
/// sensor noise, latency or faults. No flight process may read it; tests and
/// the recorder use it to measure what happened while a sensor was faulty.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::SimTruth")]
pub struct SimTruth {
    /// Timestamp (ns, the bus clock) and sequence number.
    pub header: SampleHeader,
    /// Simulated time since the simulation started, s.
    pub sim_time_s: f64,
    /// True position of the body origin, world ENU, m.
    pub position_m: [f64; 3],
    /// True velocity, world ENU, m/s.
    pub velocity_mps: [f64; 3],
    /// True orientation, w, x, y, z, body FLU to world ENU.
    pub orientation_wxyz: [f64; 4],
    /// Motor commands M1..M4 the firmware holds, PWM counts 0..65535.
    pub motor_pwm: [u16; 4],
    /// 1 while the vehicle rests on the floor, else 0 (bool as u8).
    pub on_floor: u8,
}

impl_payload!(SimTruth, Stream::Truth, [sim_time_s, position_m, velocity_mps, orientation_wxyz]);

/// At rest at the world origin, level.
impl Default for SimTruth {
    fn default() -> Self {
        Self {
            header: SampleHeader::default(),
            sim_time_s: 0.0,
            position_m: [0.0; 3],
            velocity_mps: [0.0; 3],
            orientation_wxyz: [1.0, 0.0, 0.0, 0.0],
            motor_pwm: [0; 4],
            on_floor: 1,
        }
    }
}
