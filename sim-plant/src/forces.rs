//! The force model: vehicle parameters plus effects, evaluated into the
//! wrench (force and torque) on the vehicle from a flight state and the motor
//! commands. The simulator integrates it; the model lab fits against it.

use nalgebra::Vector3;

use crate::effects::{BatterySag, Effect, MotorLag};
use crate::rotor::{mix, rotors, Rotor};
use crate::state::FlightState;
use vehicle::{ThrustMap, VehicleParams, GRAVITY_M_S2};

/// Force and torque on the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Total force including gravity, N, world ENU.
    pub force_world: Vector3<f64>,
    /// Torque about the centre of mass, N m, body FLU.
    pub torque_body: Vector3<f64>,
}

/// What the motors are doing at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorInputs {
    /// Effective PWM of M1..M4 (after any motor lag), counts.
    pub pwm: [f64; 4],
    /// Battery terminal voltage, V, when known.
    pub battery_voltage_v: Option<f64>,
}

/// A vehicle with its effects and the floor it flies over.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceModel {
    vehicle: VehicleParams,
    effects: Vec<Effect>,
    floor_z_m: f64,
    rotors: [Rotor; 4],
    thrust_map: ThrustMap,
    /// The thrust curve in force (an effect's, else the vehicle file's), resolved once.
    thrust_curve: Option<crate::effects::ThrustCurve>,
    total_mass_kg: f64,
}

impl ForceModel {
    /// The model of `vehicle` with `effects` over a floor at world height `floor_z_m` (m).
    pub fn new(vehicle: VehicleParams, effects: Vec<Effect>, floor_z_m: f64) -> Self {
        let thrust_map = effects.iter().fold(vehicle.thrust_map, |map, e| match e {
            Effect::ThrustMap(err) => err.apply(&map),
            _ => map,
        });
        let payload: f64 = effects.iter().map(|e| if let Effect::MassOffset(m) = e { m.mass_kg } else { 0.0 }).sum();
        let thrust_curve = effects
            .iter()
            .find_map(|e| if let Effect::ThrustCurve(c) = e { Some(*c) } else { None })
            .or(vehicle.thrust_curve);
        Self {
            rotors: rotors(&vehicle),
            vehicle,
            effects,
            floor_z_m,
            thrust_map,
            thrust_curve,
            total_mass_kg: vehicle.mass_kg + payload,
        }
    }

    /// The vehicle parameters (without effects).
    pub fn vehicle(&self) -> &VehicleParams {
        &self.vehicle
    }

    /// The effects in the order of the file.
    pub fn effects(&self) -> &[Effect] {
        &self.effects
    }

    /// Floor height, m, world z.
    pub fn floor_z_m(&self) -> f64 {
        self.floor_z_m
    }

