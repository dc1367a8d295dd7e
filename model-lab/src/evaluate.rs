//! Residuals of a model at chosen samples, computing the motor-lag filter
//! over the whole series when the model has one (the filter needs every
//! consecutive sample even when only some are scored).

use nalgebra::Vector3;
use sim_plant::forces::{ForceModel, MotorInputs};

use crate::derivatives::Differentiated;
use crate::residual::{effective_pwm, flight_state};

/// m a - F_model at `indices` of `data.samples`, N.
pub fn residuals_at(model: &ForceModel, data: &Differentiated, indices: &[usize]) -> Vec<Vector3<f64>> {
    let pwm = effective_pwm(model, data, indices);
    let mass = model.total_mass_kg();
    indices
        .iter()
        .zip(pwm)
        .map(|(&i, pwm)| {
            let s = &data.samples[i];
            let wrench = model.wrench(&flight_state(s), &MotorInputs { pwm, battery_voltage_v: s.vbat });
            s.acceleration * mass - wrench.force_world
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
