//! `ceiling-effect`: a ceiling close above the rotors starves their inflow;
//! the low pressure between rotor and ceiling pulls the vehicle up.

use serde::Deserialize;

/// Smallest rotor-to-ceiling distance over radius evaluated; closer is held here.
pub const MIN_DISTANCE_OVER_RADIUS: f64 = 0.5;

/// Thrust ratio F/F0 = 1 / (1 - c (R / D)^2) of a rotor at distance D below
/// the ceiling (the image-method form of Cheeseman and Bennett mirrored to a
/// ceiling; c = 1/16 by default).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CeilingEffect {
    /// Ceiling height, m, world z.
    pub ceiling_z_m: f64,
    /// The constant c, dimensionless.
    #[serde(default = "default_coefficient")]
    pub coefficient: f64,
}

fn default_coefficient() -> f64 {
    1.0 / 16.0
}

impl CeilingEffect {
    /// F/F0 for a rotor plane at world height `rotor_z_m` with rotor radius `radius_m`.
    /// Rotors farther than 10 radii below the ceiling feel nothing.
    pub fn thrust_ratio(&self, rotor_z_m: f64, radius_m: f64) -> f64 {
        let d = ((self.ceiling_z_m - rotor_z_m) / radius_m).max(MIN_DISTANCE_OVER_RADIUS);
        if d > 10.0 {
            return 1.0;
        }
        1.0 / (1.0 - self.coefficient / (d * d))
    }

    pub(crate) fn checks(&self) -> Vec<(&'static str, f64, bool)> {
        let max = MIN_DISTANCE_OVER_RADIUS * MIN_DISTANCE_OVER_RADIUS;
        vec![
            ("ceiling_z_m", self.ceiling_z_m, self.ceiling_z_m.is_finite()),
            ("coefficient", self.coefficient, self.coefficient > 0.0 && self.coefficient < max),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratio_grows_near_the_ceiling() {
        let ce = CeilingEffect { ceiling_z_m: 2.0, coefficient: 1.0 / 16.0 };
        // D = 2 R: 1 / (1 - 1/64) = 1.015873.
        assert!((ce.thrust_ratio(2.0 - 0.045, 0.0225) - 64.0 / 63.0).abs() < 1e-12);
        assert_eq!(ce.thrust_ratio(0.5, 0.0225), 1.0);
    }
}
