//! `compare`: the model's predictions against the measurements: the force
//! residual per world axis, the k-step position prediction with its fit
//! percentage, the residual's whiteness and its cross-correlation with the
//! flight variables.

use nalgebra::Vector3;
use serde::Serialize;
use sim_plant::forces::MotorInputs;
use sim_plant::state::FlightState;

use crate::derivatives::{Differentiated, KinematicSample};
use crate::evaluate::residuals_at;
use crate::features::Feature;
use crate::model_file::Model;
use crate::model_forces::ModelForces;
use crate::residual::effective_pwm;
use crate::stats::{autocorrelation, lagged_correlation, ljung_box, mean};

/// Default prediction horizon, s.
pub const DEFAULT_HORIZON_S: f64 = 0.1;
/// Lags of the whiteness test.
pub const WHITENESS_LAGS: usize = 20;

/// Whiteness of one residual component.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Whiteness {
    /// Lag-1 autocorrelation.
    pub lag1: f64,
    /// Ljung-Box Q over [`WHITENESS_LAGS`] lags.
    pub ljung_box_q: f64,
    /// Its p-value; below 0.05 the residual is not white.
    pub p_value: f64,
    /// Whether the test accepts whiteness at 5 %.
    pub white: bool,
}

/// Correlation of a residual component with a flight variable.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossCorrelation {
    /// The flight variable.
    pub input: &'static str,
    /// The residual axis (`x`, `y`, `z`).
    pub axis: &'static str,
    /// Correlation at lag 0.
    pub at_lag_0: f64,
    /// The largest |correlation| within +-0.25 s, with its sign.
    pub peak: f64,
    /// Where it peaks, s (positive: the residual follows the input).
    pub peak_lag_s: f64,
}

/// The comparison's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Samples compared.
    pub samples: usize,
    /// Force residual RMSE per world axis x, y, z, N.
    pub residual_rmse_n: [f64; 3],
    /// Force residual mean per world axis, N.
    pub residual_mean_n: [f64; 3],
    /// Force residual RMSE of the vector, N.
    pub residual_rmse_total_n: f64,
    /// The prediction horizon, s.
    pub horizon_s: f64,
    /// Fit percentage of the k-step position prediction per axis, 100 (1 - |y - yhat| / |y - mean y|).
    pub prediction_fit_pct: [f64; 3],
    /// Whiteness per axis.
    pub whiteness: [Whiteness; 3],
    /// Cross-correlations with the flight variables.
    pub cross_correlation: Vec<CrossCorrelation>,
}

/// Per-sample series the report plots.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ComparisonSeries {
    /// Time, s (flights laid end to end).
    pub t_s: Vec<f64>,
    /// The residual, N.
    pub residual: Vec<Vector3<f64>>,
    /// Measured position at the prediction targets, m.
    pub measured: Vec<Vector3<f64>>,
    /// Predicted position there, m.
    pub predicted: Vec<Vector3<f64>>,
    /// Time of those targets, s.
    pub prediction_t_s: Vec<f64>,
}

/// Compares `model` with `data`, predicting `horizon_s` ahead.
pub fn compare(model: &Model, data: &Differentiated, horizon_s: f64) -> (Comparison, ComparisonSeries) {
    let samples = &data.samples;
    let forces = ModelForces::of(model);
    let all: Vec<usize> = (0..samples.len()).collect();
    let residual = residuals_at(&forces, data, &all);
    let axis = |k: usize| residual.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let components = [axis(0), axis(1), axis(2)];
    let rmse = components.clone().map(|c| (c.iter().map(|v| v * v).sum::<f64>() / c.len().max(1) as f64).sqrt());
    let whiteness = components.clone().map(|c| {
        let (q, p) = ljung_box(&c, WHITENESS_LAGS);
        Whiteness { lag1: autocorrelation(&c, 1), ljung_box_q: q, p_value: p, white: p >= 0.05 }
    });
    let (measured, predicted, prediction_t_s) = predict(&forces, data, horizon_s);
    let prediction_fit_pct = core::array::from_fn(|k| fit_pct(&measured, &predicted, k));
    let series = ComparisonSeries {
        t_s: laid_end_to_end(samples),
        residual: residual.clone(),
        measured,
        predicted,
        prediction_t_s,
    };
    let comparison = Comparison {
        samples: samples.len(),
        residual_rmse_n: rmse,
        residual_mean_n: components.clone().map(|c| mean(&c)),
        residual_rmse_total_n: crate::residual::rms(&residual),
        horizon_s,
        prediction_fit_pct,
        whiteness,
        cross_correlation: cross_correlations(samples, &components, model.floor_z_m),
    };
    (comparison, series)
}

