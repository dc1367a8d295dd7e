//! The plant: the force model integrated with fixed-step RK4, motor and
//! battery states, and ground contact.

use nalgebra::{UnitQuaternion, Vector3};

use crate::contact::{ContactState, Touchdown};
use crate::forces::{ForceModel, MotorInputs};
use crate::rigid_body::{advance, derivative, rk4_combine, StateDerivative};
use crate::state::FlightState;
use vehicle::PWM_MAX;

/// Battery voltage reported when the model has no battery sag, V.
pub const NOMINAL_BATTERY_VOLTAGE_V: f64 = 3.9;

/// Everything the plant integrates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Rigid-body state.
    pub flight: FlightState,
    /// Effective motor PWM after the motor lag, counts (the command itself without lag).
    pub motor_pwm: [f64; 4],
    /// Charge drawn from the battery, C.
    pub charge_drawn_c: f64,
    /// Whether the vehicle rests on the floor.
    pub contact: ContactState,
    /// Simulated time since the plant started, s (when a push acts).
    pub time_s: f64,
}

#[derive(Debug, Clone, Copy)]
struct Stage {
    body: StateDerivative,
    pwm_rate: [f64; 4],
    current_a: f64,
}

/// The integrating plant.
#[derive(Debug, Clone)]
pub struct Plant {
    model: ForceModel,
    state: PlantState,
    touchdown: Touchdown,
    interaction_force_world: Vector3<f64>,
}

impl Plant {
    /// A plant resting on the floor at horizontal position `(x, y)` (m) with heading `yaw` (rad).
    pub fn on_floor(model: ForceModel, x: f64, y: f64, yaw: f64) -> Self {
        let touchdown = Touchdown::new(&model);
        let flight = touchdown.resting(Vector3::new(x, y, 0.0), yaw);
        let state = PlantState {
            flight,
            motor_pwm: [0.0; 4],
            charge_drawn_c: 0.0,
            contact: ContactState::Resting,
            time_s: 0.0,
        };
        Self { model, state, touchdown, interaction_force_world: Vector3::zeros() }
    }

    /// A plant in free flight in `flight`, motors at `motor_pwm`.
    pub fn airborne(model: ForceModel, flight: FlightState, motor_pwm: [f64; 4]) -> Self {
        let touchdown = Touchdown::new(&model);
        let state = PlantState { flight, motor_pwm, charge_drawn_c: 0.0, contact: ContactState::Airborne, time_s: 0.0 };
        Self { model, state, touchdown, interaction_force_world: Vector3::zeros() }
    }

    /// The current state.
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// The force model.
    pub fn model(&self) -> &ForceModel {
        &self.model
    }

    /// Battery terminal voltage now, V.
    pub fn battery_voltage_v(&self) -> f64 {
        match self.model.battery() {
            Some(b) => b.voltage_v(self.state.charge_drawn_c, b.current_a(&self.state.motor_pwm)),
            None => NOMINAL_BATTERY_VOLTAGE_V,
        }
    }

    /// Sets the force other vehicles exert on this one (a neighbour's
    /// downwash), N, world ENU, held over the steps until set again.
    pub fn set_interaction_force(&mut self, force_world: Vector3<f64>) {
        self.interaction_force_world = force_world;
    }

    /// The collective rotor thrust now, N.
    pub fn collective_thrust_n(&self) -> f64 {
        let motors = MotorInputs {
            pwm: self.state.motor_pwm,
            battery_voltage_v: self.model.battery().map(|_| self.battery_voltage_v()),
        };
        self.model.collective_thrust_n(&self.state.flight, &motors)
    }

    /// Advances by `dt_s` seconds with the motor commands `pwm_command` (counts,
    /// clamped to 0..65535) held constant, by one RK4 step.
    pub fn step(&mut self, dt_s: f64, pwm_command: [u16; 4]) {
        let command = pwm_command.map(|p| f64::from(p).min(PWM_MAX));
        let s = self.state;
        let k1 = self.stage(&s, &command);
        let s2 = self.advance(&s, &k1, dt_s / 2.0);
        let k2 = self.stage(&s2, &command);
        let s3 = self.advance(&s, &k2, dt_s / 2.0);
        let k3 = self.stage(&s3, &command);
        let s4 = self.advance(&s, &k3, dt_s);
        let k4 = self.stage(&s4, &command);
        let ks = [k1, k2, k3, k4];
        let combined = Stage {
            body: rk4_combine(&ks.map(|k| k.body)),
            pwm_rate: core::array::from_fn(|i| {
                (k1.pwm_rate[i] + 2.0 * (k2.pwm_rate[i] + k3.pwm_rate[i]) + k4.pwm_rate[i]) / 6.0
            }),
            current_a: (k1.current_a + 2.0 * (k2.current_a + k3.current_a) + k4.current_a) / 6.0,
        };
        let mut next = self.advance(&s, &combined, dt_s);
        if self.model.motor_lag().is_none() {
            next.motor_pwm = command;
        }
        next.contact = s.contact;
        self.touchdown.resolve(&s.flight, &mut next);
        self.state = next;
    }

