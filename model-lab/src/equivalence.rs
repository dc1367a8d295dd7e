//! Which candidates explain the flown envelope the same way. Two candidates
//! are equivalent when the force corrections they fitted are
//! indistinguishable over the samples flown: they differ by less than the
//! noise floor (RMS), or they are correlated above [`MIN_CORRELATION`]. A
//! ground effect whose ratio barely changes over the heights flown is then
//! equivalent to a mass or thrust-scale error, and the simpler, vehicle-level
//! explanation is the one named: fix the vehicle, then hunt for effects.

use nalgebra::Vector3;

use sim_plant::effects::Effect;

use crate::derivatives::Differentiated;
use crate::evaluate::{residuals_at, thin};
use crate::model_file::Model;
use crate::model_forces::{ModelForces, Trial};

/// Corrections correlated above this are the same explanation.
pub const MIN_CORRELATION: f64 = 0.95;

/// Most samples the corrections are compared over (evenly spread).
pub const MAX_COMPARED_SAMPLES: usize = 4000;

/// Effects that say the vehicle itself is described wrongly (its mass, its
/// thrust map), not that a physical effect is missing.
pub const VEHICLE_LEVEL: [&str; 3] = ["mass-offset", "thrust-map", "thrust-curve"];

/// Whether `effect` is a vehicle-level error ([`VEHICLE_LEVEL`]).
pub fn is_vehicle_level(effect: &str) -> bool {
    VEHICLE_LEVEL.contains(&effect)
}

/// The samples corrections are compared over.
pub fn compared_samples(data: &Differentiated) -> Vec<usize> {
    thin(&(0..data.samples.len()).collect::<Vec<_>>(), MAX_COMPARED_SAMPLES)
}

/// The force a candidate adds at `indices`, N, as a flat x, y, z series: the
/// base model's residual less the residual with the candidate's `trial`.
pub fn correction(
    model: &Model,
    data: &Differentiated,
    trial: &Trial,
    base: &[Vector3<f64>],
    indices: &[usize],
) -> Vec<f64> {
    let with = residuals_at(&ModelForces::trying(model, trial), data, indices);
    base.iter().zip(with).flat_map(|(b, w)| [b.x - w.x, b.y - w.y, b.z - w.z]).collect()
}

/// How alike two corrections (flat x, y, z series) are: the RMS of their
/// difference as a vector, N (as the noise floor is), and the correlation of
/// how they vary over the flight, each axis about its own mean (0 when
/// either does not vary). A constant push and one that swings by a quarter
/// are not alike, however much both point up.
pub fn likeness(a: &[f64], b: &[f64]) -> (f64, f64) {
    let samples = (a.len().min(b.len()) / 3).max(1) as f64;
    let rms_difference = (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / samples).sqrt();
    let axis_mean = |v: &[f64], axis: usize| v.iter().skip(axis).step_by(3).sum::<f64>() / samples;
    let means = |v: &[f64]| [axis_mean(v, 0), axis_mean(v, 1), axis_mean(v, 2)];
    let (mean_a, mean_b) = (means(a), means(b));
    let (mut cov, mut var_a, mut var_b) = (0.0, 0.0, 0.0);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let (dx, dy) = (x - mean_a[i % 3], y - mean_b[i % 3]);
        cov += dx * dy;
        var_a += dx * dx;
        var_b += dy * dy;
    }
    let correlation = if var_a > 0.0 && var_b > 0.0 { cov / (var_a * var_b).sqrt() } else { 0.0 };
    (rms_difference, correlation)
}

/// Rotor heights, in rotor radii, above which every ground-effect law of
/// the library gives under 2 % (Cheeseman-Bennett's 1 / (1 - 1 / (16 Z^2))
/// is 1.001 at 8): no ground effect acts there.
pub const GROUND_EFFECT_GONE_RADII: f64 = 8.0;

/// A fitted ground effect that still gives at least this share of its excess
/// thrust at the greatest height flown, above [`GROUND_EFFECT_GONE_RADII`],
/// does not fade with height: it is a thrust scale.
pub const MIN_EXCESS_KEPT_ALOFT: f64 = 0.25;