/// Time with every flight after the first shifted to start after the previous one ends.
pub fn laid_end_to_end(samples: &[KinematicSample]) -> Vec<f64> {
    let mut offset = 0.0;
    let mut last_flight = None;
    let mut last_t = 0.0;
    samples
        .iter()
        .map(|s| {
            if last_flight != Some(s.flight) {
                offset = last_t + 1.0 - s.time_in_flight_s;
                last_flight = Some(s.flight);
            }
            last_t = s.time_in_flight_s + offset;
            last_t
        })
        .collect()
}

/// From every sample, integrates the model's translational dynamics `horizon_s`
/// ahead with the logged attitude and motor commands (and the neighbours as
/// logged), within the segment.
fn predict(
    forces: &ModelForces,
    data: &Differentiated,
    horizon_s: f64,
) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>, Vec<f64>) {
    let samples = &data.samples;
    let all: Vec<usize> = (0..samples.len()).collect();
    let pwm = effective_pwm(&forces.model, data, &all);
    let mass = forces.model.total_mass_kg();
    let times = laid_end_to_end(samples);
    // Samples left out (resting on the floor) leave holes: never predict across one.
    let max_step = 2.5 * median_dt(samples);
    let (mut measured, mut predicted, mut at) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..samples.len() {
        let start = &samples[i];
        let (mut p, mut v) = (start.position, start.velocity);
        let mut j = i;
        while j + 1 < samples.len()
            && samples[j + 1].flight == start.flight
            && samples[j + 1].segment == start.segment
            && samples[j + 1].t_s - samples[j].t_s <= max_step
            && samples[j].t_s < start.t_s + horizon_s - 1e-9
        {
            let s = &samples[j];
            let state = FlightState { position: p, velocity: v, attitude: s.attitude, body_rates: Vector3::zeros() };
            let motors = MotorInputs { pwm: pwm[j], battery_voltage_v: s.vbat };
            let force = forces.force_world(&state, &motors, data.neighbours_of(s));
            let dt = samples[j + 1].t_s - s.t_s;
            v += force / mass * dt;
            p += v * dt;
            j += 1;
        }
        if samples[j].t_s >= start.t_s + horizon_s - 1e-9 {
            measured.push(samples[j].position);
            predicted.push(p);
            at.push(times[j]);
        }
    }
    (measured, predicted, at)
}

fn fit_pct(measured: &[Vector3<f64>], predicted: &[Vector3<f64>], axis: usize) -> f64 {
    let y: Vec<f64> = measured.iter().map(|p| p[axis]).collect();
    let m = mean(&y);
    let err: f64 = measured.iter().zip(predicted).map(|(a, b)| (a[axis] - b[axis]).powi(2)).sum::<f64>().sqrt();
    let spread: f64 = y.iter().map(|v| (v - m).powi(2)).sum::<f64>().sqrt();
    if spread > 0.0 {
        100.0 * (1.0 - err / spread)
    } else {
        f64::NAN
    }
}

fn cross_correlations(
    samples: &[KinematicSample],
    components: &[Vec<f64>; 3],
    floor_z_m: f64,
) -> Vec<CrossCorrelation> {
    let dt = median_dt(samples);
    let max_lag = ((0.25 / dt).round() as usize).max(1);
    let mut out = Vec::new();
    let pairs: [(Feature, usize, &'static str); 6] = [
        (Feature::Thrust, 2, "z"),
        (Feature::Height, 2, "z"),
        (Feature::VerticalSpeed, 2, "z"),
        (Feature::BatteryVoltage, 2, "z"),
        (Feature::HorizontalSpeed, 0, "x"),
        (Feature::HorizontalSpeed, 1, "y"),
    ];
    for (feature, axis, axis_name) in pairs {
        let input: Option<Vec<f64>> = samples.iter().map(|s| feature.value(s, floor_z_m)).collect();
        let Some(input) = input else { continue };
        let residual = &components[axis];
        let at = |lag: isize| lagged_correlation(&input, residual, lag);
        let mut peak = (0.0f64, 0isize);
        for lag in -(max_lag as isize)..=max_lag as isize {
            let c = at(lag);
            if c.abs() > peak.0.abs() {
                peak = (c, lag);
            }
        }
        out.push(CrossCorrelation {
            input: feature.name(),
            axis: axis_name,
            at_lag_0: at(0),
            peak: peak.0,
            peak_lag_s: peak.1 as f64 * dt,
        });
    }
    out
}

/// Median interval between consecutive samples of a segment, s.
pub fn median_dt(samples: &[KinematicSample]) -> f64 {
    let mut dts: Vec<f64> = samples
        .windows(2)
        .filter(|w| w[0].flight == w[1].flight && w[0].segment == w[1].segment)
        .map(|w| w[1].t_s - w[0].t_s)
        .collect();
    dts.sort_by(f64::total_cmp);
    dts.get(dts.len() / 2).copied().unwrap_or(0.01).max(1e-6)
}