    /// Mass including any payload, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.total_mass_kg
    }

    /// The motor lag, when the model has one.
    pub fn motor_lag(&self) -> Option<&MotorLag> {
        self.effects.iter().find_map(|e| if let Effect::MotorLag(m) = e { Some(m) } else { None })
    }

    /// The downwash a neighbour above causes, when the model has it.
    pub fn downwash(&self) -> Option<&crate::effects::Downwash> {
        self.effects.iter().find_map(|e| if let Effect::Downwash(d) = e { Some(d) } else { None })
    }

    /// The area the four rotor discs sweep, m².
    pub fn rotor_disc_area_m2(&self) -> f64 {
        4.0 * std::f64::consts::PI * self.vehicle.geometry.rotor_radius_m.powi(2)
    }

    /// The collective thrust of the rotors, N, with every thrust-changing effect applied.
    pub fn collective_thrust_n(&self, state: &FlightState, motors: &MotorInputs) -> f64 {
        self.rotor_thrusts_n(state, motors).iter().sum()
    }

    /// The battery, when the model has battery sag.
    pub fn battery(&self) -> Option<&BatterySag> {
        self.effects.iter().find_map(|e| if let Effect::BatterySag(b) = e { Some(b) } else { None })
    }

    /// Height of each rotor plane above the floor, m.
    pub fn rotor_heights_m(&self, state: &FlightState) -> [f64; 4] {
        self.rotors.map(|r| state.position.z + state.attitude.transform_vector(&r.position_body).z - self.floor_z_m)
    }

    /// Thrust of each rotor, N, with every thrust-changing effect applied.
    pub fn rotor_thrusts_n(&self, state: &FlightState, motors: &MotorInputs) -> [f64; 4] {
        let heights = self.rotor_heights_m(state);
        let radius = self.vehicle.geometry.rotor_radius_m;
        let mut thrusts = match (self.thrust_curve, motors.battery_voltage_v) {
            (Some(curve), Some(v)) => motors.pwm.map(|pwm| curve.thrust_n(pwm, v)),
            _ => motors.pwm.map(|pwm| self.thrust_map.thrust_n(pwm)),
        };
        for effect in &self.effects {
            match effect {
                Effect::GroundEffect(ge) => {
                    for (t, h) in thrusts.iter_mut().zip(heights) {
                        *t *= ge.thrust_ratio(h / radius);
                    }
                }
                Effect::CeilingEffect(ce) => {
                    for (t, h) in thrusts.iter_mut().zip(heights) {
                        *t *= ce.thrust_ratio(h + self.floor_z_m, radius);
                    }
                }
                Effect::BatterySag(battery) => {
                    if let Some(v) = motors.battery_voltage_v {
                        let ratio = battery.thrust_ratio(v);
                        thrusts.iter_mut().for_each(|t| *t *= ratio);
                    }
                }
                _ => {}
            }
        }
        thrusts
    }

    /// The wrench on the vehicle in `state` with `motors` from the vehicle and
    /// its time-independent effects, every effect but a push and a neighbour's
    /// downwash (which need the time and a neighbour): what the model
    /// lab fits against and the hover linearization differentiates.
    pub fn wrench(&self, state: &FlightState, motors: &MotorInputs) -> Wrench {
        let thrusts = self.rotor_thrusts_n(state, motors);
        let (collective, mut torque_body) = mix(&self.rotors, thrusts, self.thrust_map.gamma_m());
        let mut force_world = state.attitude.transform_vector(&Vector3::new(0.0, 0.0, collective));
        force_world.z -= self.total_mass_kg * GRAVITY_M_S2;
        for effect in &self.effects {
            match effect {
                Effect::Drag(drag) => force_world += drag.force_world(&state.velocity, &state.attitude),
                Effect::MassOffset(payload) => torque_body += payload.torque_body(&state.attitude),
                _ => {}
            }
        }
        Wrench { force_world, torque_body }
    }

    /// The wrench at simulated time `time_s` (s since the start):
    /// [`Self::wrench`] plus every push acting then. What the plant integrates.
    pub fn wrench_at(&self, time_s: f64, state: &FlightState, motors: &MotorInputs) -> Wrench {
        let mut wrench = self.wrench(state, motors);
        for effect in &self.effects {
            if let Effect::Push(push) = effect {
                wrench.force_world += push.force_world(time_s);
            }
        }
        wrench
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::{Drag, GroundEffect, MassOffset, Push};

    fn level_at(z: f64) -> FlightState {
        FlightState::at_rest(Vector3::new(0.0, 0.0, z))
    }

    #[test]
    fn base_model_hovers_at_the_thrust_map_pwm() {
        let model = ForceModel::new(VehicleParams::thesis(), vec![], 0.0);
        let hover = model.vehicle().hover_pwm();
        let w = model.wrench(&level_at(1.0), &MotorInputs { pwm: [hover; 4], battery_voltage_v: None });
        assert!(w.force_world.norm() < 1e-12 && w.torque_body.norm() < 1e-12, "{w:?}");
    }

    #[test]
    fn a_thrust_curve_replaces_the_line_where_the_battery_voltage_is_known() {
        let vehicle = VehicleParams::thesis();
        let curve = crate::effects::ThrustCurve { linear_n_per_v: 0.01, quadratic_n_per_v2: 0.005 };
        let model = ForceModel::new(vehicle, vec![Effect::ThrustCurve(curve)], 0.0);
        let state = level_at(1.0);
        let at = |v| model.rotor_thrusts_n(&state, &MotorInputs { pwm: [40000.0; 4], battery_voltage_v: v })[0];
        assert!((at(Some(3.7)) - curve.thrust_n(40000.0, 3.7)).abs() < 1e-15);
        assert_eq!(at(None), vehicle.thrust_map.thrust_n(40000.0), "no voltage, the vehicle's line");
        // The same curve in the vehicle file.
        let with_curve = VehicleParams { thrust_curve: Some(curve), ..vehicle };
        let model = ForceModel::new(with_curve, vec![], 0.0);
        let motors = MotorInputs { pwm: [40000.0; 4], battery_voltage_v: Some(3.7) };
        assert!((model.rotor_thrusts_n(&state, &motors)[0] - curve.thrust_n(40000.0, 3.7)).abs() < 1e-15);
    }

    #[test]
    fn ground_effect_is_evaluated_per_rotor_from_its_height() {
        let vehicle = VehicleParams::thesis();
        let model = ForceModel::new(vehicle, vec![Effect::GroundEffect(GroundEffect::thesis_linear())], 0.0);
        let r = vehicle.geometry.rotor_radius_m;
        // Rotor plane at Z = R: thrust x 1.1245 on every rotor.
        let state = level_at(r - vehicle.geometry.rotor_plane_offset_m);
        let motors = MotorInputs { pwm: [40000.0; 4], battery_voltage_v: None };
        let t = model.rotor_thrusts_n(&state, &motors);
        let t0 = vehicle.thrust_map.thrust_n(40000.0);
        assert!(t.iter().all(|t| (t / t0 - 1.1245).abs() < 1e-12), "{t:?}");
        // Rolled right: the right rotors (M1, M2) are lower and push harder,
        // which rolls the vehicle back left (negative roll torque).
        let mut tilted = state;
        tilted.position.z = 0.03;
        tilted.attitude = nalgebra::UnitQuaternion::from_euler_angles(0.2, 0.0, 0.0);
        let t = model.rotor_thrusts_n(&tilted, &motors);
        assert!(t[0] > t[3] && t[1] > t[2], "{t:?}");
        assert!(model.wrench(&tilted, &motors).torque_body.x < 0.0);
    }

    #[test]
    fn drag_and_payload_enter_the_wrench() {
        let vehicle = VehicleParams::thesis();
        let payload = MassOffset { mass_kg: 0.004, offset_m: [0.0; 3] };
        let drag = Drag::Linear { coefficients: [0.01; 3], wind_m_s: [0.0; 3] };
        let model = ForceModel::new(vehicle, vec![Effect::MassOffset(payload), Effect::Drag(drag)], 0.0);
        let mut state = level_at(1.0);
        state.velocity = Vector3::new(1.0, 0.0, 0.0);
        let hover = vehicle.hover_pwm();
        let w = model.wrench(&state, &MotorInputs { pwm: [hover; 4], battery_voltage_v: None });
        // Unbalanced payload weight 0.004 * 9.81 = 0.03924 N down, drag 0.01 N back.
        assert!((w.force_world - Vector3::new(-0.01, 0.0, -0.03924)).norm() < 1e-12, "{w:?}");
        assert!((model.total_mass_kg() - 0.04212).abs() < 1e-12);
    }

    #[test]
    fn a_push_adds_its_force_only_in_its_window_and_only_with_time() {
        let vehicle = VehicleParams::thesis();
        let push = Push { force_n: [0.02, -0.01, 0.0], start_s: 1.0, duration_s: 2.0 };
        let model = ForceModel::new(vehicle, vec![Effect::Push(push)], 0.0);
        let motors = MotorInputs { pwm: [vehicle.hover_pwm(); 4], battery_voltage_v: None };
        let state = level_at(1.0);
        let at = |t| model.wrench_at(t, &state, &motors).force_world;
        assert!((at(1.5) - Vector3::new(0.02, -0.01, 0.0)).norm() < 1e-12, "{}", at(1.5));
        assert!(at(0.5).norm() < 1e-12 && at(3.0).norm() < 1e-12);
        assert!(model.wrench(&state, &motors).force_world.norm() < 1e-12, "the lab's time-free wrench has no push");
    }
}
