//! Rigid-body dynamics of thesis Table 2.2 with a quaternion attitude:
//! Newton's law in the world frame and Euler's equation (eq 2.20) in the body
//! frame, and fixed-step RK4 over them.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::forces::Wrench;
use crate::state::FlightState;

/// Time derivative of a [`FlightState`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateDerivative {
    /// Velocity, m/s, world.
    pub velocity: Vector3<f64>,
    /// Acceleration, m/s^2, world.
    pub acceleration: Vector3<f64>,
    /// Attitude quaternion rate, 1/s.
    pub attitude_rate: Quaternion<f64>,
    /// Angular acceleration, rad/s^2, body FLU.
    pub angular_acceleration: Vector3<f64>,
}

/// Body angular acceleration from Euler's equation, rad/s^2:
/// I w' = M - w x (I w), principal inertia `inertia` (kg m^2).
pub fn angular_acceleration(inertia: &[f64; 3], rates: &Vector3<f64>, torque: &Vector3<f64>) -> Vector3<f64> {
    let i = Vector3::from(*inertia);
    let gyroscopic = rates.cross(&i.component_mul(rates));
    (torque - gyroscopic).component_div(&i)
}

/// Quaternion rate q' = q (0, w) / 2 for body rates `rates` (rad/s, body).
pub fn attitude_rate(attitude: &Quaternion<f64>, rates: &Vector3<f64>) -> Quaternion<f64> {
    attitude * Quaternion::from_imag(*rates) * 0.5
}

/// The derivative of `state` under `wrench` for mass `mass_kg` and inertia `inertia`.
pub fn derivative(state: &FlightState, wrench: &Wrench, mass_kg: f64, inertia: &[f64; 3]) -> StateDerivative {
    StateDerivative {
        velocity: state.velocity,
        acceleration: wrench.force_world / mass_kg,
        attitude_rate: attitude_rate(state.attitude.quaternion(), &state.body_rates),
        angular_acceleration: angular_acceleration(inertia, &state.body_rates, &wrench.torque_body),
    }
}

/// `state + h * d`, with the quaternion renormalised.
pub fn advance(state: &FlightState, d: &StateDerivative, h: f64) -> FlightState {
    FlightState {
        position: state.position + d.velocity * h,
        velocity: state.velocity + d.acceleration * h,
        attitude: UnitQuaternion::new_normalize(state.attitude.quaternion() + d.attitude_rate * h),
        body_rates: state.body_rates + d.angular_acceleration * h,
    }
}

/// Weighted sum of the four RK4 stages, (k1 + 2 k2 + 2 k3 + k4) / 6.
pub fn rk4_combine(k: &[StateDerivative; 4]) -> StateDerivative {
    let w = |f: fn(&StateDerivative) -> Vector3<f64>| (f(&k[0]) + 2.0 * f(&k[1]) + 2.0 * f(&k[2]) + f(&k[3])) / 6.0;
    StateDerivative {
        velocity: w(|d| d.velocity),
        acceleration: w(|d| d.acceleration),
        attitude_rate: (k[0].attitude_rate + k[1].attitude_rate * 2.0 + k[2].attitude_rate * 2.0 + k[3].attitude_rate)
            / 6.0,
        angular_acceleration: w(|d| d.angular_acceleration),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_equation_matches_table_2_2() {
        let inertia = [2.661e-5, 2.858e-5, 5.799e-5];
        let rates = Vector3::new(1.0, 2.0, 3.0);
        let torque = Vector3::new(1e-5, -2e-5, 3e-6);
        let a = angular_acceleration(&inertia, &rates, &torque);
        // p' = (Iyy - Izz) q r / Ixx + Mx / Ixx, and likewise (Table 2.2).
        let p = (inertia[1] - inertia[2]) * 2.0 * 3.0 / inertia[0] + 1e-5 / inertia[0];
        let q = (inertia[2] - inertia[0]) * 1.0 * 3.0 / inertia[1] - 2e-5 / inertia[1];
        let r = (inertia[0] - inertia[1]) * 1.0 * 2.0 / inertia[2] + 3e-6 / inertia[2];
        assert!((a - Vector3::new(p, q, r)).norm() < 1e-9, "{a:?}");
    }

    #[test]
    fn a_constant_rate_turns_the_quaternion_through_the_right_angle() {
        let mut state = FlightState::at_rest(Vector3::zeros());
        state.body_rates = Vector3::new(0.0, 0.0, 1.0);
        let zero = Wrench { force_world: Vector3::zeros(), torque_body: Vector3::zeros() };
        let h = 1e-3;
        for _ in 0..1000 {
            let k1 = derivative(&state, &zero, 1.0, &[1.0; 3]);
            let k2 = derivative(&advance(&state, &k1, h / 2.0), &zero, 1.0, &[1.0; 3]);
            let k3 = derivative(&advance(&state, &k2, h / 2.0), &zero, 1.0, &[1.0; 3]);
            let k4 = derivative(&advance(&state, &k3, h), &zero, 1.0, &[1.0; 3]);
            state = advance(&state, &rk4_combine(&[k1, k2, k3, k4]), h);
        }
        assert!((state.euler()[2] - 1.0).abs() < 1e-9, "{:?}", state.euler());
    }
}
