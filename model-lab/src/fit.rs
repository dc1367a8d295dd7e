//! Bounded Levenberg-Marquardt least squares with a forward-difference
//! Jacobian. Hand-written because the candidate fits need box bounds,
//! per-parameter step scales and a covariance estimate on nalgebra types,
//! and take one to three parameters: a few dozen lines do it.

use nalgebra::{DMatrix, DVector};

/// A parameter's search box and scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Typical magnitude (sets the finite-difference step).
    pub scale: f64,
}

/// What a fit found.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// Fitted parameters.
    pub params: Vec<f64>,
    /// Sum of squared residuals at the fit.
    pub sse: f64,
    /// Number of residuals.
    pub n: usize,
    /// Standard error of each parameter (from s^2 (J^T J)^-1), before any
    /// inflation for autocorrelation; `None` when J^T J is singular.
    pub standard_errors: Option<Vec<f64>>,
}

const MAX_ITERATIONS: usize = 40;

/// Minimises the squared norm of `residuals(params, out)` from `initial` within `bounds`.
pub fn least_squares(residuals: impl Fn(&[f64], &mut Vec<f64>), initial: &[f64], bounds: &[Bound]) -> Fit {
    let clamp = |p: &mut [f64]| {
        for (v, b) in p.iter_mut().zip(bounds) {
            *v = v.clamp(b.min, b.max);
        }
    };
    let mut params = initial.to_vec();
    clamp(&mut params);
    let (mut r, mut trial) = (Vec::new(), Vec::new());
    residuals(&params, &mut r);
    let mut sse = sum_sq(&r);
    let mut lambda = 1e-3;
    let mut jacobian = DMatrix::<f64>::zeros(r.len(), params.len());
    for _ in 0..MAX_ITERATIONS {
        fill_jacobian(&residuals, &params, &r, bounds, &mut jacobian, &mut trial);
        let jtj = jacobian.transpose() * &jacobian;
        let jtr = jacobian.transpose() * DVector::from_column_slice(&r);
        let mut improved = false;
        for _ in 0..10 {
            let mut damped = jtj.clone();
            for i in 0..params.len() {
                damped[(i, i)] += lambda * jtj[(i, i)].max(1e-300);
            }
            let Some(step) = damped.lu().solve(&(-&jtr)) else { break };
            let mut candidate: Vec<f64> = params.iter().zip(step.iter()).map(|(p, s)| p + s).collect();
            clamp(&mut candidate);
            residuals(&candidate, &mut trial);
            let trial_sse = sum_sq(&trial);
            if trial_sse.is_finite() && trial_sse < sse {
                let relative = (sse - trial_sse) / sse.max(1e-300);
                params = candidate;
                std::mem::swap(&mut r, &mut trial);
                sse = trial_sse;
                lambda = (lambda * 0.3).max(1e-9);
                improved = relative > 1e-10;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    fill_jacobian(&residuals, &params, &r, bounds, &mut jacobian, &mut trial);
    let dof = (r.len().saturating_sub(params.len())).max(1) as f64;
    let jtj = jacobian.transpose() * &jacobian;
    let standard_errors =
        jtj.try_inverse().map(|inv| (0..params.len()).map(|i| (inv[(i, i)].max(0.0) * sse / dof).sqrt()).collect());
    Fit { params, sse, n: r.len(), standard_errors }
}

fn fill_jacobian(
    residuals: &impl Fn(&[f64], &mut Vec<f64>),
    params: &[f64],
    r: &[f64],
    bounds: &[Bound],
    jacobian: &mut DMatrix<f64>,
    scratch: &mut Vec<f64>,
) {
    let mut shifted = params.to_vec();
    for j in 0..params.len() {
        let b = bounds[j];
        let mut h = 1e-4 * b.scale.max(params[j].abs());
        if params[j] + h > b.max {
            h = -h;
        }
        shifted[j] = params[j] + h;
        residuals(&shifted, scratch);
        for (i, (a, b)) in scratch.iter().zip(r).enumerate() {
            jacobian[(i, j)] = (a - b) / h;
        }
        shifted[j] = params[j];
    }
}

fn sum_sq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential_and_respects_bounds() {
        let xs: Vec<f64> = (0..50).map(|k| k as f64 * 0.1).collect();
        let model = |p: &[f64], out: &mut Vec<f64>| {
            out.clear();
            out.extend(xs.iter().map(|x| p[0] * (-p[1] * x).exp() - 2.0 * (-0.7 * x).exp()));
        };
        let bounds = [Bound { min: 0.0, max: 10.0, scale: 1.0 }, Bound { min: 0.0, max: 5.0, scale: 1.0 }];
        let fit = least_squares(model, &[1.0, 0.1], &bounds);
        assert!((fit.params[0] - 2.0).abs() < 1e-6 && (fit.params[1] - 0.7).abs() < 1e-6, "{fit:?}");
        let tight = [Bound { min: 0.0, max: 1.5, scale: 1.0 }, bounds[1]];
        let fit = least_squares(model, &[1.0, 0.1], &tight);
        assert!(fit.params[0] <= 1.5);
    }
}
