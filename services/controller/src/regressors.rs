//! The MRAC uncertainty models Phi(h) on height above ground h (eqs 4.34, 4.37).

use crate::config::RbfConfig;

/// Which regressor set the MRAC uses.
#[derive(Debug, Clone, PartialEq)]
pub enum Regressors {
    /// Phi = [h, 1]: the thesis's linear ground-effect fit (eq 4.34).
    Linear,
    /// Phi = [exp(-eps^2 (h - c_i)^2) ..., 1]: Gaussians plus a bias (eq 4.37).
    Rbf {
        /// Centres c_i, m above ground.
        centres_m: Vec<f64>,
        /// Width eps, 1/m.
        epsilon: f64,
    },
}

impl Regressors {
    /// The RBF set of a controller file.
    pub fn rbf(config: &RbfConfig) -> Self {
        Self::Rbf { centres_m: config.centres_m.clone(), epsilon: config.epsilon }
    }

    /// How many weights the set needs.
    pub fn len(&self) -> usize {
        match self {
            Self::Linear => 2,
            Self::Rbf { centres_m, .. } => centres_m.len() + 1,
        }
    }

    /// Whether the set is empty (never: every set has a bias).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Writes Phi(h) into `phi` (length [`Regressors::len`]).
    pub fn evaluate(&self, height_m: f64, phi: &mut [f64]) {
        match self {
            Self::Linear => {
                phi[0] = height_m;
                phi[1] = 1.0;
            }
            Self::Rbf { centres_m, epsilon } => {
                for (p, c) in phi.iter_mut().zip(centres_m) {
                    let d = height_m - c;
                    *p = (-epsilon * epsilon * d * d).exp();
                }
                phi[centres_m.len()] = 1.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rbf_regressors_match_eq_4_36() {
        let rbf = Regressors::Rbf { centres_m: vec![0.0, 0.2], epsilon: 6.67 };
        let mut phi = [0.0; 3];
        rbf.evaluate(0.1, &mut phi);
        // exp(-6.67^2 * 0.01) = exp(-0.444889) = 0.640895.
        assert!((phi[0] - 0.640895).abs() < 1e-6 && (phi[1] - phi[0]).abs() < 1e-12 && phi[2] == 1.0);
        let mut lin = [0.0; 2];
        Regressors::Linear.evaluate(0.3, &mut lin);
        assert_eq!(lin, [0.3, 1.0]);
    }
}