/// What makes a fitted ground effect a thrust scale in disguise: its excess
/// ratio at the lowest and at the greatest rotor height flown, and that
/// height, m. `None` for other effects, for a ground effect that fades, and
/// when the flights never rose above [`GROUND_EFFECT_GONE_RADII`] (then the
/// data cannot tell).
pub fn ground_effect_as_thrust_scale(effect: &Effect, model: &Model, data: &Differentiated) -> Option<(f64, f64, f64)> {
    let Effect::GroundEffect(ground) = effect else { return None };
    let forces = model.force_model_with(&[]);
    let (lowest, highest) = data
        .samples
        .iter()
        .flat_map(|s| forces.rotor_heights_m(&crate::residual::flight_state(s)))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| (lo.min(h), hi.max(h)));
    let radius = model.vehicle.geometry.rotor_radius_m;
    if highest / radius < GROUND_EFFECT_GONE_RADII {
        return None;
    }
    let excess = |h: f64| ground.thrust_ratio(h / radius) - 1.0;
    let (low, high) = (excess(lowest), excess(highest));
    (low > 0.0 && high >= MIN_EXCESS_KEPT_ALOFT * low).then_some((low, high, highest))
}

/// Whether corrections that are `likeness` apart are the same explanation
/// over data with `noise_floor_n` (N).
pub fn indistinguishable((rms_difference, correlation): (f64, f64), noise_floor_n: f64) -> bool {
    rms_difference < noise_floor_n || correlation > MIN_CORRELATION
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_push_and_a_flat_ratio_are_one_explanation_a_height_law_is_not() {
        let heights: Vec<f64> = (0..100).map(|i| 0.05 + 0.001 * f64::from(i)).collect();
        let weight = 0.27;
        // z only, as x, y, z triples.
        let series = |f: &dyn Fn(f64) -> f64| heights.iter().flat_map(|&h| [0.0, 0.0, f(h)]).collect::<Vec<_>>();
        let mass_offset = series(&|_| 0.034);
        let flat_ratio = series(&|h| (0.127 - 0.0035 * h) * weight);
        let height_law = series(&|h| weight * 0.2 * (0.05 / h).powi(2));
        assert!(indistinguishable(likeness(&mass_offset, &flat_ratio), 0.005));
        assert!(!indistinguishable(likeness(&mass_offset, &height_law), 0.005));
        // Both up, one swinging +-25 % about the other: told apart (the axes'
        // own means are removed before correlating).
        let swinging = series(&|h| 0.034 * (1.0 + 0.25 * (h * 200.0).sin()));
        let (difference, correlation) = likeness(&mass_offset, &swinging);
        assert!(correlation.abs() < 0.5 && !indistinguishable((difference, correlation), 0.005), "{correlation}");
        // The difference is a vector RMS: 0.008 N along z differs by 0.008 N.
        let (difference, _) = likeness(&series(&|_| 0.0), &series(&|_| 0.008));
        assert!((difference - 0.008).abs() < 1e-12, "{difference}");
        let (_, correlation) = likeness(&height_law, &series(&|h| 2.0 * weight * 0.2 * (0.05 / h).powi(2)));
        assert!(correlation > 0.999, "one shape at two sizes correlates: {correlation}");
        assert!(is_vehicle_level("mass-offset") && !is_vehicle_level("ground-effect"));
    }

    #[test]
    fn a_ground_effect_still_pushing_half_a_metre_up_is_a_thrust_scale_and_one_that_fades_is_not() {
        let vehicle = vehicle::VehicleParams::thesis();
        let model = Model { source: "m.toml".into(), vehicle, floor_z_m: 0.0, effects: vec![] };
        let heights = |top: f64| Differentiated {
            samples: (0..50)
                .map(|i| crate::test_files::still_sample(0.0, 0.03 + (top - 0.03) * f64::from(i) / 49.0))
                .collect(),
            ..Differentiated::default()
        };
        let linear =
            |slope, intercept| Effect::GroundEffect(sim_plant::effects::GroundEffect::Linear { slope, intercept });
        // As on a real log with the wrong vehicle: 12 % at the floor, still 4 % at 0.5 m.
        let (low, high, height) =
            ground_effect_as_thrust_scale(&linear(-0.0035, 1.127), &model, &heights(0.5)).unwrap();
        assert!(low > 0.11 && high > 0.04 && (height - 0.505).abs() < 1e-9, "{low} {high} {height}");
        // The thesis's law is gone by 7 cm: a ground effect.
        assert_eq!(ground_effect_as_thrust_scale(&linear(-0.0623, 1.1868), &model, &heights(0.5)), None);
        // Flights that stay low cannot tell.
        assert_eq!(ground_effect_as_thrust_scale(&linear(-0.0035, 1.127), &model, &heights(0.1)), None);
    }
}
