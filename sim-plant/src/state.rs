//! The rigid-body flight state every force and sensor model reads.

use nalgebra::{UnitQuaternion, Vector3};

/// Position, velocity, attitude and body rates of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightState {
    /// Centre-of-mass position, m, world ENU (floor plane at the environment's floor height).
    pub position: Vector3<f64>,
    /// Centre-of-mass velocity, m/s, world ENU.
    pub velocity: Vector3<f64>,
    /// Attitude, body FLU to world ENU.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates p, q, r, rad/s, body FLU.
    pub body_rates: Vector3<f64>,
}

impl FlightState {
    /// At rest, level, at `position`.
    pub fn at_rest(position: Vector3<f64>) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            body_rates: Vector3::zeros(),
        }
    }

    /// Roll, pitch, yaw, rad: ZYX Euler angles of body FLU to world ENU (the bus convention).
    pub fn euler(&self) -> [f64; 3] {
        let (roll, pitch, yaw) = self.attitude.euler_angles();
        [roll, pitch, yaw]
    }

    /// Velocity in the body frame, m/s, FLU.
    pub fn body_velocity(&self) -> Vector3<f64> {
        self.attitude.inverse_transform_vector(&self.velocity)
    }
}
