//! The force residual: measured m a minus the modelled forces (gravity,
//! thrust with every effect, drag), per sample, world axes, N. The model is
//! evaluated only through `sim_plant::forces::ForceModel`.

use nalgebra::Vector3;
use sim_plant::forces::ForceModel;
use sim_plant::state::FlightState;

use crate::derivatives::{Differentiated, KinematicSample};

/// The motor PWM the model sees at `indices`: the logged commands averaged
/// with each sample's kernel, after the model's motor lag when it has one
/// (the lag runs over the whole raw series and restarts at each segment).
pub fn effective_pwm(model: &ForceModel, data: &Differentiated, indices: &[usize]) -> Vec<[f64; 4]> {
    let Some(lag) = model.motor_lag() else {
        return indices.iter().map(|&i| data.samples[i].pwm).collect();
    };
    let raw = &data.raw;
    let mut lagged = Vec::with_capacity(raw.pwm.len());
    let mut previous = [0.0; 4];
    for k in 0..raw.pwm.len() {
        let filtered = if raw.segment_start[k] {
            raw.pwm[k]
        } else {
            let dt = raw.t_s[k] - raw.t_s[k - 1];
            let keep = (-dt / lag.time_constant_s).exp();
            core::array::from_fn(|m| raw.pwm[k][m] + (previous[m] - raw.pwm[k][m]) * keep)
        };
        lagged.push(filtered);
        previous = filtered;
    }
    indices
        .iter()
        .map(|&i| {
            let kernel = data.samples[i].kernel;
            let (start, offset) = (kernel.raw_start as usize, kernel.weights as usize);
            let weights = &data.kernel_weights[offset..offset + kernel.len as usize];
            core::array::from_fn(|m| {
                weights.iter().enumerate().map(|(j, &w)| f64::from(w) * lagged[start + j][m]).sum()
            })
        })
        .collect()
}

/// The flight state the force model reads for a sample.
pub fn flight_state(sample: &KinematicSample) -> FlightState {
    FlightState {
        position: sample.position,
        velocity: sample.velocity,
        attitude: sample.attitude,
        body_rates: Vector3::zeros(),
    }
}

/// Root mean square of the residual vectors' norms, N.
pub fn rms(residuals: &[Vector3<f64>]) -> f64 {
    if residuals.is_empty() {
        return 0.0;
    }
    (residuals.iter().map(|r| r.norm_squared()).sum::<f64>() / residuals.len() as f64).sqrt()
}
