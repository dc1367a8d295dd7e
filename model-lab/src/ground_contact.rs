//! Leaves out samples where the floor, not the rotors, carries the vehicle:
//! the model has no contact force, so a resting vehicle would look like a
//! huge missing lift. A sample counts as resting when the motors make less
//! than a third of the weight, or when the vehicle sits within a few
//! millimetres of its lowest height in that flight and barely moves.

use sim_plant::vehicle::VehicleParams;

use crate::derivatives::{Differentiated, KinematicSample};

/// Height above the flight's lowest point within which a still vehicle may be resting, m.
pub const REST_BAND_M: f64 = 0.003;
/// Speed below which a vehicle in the rest band counts as resting, m/s.
pub const REST_SPEED_M_S: f64 = 0.05;
/// Fraction of the weight below which the motors cannot be flying the vehicle.
pub const IDLE_THRUST_FRACTION: f64 = 1.0 / 3.0;

/// Removes resting samples from `data`; returns how many were removed.
pub fn drop_ground_contact(data: &mut Differentiated, vehicle: &VehicleParams) -> usize {
    let flights = data.samples.iter().map(|s| s.flight).max().map_or(0, |m| m + 1);
    let mut lowest = vec![f64::INFINITY; flights];
    for s in &data.samples {
        lowest[s.flight] = lowest[s.flight].min(s.position.z);
    }
    let weight = vehicle.weight_n();
    let resting = |s: &KinematicSample| {
        let thrust: f64 = s.pwm.iter().map(|&p| vehicle.thrust_map.thrust_n(p)).sum();
        thrust < IDLE_THRUST_FRACTION * weight
            || (s.position.z < lowest[s.flight] + REST_BAND_M && s.velocity.norm() < REST_SPEED_M_S)
    };
    let before = data.samples.len();
    data.samples.retain(|s| !resting(s));
    before - data.samples.len()
}
