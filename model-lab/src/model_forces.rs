//! The forces the lab evaluates for a model on a flight: sim-plant's force
//! model (the vehicle's own wrench, [`ForceModel::wrench`]) plus, when the
//! model has the `downwash` effect, the wake of each neighbour above
//! ([`sim_plant::effects::Downwash::force_world`], the law the fleet
//! simulator integrates). The downwash is a property of the vehicle; the
//! neighbours belong to the flight: a model with it is evaluated from every
//! neighbour present in the log, a downwash candidate from its own neighbour
//! only.
//!
//! A neighbour's collective thrust is the model's own thrust law
//! ([`ForceModel::collective_thrust_n`], with every thrust-changing effect
//! of the model, at the neighbour's pose, from its logged motor commands and
//! voltage): the neighbours are taken to be vehicles like the one modelled.
//! Where the log holds no motor commands of the neighbour, its thrust is its
//! weight, the model's mass times g (what a hovering neighbour makes).

use nalgebra::Vector3;
use sim_plant::effects::Effect;
use sim_plant::forces::{ForceModel, MotorInputs};
use sim_plant::state::FlightState;
use vehicle::GRAVITY_M_S2;

use crate::derivatives::NeighbourState;
use crate::model_file::Model;
use crate::neighbours::NeighbourSample;

/// Whose downwash an evaluation includes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DownwashFrom {
    /// Every neighbour present in the log.
    Every,
    /// Only this neighbour (an index into `Differentiated::neighbour_names`).
    Neighbour(usize),
}

/// An effect to try in a model, with the neighbours its downwash comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// The effect.
    pub effect: Effect,
    /// For a downwash, whose (other effects ignore it).
    pub downwash_from: DownwashFrom,
}

/// A force model with the neighbours whose downwash it evaluates.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelForces {
    /// The vehicle and its effects.
    pub model: ForceModel,
    /// Whose downwash counts, when the model has the effect.
    pub downwash_from: DownwashFrom,
}

impl ModelForces {
    /// `model` as it is, its downwash (if any) from every neighbour.
    pub fn of(model: &Model) -> Self {
        Self { model: model.force_model_with(&[]), downwash_from: DownwashFrom::Every }
    }

    /// `model` with `trial`'s effect added (or in place of another form of
    /// it), its downwash from `trial`'s neighbours.
    pub fn trying(model: &Model, trial: &Trial) -> Self {
        Self { model: model.force_model_trying(trial.effect), downwash_from: trial.downwash_from }
    }

    /// The force on the vehicle in `state` with `motors` among `neighbours`
    /// (those at this sample), gravity included, N, world ENU.
    pub fn force_world(
        &self,
        state: &FlightState,
        motors: &MotorInputs,
        neighbours: &[NeighbourState],
    ) -> Vector3<f64> {
        self.model.wrench(state, motors).force_world + self.downwash_world(&state.position, neighbours)
    }

    /// The downwash on a vehicle at `receiver` (m, world ENU) from the
    /// counted `neighbours` above it, N, world ENU; zero without the effect.
    pub fn downwash_world(&self, receiver: &Vector3<f64>, neighbours: &[NeighbourState]) -> Vector3<f64> {
        let Some(downwash) = self.model.downwash() else { return Vector3::zeros() };
        let area = self.model.rotor_disc_area_m2();
        neighbours
            .iter()
            .filter(|n| self.counts(n.neighbour))
            .map(|n| downwash.force_world(receiver, &n.at.position, self.thrust_n(&n.at), area))
            .sum()
    }

    fn counts(&self, neighbour: usize) -> bool {
        match self.downwash_from {
            DownwashFrom::Every => true,
            DownwashFrom::Neighbour(only) => only == neighbour,
        }
    }

    /// A neighbour's collective thrust, N: the model's thrust law from its
    /// motor commands, or its weight without them.
    fn thrust_n(&self, neighbour: &NeighbourSample) -> f64 {
        let Some(pwm) = neighbour.pwm else { return self.model.total_mass_kg() * GRAVITY_M_S2 };
        let state = FlightState {
            position: neighbour.position,
            velocity: Vector3::zeros(),
            attitude: neighbour.attitude,
            body_rates: Vector3::zeros(),
        };
        self.model.collective_thrust_n(&state, &MotorInputs { pwm, battery_voltage_v: neighbour.vbat })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;
    use sim_plant::effects::Downwash;

    fn neighbour(index: usize, z: f64, pwm: Option<f64>) -> NeighbourState {
        NeighbourState {
            neighbour: index,
            at: NeighbourSample {
                t_s: 0.0,
                position: Vector3::new(0.0, 0.0, z),
                attitude: UnitQuaternion::identity(),
                pwm: pwm.map(|p| [p; 4]),
                vbat: None,
            },
        }
    }

    #[test]
    fn the_downwash_is_the_effects_own_law_from_the_counted_neighbours_above() {
        let vehicle = vehicle::VehicleParams::thesis();
        let model = Model { source: "m.toml".into(), vehicle, floor_z_m: 0.0, effects: vec![] };
        let downwash = Downwash::with_coefficient(0.5);
        let trial = |from| Trial { effect: Effect::Downwash(downwash), downwash_from: from };
        let hover = vehicle.hover_pwm();
        let neighbours = [neighbour(0, 0.8, Some(hover)), neighbour(1, 0.8, None), neighbour(2, 0.2, Some(hover))];
        let receiver = Vector3::new(0.0, 0.0, 0.5);
        let forces = ModelForces::trying(&model, &trial(DownwashFrom::Neighbour(0)));
        let law = downwash.force_world(
            &receiver,
            &neighbours[0].at.position,
            vehicle.weight_n(),
            forces.model.rotor_disc_area_m2(),
        );
        let from_first = forces.downwash_world(&receiver, &neighbours);
        assert!((from_first - law).norm() < 1e-6 * law.norm(), "{from_first} {law}: hover thrust is the weight");
        let every = ModelForces::trying(&model, &trial(DownwashFrom::Every)).downwash_world(&receiver, &neighbours);
        assert!((every - 2.0 * law).norm() < 1e-6 * law.norm(), "{every}: the second at its weight, the third below");
        assert_eq!(ModelForces::of(&model).downwash_world(&receiver, &neighbours), Vector3::zeros(), "no effect");
    }
}
