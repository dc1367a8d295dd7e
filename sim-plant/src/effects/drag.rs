//! `drag`: air moving past the airframe and through the rotors brakes the
//! vehicle, linearly (rotor induced drag) or quadratically (bluff body).

use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

/// Drag force against the air-relative velocity, per body axis (FLU).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "form", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Drag {
    /// F_body = -k v_body: coefficients N per (m/s), body x, y, z.
    Linear {
        /// k per body axis, N s / m.
        coefficients: [f64; 3],
        /// Wind, m/s, world ENU.
        #[serde(default)]
        wind_m_s: [f64; 3],
    },
    /// F_body = -k v_body |v_body| per axis: coefficients N per (m/s)^2.
    Quadratic {
        /// k per body axis, N s^2 / m^2.
        coefficients: [f64; 3],
        /// Wind, m/s, world ENU.
        #[serde(default)]
        wind_m_s: [f64; 3],
    },
}

impl Drag {
    /// The form's name in plant and model files.
    pub fn form(&self) -> &'static str {
        match self {
            Self::Linear { .. } => "linear",
            Self::Quadratic { .. } => "quadratic",
        }
    }

    /// Drag force, N, world ENU, for a vehicle moving at `velocity` (m/s, world) with `attitude`.
    pub fn force_world(&self, velocity: &Vector3<f64>, attitude: &UnitQuaternion<f64>) -> Vector3<f64> {
        let (coefficients, wind) = match self {
            Self::Linear { coefficients, wind_m_s } | Self::Quadratic { coefficients, wind_m_s } => {
                (coefficients, wind_m_s)
            }
        };
        let air = attitude.inverse_transform_vector(&(velocity - Vector3::from(*wind)));
        let k = Vector3::from(*coefficients);
        let body = match self {
            Self::Linear { .. } => -k.component_mul(&air),
            Self::Quadratic { .. } => -k.component_mul(&air.component_mul(&air.abs())),
        };
        attitude.transform_vector(&body)
    }

    pub(crate) fn checks(&self) -> Vec<(&'static str, f64, bool)> {
        let (Self::Linear { coefficients, wind_m_s } | Self::Quadratic { coefficients, wind_m_s }) = self;
        let mut checks: Vec<_> = coefficients.iter().map(|&k| ("coefficients", k, k.is_finite() && k >= 0.0)).collect();
        checks.extend(wind_m_s.iter().map(|&w| ("wind_m_s", w, w.is_finite())));
        checks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_and_quadratic_drag_oppose_the_air_relative_velocity() {
        let level = UnitQuaternion::identity();
        let linear = Drag::Linear { coefficients: [0.01, 0.02, 0.03], wind_m_s: [0.0; 3] };
        let f = linear.force_world(&Vector3::new(2.0, -1.0, 0.5), &level);
        assert!((f - Vector3::new(-0.02, 0.02, -0.015)).norm() < 1e-15);
        let quadratic = Drag::Quadratic { coefficients: [0.01, 0.01, 0.01], wind_m_s: [1.0, 0.0, 0.0] };
        // Air-relative (1, -1, 0): F = -0.01 (1, -1, 0).
        let f = quadratic.force_world(&Vector3::new(2.0, -1.0, 0.0), &level);
        assert!((f - Vector3::new(-0.01, 0.01, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn drag_acts_along_the_body_axes() {
        // Yawed 90 degrees: world x motion is body -y motion.
        let yawed = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let drag = Drag::Linear { coefficients: [0.0, 0.05, 0.0], wind_m_s: [0.0; 3] };
        let f = drag.force_world(&Vector3::new(1.0, 0.0, 0.0), &yawed);
        assert!((f - Vector3::new(-0.05, 0.0, 0.0)).norm() < 1e-12, "{f:?}");
    }
}
