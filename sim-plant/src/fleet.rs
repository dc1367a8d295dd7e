//! Several vehicles in one airspace: their [`Simulation`]s stepped
//! together, each pushed by the downwash of the others above it (when its
//! plant has the `downwash` effect), and every pair that comes closer than
//! the collision distance reported once per contact.

use nalgebra::Vector3;

use crate::lockstep::Simulation;
use crate::sensors::MocapSample;
use vehicle::VehicleParams;

/// Two centres closer than this touch, m: twice the reach of the largest
/// vehicle's rotors (arm plus rotor radius; 0.116 m for the thesis's Crazyflie).
pub fn touching_distance_m<'a>(vehicles: impl IntoIterator<Item = &'a VehicleParams>) -> f64 {
    vehicles.into_iter().map(|v| 2.0 * (v.arm_m + v.geometry.rotor_radius_m)).fold(0.0, f64::max)
}

/// Two vehicles closer than the collision distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// The two vehicles' indices in the fleet, the lower first.
    pub vehicles: (usize, usize),
    /// Distance between their centres, m.
    pub distance_m: f64,
    /// Simulated time, s.
    pub time_s: f64,
}

/// What one step of the fleet produced.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FleetStep {
    /// Each vehicle's motion-capture frame delivered during the step, in fleet order.
    pub frames: Vec<Option<MocapSample>>,
    /// Contacts that began during the step.
    pub collisions: Vec<Collision>,
}

/// The vehicles of one airspace, stepped together.
#[derive(Debug, Clone)]
pub struct Fleet {
    vehicles: Vec<Simulation>,
    collision_distance_m: f64,
    in_contact: Vec<(usize, usize)>,
}

impl Fleet {
    /// A fleet of `vehicles`; two closer than `collision_distance_m` (m,
    /// between centres) collide.
    pub fn new(vehicles: Vec<Simulation>, collision_distance_m: f64) -> Self {
        Self { vehicles, collision_distance_m, in_contact: Vec::new() }
    }

    /// The vehicles, in fleet order.
    pub fn vehicles(&self) -> &[Simulation] {
        &self.vehicles
    }

    /// The vehicles, in fleet order, to set their commands.
    pub fn vehicles_mut(&mut self) -> &mut [Simulation] {
        &mut self.vehicles
    }

    /// Every vehicle advanced one physics step, each pushed by the downwash
    /// of the others as they were at the step's start.
    pub fn step(&mut self) -> FleetStep {
        // Only a plant with the effect feels a neighbour's wake: without one, nothing to compute.
        if self.vehicles.len() > 1 && self.vehicles.iter().any(|sim| sim.plant().model().downwash().is_some()) {
            let forces = self.downwash_forces();
            for (sim, force) in self.vehicles.iter_mut().zip(forces) {
                sim.set_interaction_force(force);
            }
        }
        let frames = self.vehicles.iter_mut().map(Simulation::step).collect();
        FleetStep { frames, collisions: self.new_collisions() }
    }

    /// The downwash on each vehicle from every other, N, world ENU.
    fn downwash_forces(&self) -> Vec<Vector3<f64>> {
        let sources: Vec<(Vector3<f64>, f64)> = self
            .vehicles
            .iter()
            .map(|sim| (sim.plant().state().flight.position, sim.plant().collective_thrust_n()))
            .collect();
        self.vehicles
            .iter()
            .enumerate()
            .map(|(i, sim)| {
                let model = sim.plant().model();
                let Some(downwash) = model.downwash() else { return Vector3::zeros() };
                let here = sim.plant().state().flight.position;
                let area = model.rotor_disc_area_m2();
                sources
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, (at, thrust))| downwash.force_world(&here, at, *thrust, area))
                    .sum()
            })
            .collect()
    }

    /// Pairs closer than the collision distance that were not in contact at
    /// the step before; pairs that have drawn apart leave the contact list.
    fn new_collisions(&mut self) -> Vec<Collision> {
        let mut collisions = Vec::new();
        let mut in_contact = Vec::new();
        for a in 0..self.vehicles.len() {
            for b in a + 1..self.vehicles.len() {
                let distance_m = (self.position(a) - self.position(b)).norm();
                if distance_m < self.collision_distance_m {
                    in_contact.push((a, b));
                    if !self.in_contact.contains(&(a, b)) {
                        let time_s = self.vehicles[a].time_s();
                        collisions.push(Collision { vehicles: (a, b), distance_m, time_s });
                    }
                }
            }
        }
        self.in_contact = in_contact;
        collisions
    }

    fn position(&self, i: usize) -> Vector3<f64> {
        self.vehicles[i].plant().state().flight.position
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::{Downwash, Effect};
    use crate::lockstep::Start;
    use crate::plant_file::PlantConfig;

    fn hovering(at: [f64; 3], downwash: bool) -> Simulation {
        let mut plant = PlantConfig::thesis_default();
        plant.effects.clear();
        if downwash {
            plant.effects.push(Effect::Downwash(Downwash::with_coefficient(0.5)));
        }
        let mut sim = Simulation::new(&plant, Start::Hovering { position: at }, 1);
        sim.set_command(attitude_lqr::AttitudeCommand {
            euler: [0.0; 3],
            thrust_pwm: plant.vehicle.hover_pwm() as f32,
        });
        sim
    }

    fn fall_after(fleet: &mut Fleet, seconds: f64) -> Vec<f64> {
        let start: Vec<f64> = fleet.vehicles().iter().map(|s| s.plant().state().flight.position.z).collect();
        for _ in 0..(seconds * 1000.0) as usize {
            fleet.step();
        }
        fleet.vehicles().iter().zip(start).map(|(s, z0)| z0 - s.plant().state().flight.position.z).collect()
    }

    #[test]
    fn a_vehicle_under_another_sinks_and_the_one_above_does_not() {
        let mut fleet = Fleet::new(vec![hovering([0.0, 0.0, 0.5], true), hovering([0.0, 0.0, 0.8], true)], 0.1);
        let fall = fall_after(&mut fleet, 0.3);
        assert!(fall[0] > 0.02, "the lower vehicle sinks: {fall:?}");
        assert!(fall[1].abs() < 1e-3, "the upper one holds: {fall:?}");
    }

    #[test]
    fn without_the_effect_or_side_by_side_nobody_sinks() {
        let mut unaffected = Fleet::new(vec![hovering([0.0, 0.0, 0.5], false), hovering([0.0, 0.0, 0.8], false)], 0.1);
        let mut abreast = Fleet::new(vec![hovering([0.0, 0.0, 0.5], true), hovering([0.5, 0.0, 0.5], true)], 0.1);
        for fall in [fall_after(&mut unaffected, 0.3), fall_after(&mut abreast, 0.3)] {
            assert!(fall.iter().all(|f| f.abs() < 1e-3), "{fall:?}");
        }
    }

    #[test]
    fn a_collision_is_reported_once_per_contact() {
        let mut fleet = Fleet::new(vec![hovering([0.0, 0.0, 0.5], false), hovering([0.05, 0.0, 0.5], false)], 0.1);
        let first = fleet.step();
        assert_eq!(first.collisions.len(), 1, "{first:?}");
        assert_eq!(first.collisions[0].vehicles, (0, 1));
        assert!((first.collisions[0].distance_m - 0.05).abs() < 1e-3);
        assert!(fleet.step().collisions.is_empty(), "still the same contact");
        assert_eq!(first.frames.len(), 2);
    }
}
