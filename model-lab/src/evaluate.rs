//! Residuals of a model at chosen samples, computing the motor-lag filter
//! over the whole series when the model has one (the filter needs every
//! consecutive sample even when only some are scored).

use nalgebra::Vector3;
use sim_plant::forces::MotorInputs;

use crate::derivatives::Differentiated;
use crate::model_forces::ModelForces;
use crate::residual::{effective_pwm, flight_state};

/// m a - F_model at `indices` of `data.samples` (the neighbours' downwash
/// included, as `forces` counts it), N.
pub fn residuals_at(forces: &ModelForces, data: &Differentiated, indices: &[usize]) -> Vec<Vector3<f64>> {
    let pwm = effective_pwm(&forces.model, data, indices);
    let mass = forces.model.total_mass_kg();
    indices
        .iter()
        .zip(pwm)
        .map(|(&i, pwm)| {
            let s = &data.samples[i];
            let motors = MotorInputs { pwm, battery_voltage_v: s.vbat };
            s.acceleration * mass - forces.force_world(&flight_state(s), &motors, data.neighbours_of(s))
        })
        .collect()
}

/// Every `len / max`-th index of `indices`, at most `max` of them.
pub fn thin(indices: &[usize], max: usize) -> Vec<usize> {
    if indices.len() <= max {
        return indices.to_vec();
    }
    let stride = indices.len() as f64 / max as f64;
    (0..max).map(|k| indices[(k as f64 * stride) as usize]).collect()
}
