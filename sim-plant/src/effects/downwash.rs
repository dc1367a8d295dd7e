//! `downwash`: a vehicle flying above another blows its rotor wake down on
//! it; the wake's dynamic pressure on the lower rotors pushes the lower
//! vehicle down. An interaction effect: the force on a vehicle depends on a
//! neighbour's position and thrust, so the fleet simulator
//! ([`crate::fleet`]) and the model lab evaluate it with both vehicles'
//! states, and a lone vehicle's [`crate::forces::ForceModel`] ignores it.
//!
//! The wake is a round momentum jet (the law every downwash model starts
//! from): its momentum flux is the source's thrust `T`, its dynamic-pressure
//! profile is Gaussian, `q(r) = q0 exp(-r^2 / b^2)`, and its radius grows
//! linearly with the distance below the source, `b = b0 + s dz`. Momentum
//! conservation, `integral of 2 q over the plane = T`, gives `2 q0 pi b^2 =
//! T`. The lower vehicle's rotor discs (area `A`) stop a fraction `c` of the
//! jet's momentum where they sit:
//!
//! `F_z = -c T (A / (pi b^2)) exp(-r^2 / b^2) (1 - exp(-dz / b0))`,
//!
//! the last factor letting the wake form over the first core radius below
//! the source (no force side by side). `r` is the horizontal distance
//! between the two centres, `dz` the height of the source above the
//! receiver; none when the source is not above.

use nalgebra::Vector3;
use serde::Deserialize;

/// The wake of a neighbour above pushing a vehicle down.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Downwash {
    /// `c`: the fraction of the wake's momentum the receiver's rotor discs
    /// stop, dimensionless (0 to 1; about 0.5 for a Crazyflie under another).
    pub coefficient: f64,
    /// `s`: how fast the wake's radius grows below the source, m per m of
    /// height (a round turbulent jet's 0.1 to 0.25).
    #[serde(default = "default_spread")]
    pub spread: f64,
    /// `b0`: the wake's radius right under the source, m (the reach of its
    /// rotors from the centre: about 0.05 m for a Crazyflie).
    #[serde(default = "default_core_radius_m")]
    pub core_radius_m: f64,
}

fn default_spread() -> f64 {
    0.15
}

fn default_core_radius_m() -> f64 {
    0.05
}

impl Downwash {
    /// A Crazyflie under another's wake: the defaults with this coefficient.
    pub fn with_coefficient(coefficient: f64) -> Self {
        Self { coefficient, spread: default_spread(), core_radius_m: default_core_radius_m() }
    }

    /// The force on a receiver at `receiver` (m, world ENU) whose rotor discs
    /// sweep `receiver_disc_area_m2` (m², all rotors), from a source at
    /// `source` (m, world ENU) producing `source_thrust_n` (N, collective),
    /// N, world ENU: straight down, or zero when the source is not above.
    pub fn force_world(
        &self,
        receiver: &Vector3<f64>,
        source: &Vector3<f64>,
        source_thrust_n: f64,
        receiver_disc_area_m2: f64,
    ) -> Vector3<f64> {
        let dz = source.z - receiver.z;
        if dz <= 0.0 || source_thrust_n <= 0.0 {
            return Vector3::zeros();
        }
        let r2 = (source.xy() - receiver.xy()).norm_squared();
        let b = self.core_radius_m + self.spread * dz;
        let onset = 1.0 - (-dz / self.core_radius_m).exp();
        let push = self.coefficient
            * source_thrust_n
            * (receiver_disc_area_m2 / (std::f64::consts::PI * b * b))
            * (-r2 / (b * b)).exp()
            * onset;
        Vector3::new(0.0, 0.0, -push)
    }

    pub(crate) fn checks(&self) -> Vec<(&'static str, f64, bool)> {
        vec![
            ("coefficient", self.coefficient, (0.0..=1.0).contains(&self.coefficient)),
            ("spread", self.spread, self.spread > 0.0 && self.spread <= 1.0),
            ("core_radius_m", self.core_radius_m, self.core_radius_m > 0.0 && self.core_radius_m <= 0.5),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const AREA_M2: f64 = 4.0 * std::f64::consts::PI * 0.023 * 0.023;

    fn at(x: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, 0.0, z)
    }

    #[test]
    fn only_a_source_above_pushes_and_only_down() {
        let d = Downwash::with_coefficient(0.5);
        let below = d.force_world(&at(0.0, 0.5), &at(0.0, 0.8), 0.37, AREA_M2);
        assert!(below.z < 0.0 && below.x == 0.0 && below.y == 0.0, "{below}");
        assert_eq!(d.force_world(&at(0.0, 0.8), &at(0.0, 0.5), 0.37, AREA_M2), Vector3::zeros(), "source below");
        assert_eq!(d.force_world(&at(0.0, 0.5), &at(0.3, 0.5), 0.37, AREA_M2), Vector3::zeros(), "side by side");
    }

    #[test]
    fn the_push_fades_sideways_and_with_distance_and_scales_with_thrust_and_coefficient() {
        let d = Downwash::with_coefficient(0.5);
        let push = |x: f64, dz: f64, thrust: f64| -d.force_world(&at(x, 0.5), &at(0.0, 0.5 + dz), thrust, AREA_M2).z;
        assert!(push(0.0, 0.3, 0.37) > push(0.1, 0.3, 0.37));
        assert!(push(0.0, 0.3, 0.37) > push(0.0, 0.6, 0.37));
        assert!((push(0.0, 0.3, 0.74) / push(0.0, 0.3, 0.37) - 2.0).abs() < 1e-12);
        let double = Downwash { coefficient: 1.0, ..d };
        let doubled = -double.force_world(&at(0.0, 0.5), &at(0.0, 0.8), 0.37, AREA_M2).z;
        assert!((doubled / push(0.0, 0.3, 0.37) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_wake_carries_the_sources_momentum() {
        // Integrated over the plane 0.3 m below, the stopped force per unit
        // disc area is c T / (pi b^2) exp(-r^2/b^2): its integral is c T
        // (times the onset factor).
        let d = Downwash::with_coefficient(1.0);
        let (dz, thrust) = (0.3, 0.37);
        let dr = 1e-3;
        let total: f64 = (0..2000)
            .map(|i| {
                let r = (f64::from(i) + 0.5) * dr;
                let per_area = -d.force_world(&at(r, 0.0), &at(0.0, dz), thrust, 1.0).z;
                per_area * 2.0 * std::f64::consts::PI * r * dr
            })
            .sum();
        let onset = 1.0 - (-dz / d.core_radius_m).exp();
        assert!((total / (thrust * onset) - 1.0).abs() < 1e-3, "{total}");
    }

    #[test]
    fn a_crazyflie_0_3_m_under_another_loses_about_a_tenth_of_its_weight() {
        let d = Downwash::with_coefficient(0.5);
        let weight = 0.03812 * 9.81;
        let push = -d.force_world(&at(0.0, 0.5), &at(0.0, 0.8), weight, AREA_M2).z;
        assert!((0.05..0.2).contains(&(push / weight)), "{}", push / weight);
    }
}