    fn stage(&self, s: &PlantState, command: &[f64; 4]) -> Stage {
        let pwm = if self.model.motor_lag().is_some() { s.motor_pwm } else { *command };
        let (voltage, current_a) = match self.model.battery() {
            Some(b) => {
                let current = b.current_a(&pwm);
                (Some(b.voltage_v(s.charge_drawn_c, current)), current)
            }
            None => (None, 0.0),
        };
        let mut wrench = self.model.wrench_at(s.time_s, &s.flight, &MotorInputs { pwm, battery_voltage_v: voltage });
        wrench.force_world += self.interaction_force_world;
        let body = match s.contact {
            // On the floor the contact force balances whatever does not lift
            // the vehicle off; the touchdown logic decides when it does.
            ContactState::Resting if wrench.force_world.z <= 0.0 => StateDerivative::at_rest(),
            _ => derivative(&s.flight, &wrench, self.model.total_mass_kg(), &self.model.vehicle().inertia_kg_m2),
        };
        let pwm_rate = match self.model.motor_lag() {
            Some(lag) => core::array::from_fn(|i| lag.pwm_rate(command[i], s.motor_pwm[i])),
            None => [0.0; 4],
        };
        Stage { body, pwm_rate, current_a }
    }

    fn advance(&self, s: &PlantState, k: &Stage, h: f64) -> PlantState {
        PlantState {
            flight: advance(&s.flight, &k.body, h),
            motor_pwm: core::array::from_fn(|i| s.motor_pwm[i] + k.pwm_rate[i] * h),
            charge_drawn_c: s.charge_drawn_c + k.current_a * h,
            contact: s.contact,
            time_s: s.time_s + h,
        }
    }
}

impl StateDerivative {
    /// The derivative of a vehicle held still.
    pub fn at_rest() -> Self {
        Self {
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            attitude_rate: *UnitQuaternion::identity().quaternion() * 0.0,
            angular_acceleration: Vector3::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::{BatterySag, Effect, MotorLag, Push};
    use vehicle::VehicleParams;

    fn thesis_model(effects: Vec<Effect>) -> ForceModel {
        ForceModel::new(VehicleParams::thesis(), effects, 0.0)
    }

    #[test]
    fn free_fall_from_rest_follows_g() {
        let flight = FlightState::at_rest(Vector3::new(0.0, 0.0, 10.0));
        let mut plant = Plant::airborne(thesis_model(vec![]), flight, [0.0; 4]);
        for _ in 0..1000 {
            plant.step(1e-3, [0; 4]);
        }
        // z = 10 - g t^2 / 2 = 5.095 m after 1 s.
        assert!((plant.state().flight.position.z - 5.095).abs() < 1e-9);
    }

    #[test]
    fn motor_lag_delays_thrust_and_battery_drains() {
        let lag = MotorLag { time_constant_s: 0.05 };
        let model = thesis_model(vec![Effect::MotorLag(lag), Effect::BatterySag(BatterySag::default())]);
        let flight = FlightState::at_rest(Vector3::new(0.0, 0.0, 10.0));
        let mut plant = Plant::airborne(model, flight, [0.0; 4]);
        let v0 = plant.battery_voltage_v();
        for _ in 0..50 {
            plant.step(1e-3, [40000; 4]);
        }
        let pwm = plant.state().motor_pwm[0];
        assert!((pwm - lag.advance(40000.0, 0.0, 0.05)).abs() < 1.0, "{pwm}");
        assert!(plant.state().charge_drawn_c > 0.0 && plant.battery_voltage_v() < v0);
    }

    #[test]
    fn a_push_accelerates_a_hovering_vehicle_during_its_window_only() {
        let push = Push { force_n: [0.01, 0.0, 0.0], start_s: 0.5, duration_s: 1.0 };
        let model = thesis_model(vec![Effect::Push(push)]);
        let hover = model.vehicle().hover_pwm();
        let flight = FlightState::at_rest(Vector3::new(0.0, 0.0, 1.0));
        let mut plant = Plant::airborne(model.clone(), flight, [hover; 4]);
        let hover_pwm = [hover.round() as u16; 4];
        for _ in 0..2000 {
            plant.step(1e-3, hover_pwm);
        }
        // a = F / m for 1 s from rest, then coasting 0.5 s: x = a/2 + a * 0.5 = a.
        let a = 0.01 / model.total_mass_kg();
        let s = plant.state();
        assert!((s.flight.position.x - a).abs() < 1e-3 * a, "{} vs {a}", s.flight.position.x);
        assert!((s.flight.velocity.x - a).abs() < 1e-3 * a, "{} vs {a}", s.flight.velocity.x);
        assert!((s.time_s - 2.0).abs() < 1e-9);
    }
}
