//! The candidate library: every effect and form of `sim_plant::effects`
//! but `push` (a test disturbance on a schedule of simulated time, not a
//! property of the vehicle, so no fit candidate; model files refuse it), the
//! ground effect's `two-rotor` form (Cheeseman-Bennett's function with the
//! thesis's constant, fitted once as `cheeseman-bennett`) and its
//! `exponential` form (left out so the tests can check what the lab says of a
//! law it does not know), with the parameters the lab fits, their starting
//! values and bounds, and the reasons a candidate cannot be informed by the
//! data at hand.
//!
//! The `downwash` is one candidate per neighbour of the logs (`downwash from
//! cf1`, ...), fitted on that neighbour's wake alone: its coefficient, and
//! its spread where the data tell the two apart. The push is `c / b^2` times
//! the wake's Gaussian profile, `b` growing with the spread: a neighbour held
//! at one spot above gives only the product, while its approach (the
//! profile across the wake) or several heights (the radius's growth) give
//! both. So the spread falls back to the round jet's value
//! ([`Downwash::with_coefficient`]) when the fit on all data cannot
//! determine it ([`Param::fallback`]); the core radius stays at its default.

use serde_json::{Map, Value};
use sim_plant::effects::{Downwash, Effect};

use crate::fit::Bound;
use crate::model_forces::{DownwashFrom, Trial};
use crate::neighbours::Neighbour;

/// One fitted parameter: a TOML key of the effect (and an index for arrays).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// The effect's TOML key.
    pub key: &'static str,
    /// Index into an array-valued key.
    pub index: Option<usize>,
    /// Starting value.
    pub initial: f64,
    /// Search box and scale.
    pub bound: Bound,
    /// Whether reaching the box's lower, upper edge means the fit wanted more
    /// than a plausible effect gives (an edge that means "no effect", such as
    /// a drag coefficient of 0, is not such a limit).
    pub implausible_edges: [bool; 2],
    /// The value it is fixed at instead, when the fit on all data cannot
    /// determine it (its standard error above [`MAX_RELATIVE_ERROR`] of its
    /// value); `None`: always fitted.
    pub fallback: Option<f64>,
}

/// A parameter with a [`Param::fallback`] is fitted only when the data
/// determine it to this fraction of its value (one standard error).
pub const MAX_RELATIVE_ERROR: f64 = 0.25;

/// A candidate effect and form.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Effect id.
    pub effect: &'static str,
    /// Form, for effects that have several.
    pub form: Option<&'static str>,
    /// The fitted parameters.
    pub params: Vec<Param>,
    /// Fixed parameters written alongside (key, value).
    pub fixed: Vec<(&'static str, Value)>,
    /// Why the data cannot inform it, when it cannot.
    pub skipped: Option<String>,
    /// The neighbour whose downwash it is (downwash candidates only).
    pub neighbour: Option<Neighbour>,
}

/// What the data offers about one neighbour, for the downwash candidates.
#[derive(Debug, Clone, PartialEq)]
pub struct NeighbourTraits {
    /// The neighbour.
    pub neighbour: Neighbour,
    /// Samples at which it flew above the vehicle within [`WAKE_RADII`] wake radii.
    pub samples_in_wake: usize,
}

/// How many wake radii from the wake's axis a neighbour above still counts
/// as blowing on the vehicle (the Gaussian profile is down to e^-9 there).
pub const WAKE_RADII: f64 = 3.0;

/// What the data offers, for starting values and skip reasons.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DataTraits {
    /// Every sample has a battery voltage.
    pub has_vbat: bool,
    /// Mean battery voltage, V (when logged).
    pub mean_vbat: f64,
    /// Spread of the battery voltage (1st to 99th percentile), V.
    pub vbat_range_v: f64,
    /// 99th percentile of horizontal speed, m/s.
    pub horizontal_speed_p99: f64,
    /// Highest centre-of-mass height above the floor, m.
    pub max_height_m: f64,
    /// Lowest height above the floor seen in flight, m.
    pub min_height_m: f64,
    /// The floor, m, world z.
    pub floor_z_m: f64,
    /// Rotor radius, m.
    pub rotor_radius_m: f64,
    /// Mean motor PWM over the samples, counts.
    pub mean_pwm: f64,
    /// The model's thrust per motor at `mean_pwm`, N.
    pub thrust_at_mean_pwm_n: f64,
}

/// a of a thrust curve T = a u that gives the model's thrust at the mean
/// PWM and battery voltage flown (u = PWM / 65535 V), N/V.
fn thrust_curve_start(data: &DataTraits) -> f64 {
    let u = data.mean_pwm / vehicle::PWM_MAX * data.mean_vbat;
    if u > 0.0 {
        (data.thrust_at_mean_pwm_n / u).clamp(0.0, 0.3)
    } else {
        0.01
    }
}

/// Least battery-voltage spread that lets battery sag be fitted, V.
pub const MIN_VBAT_RANGE_V: f64 = 0.1;

const fn bound(min: f64, max: f64, scale: f64) -> Bound {
    Bound { min, max, scale }
}

fn param(key: &'static str, initial: f64, bound: Bound) -> Param {
    Param { key, index: None, initial, bound, implausible_edges: [true, true], fallback: None }
}

/// A parameter whose lower (`[false, true]`) or upper edge means "no effect".
fn param_with(key: &'static str, initial: f64, bound: Bound, implausible_edges: [bool; 2]) -> Param {
    Param { implausible_edges, ..param(key, initial, bound) }
}

fn per_axis(key: &'static str, initial: f64, b: Bound) -> Vec<Param> {
    (0..3).map(|i| Param { index: Some(i), ..param_with(key, initial, b, [false, true]) }).collect()
}

/// Every candidate of the library, for `data` with `neighbours`, skipping
/// the effects in `present` (id and form, as the model has them): the same
/// form is skipped, another form of a present effect stays, as its
/// replacement.
pub fn library(data: &DataTraits, neighbours: &[NeighbourTraits], present: &[(&str, Option<&str>)]) -> Vec<Candidate> {
    let lateral = (data.horizontal_speed_p99 < 0.2)
        .then(|| format!("no lateral motion (99 % of horizontal speeds below {:.2} m/s)", data.horizontal_speed_p99));
    let near_floor = (data.min_height_m > 6.0 * data.rotor_radius_m)
        .then(|| format!("the flights never come near the floor (lowest {:.2} m)", data.min_height_m));
    let no_vbat = if !data.has_vbat {
        Some("the logs have no vbat column".to_string())
    } else if data.vbat_range_v < MIN_VBAT_RANGE_V {
        Some(format!(
            "the battery voltage barely varies ({:.3} V from 1st to 99th percentile): sag cannot be told from a thrust scale",
            data.vbat_range_v
        ))
    } else {
        None
    };
    let ground =
        |form, params| Candidate { form: Some(form), params, skipped: near_floor.clone(), ..of("ground-effect") };
    let drag = |form, scale| Candidate {
        form: Some(form),
        params: per_axis("coefficients", 0.0, bound(0.0, 10.0, scale)),
        skipped: lateral.clone(),
        ..of("drag")
    };
    let ceiling_start = data.floor_z_m + data.max_height_m + 0.2;
    let mut all = vec![
        // Neutral starts: a barely-there effect (1 % more thrust at the floor,
        // none from 10 rotor radii up), not any plant's values. At exactly no
        // effect the clipped ratio would be flat and the fit could not move.
        ground(
            "linear",
            vec![param("slope", -1e-3, bound(-1.0, -1e-4, 0.05)), param("intercept", 1.01, bound(1.0, 2.0, 0.1))],
        ),
        // 1 / (1 - R^2 / (c Z^2)): 1.5 % at Z = R. The thesis's `two-rotor`
        // form is this function too (c = 26.4), so the lab fits c once.
        ground("cheeseman-bennett", vec![param("coefficient", 64.0, bound(4.5, 1e4, 10.0))]),
        Candidate {
            params: vec![
                param(
                    "ceiling_z_m",
                    ceiling_start,
                    bound(data.floor_z_m + data.max_height_m, ceiling_start + 5.0, 0.3),
                ),
                param_with("coefficient", 1e-3, bound(1e-4, 0.249, 0.05), [false, true]),
            ],
            ..of("ceiling-effect")
        },
        drag("linear", 0.02),
        drag("quadratic", 0.02),
        Candidate {
            params: vec![param(
                "reference_voltage_v",
                if data.has_vbat { data.mean_vbat } else { 4.0 },
                bound(2.5, 6.0, 0.5),
            )],
            skipped: no_vbat,
            ..of("battery-sag")
        },
        Candidate {
            params: vec![param_with("time_constant_s", 5e-3, bound(1e-3, 0.5, 0.02), [false, true])],
            ..of("motor-lag")
        },
        Candidate { params: vec![param("mass_kg", 0.0, bound(-0.02, 0.05, 0.005))], ..of("mass-offset") },
        Candidate {
            // Neutral start: the same thrust as the model's line at the mean
            // PWM and voltage flown, no curvature.
            params: vec![
                param("linear_n_per_v", thrust_curve_start(data), bound(0.0, 0.3, 0.01)),
                param("quadratic_n_per_v2", 0.0, bound(-0.05, 0.1, 0.002)),
            ],
            skipped: (!data.has_vbat).then(|| "the logs have no vbat column (the curve is in PWM and voltage)".into()),
            ..of("thrust-curve")
        },
        Candidate {
            params: vec![
                param("scale_error", 0.0, bound(-0.5, 0.5, 0.05)),
                param("offset_error_n", 0.0, bound(-0.05, 0.05, 0.005)),
            ],
            ..of("thrust-map")
        },
    ];
    all.extend(downwash_candidates(neighbours));
    for c in &mut all {
        if present.contains(&(c.effect, c.form)) {
            c.skipped = Some("the model already has this effect".to_string());
        }
    }
    all
}

/// A one-form candidate of `effect` with no parameters yet, fixed values,
/// skip reason or neighbour.
fn of(effect: &'static str) -> Candidate {
    Candidate { effect, form: None, params: vec![], fixed: vec![], skipped: None, neighbour: None }
}

/// One downwash candidate per neighbour (skipped for a neighbour never in the
/// wake above the vehicle), or one skipped candidate when the logs have none.
/// The fit starts from no effect (a coefficient of 0, where the push is
/// already linear in it) and twice the round jet's spread.
fn downwash_candidates(neighbours: &[NeighbourTraits]) -> Vec<Candidate> {
    let round_jet = Downwash::with_coefficient(0.0);
    let downwash = Candidate {
        params: vec![
            param_with("coefficient", 0.0, bound(0.0, 1.0, 0.05), [false, true]),
            // Twice the round jet's, so a spread found is found, not kept.
            Param {
                fallback: Some(round_jet.spread),
                ..param("spread", 2.0 * round_jet.spread, bound(0.02, 1.0, 0.05))
            },
        ],
        fixed: vec![("core_radius_m", round_jet.core_radius_m.into())],
        ..of("downwash")
    };
    if neighbours.is_empty() {
        let reason = "the logs hold no other vehicle (a CSV log, or a recording of one vehicle): no neighbour's \
                      position and thrust to evaluate a wake from";
        return vec![Candidate { skipped: Some(reason.into()), ..downwash }];
    }
    neighbours
        .iter()
        .map(|n| Candidate {
            skipped: (n.samples_in_wake == 0)
                .then(|| format!("{} never flies above the vehicle within {WAKE_RADII} wake radii", n.neighbour.name)),
            neighbour: Some(n.neighbour.clone()),
            ..downwash.clone()
        })
        .collect()
}

/// An effect's display name: `effect/form`, or `effect` for one-form effects.
pub fn effect_name(effect: &str, form: Option<&str>) -> String {
    match form {
        Some(form) => format!("{effect}/{form}"),
        None => effect.to_string(),
    }
}

/// A candidate's display name: [`effect_name`], and `from <neighbour>` for a
/// neighbour's downwash (`downwash from cf1`).
pub fn candidate_name(effect: &str, form: Option<&str>, neighbour: Option<&str>) -> String {
    match neighbour {
        Some(neighbour) => format!("{} from {neighbour}", effect_name(effect, form)),
        None => effect_name(effect, form),
    }
}

impl Candidate {
    /// The candidate's name: `effect/form`, `effect` or `downwash from cf1`.
    pub fn name(&self) -> String {
        candidate_name(self.effect, self.form, self.neighbour.as_ref().map(|n| n.name.as_str()))
    }

    /// The effect with parameters `values`, with the neighbour its downwash
    /// comes from (every neighbour for other effects).
    pub fn trial(&self, values: &[f64]) -> Option<Trial> {
        let downwash_from = self.neighbour.as_ref().map_or(DownwashFrom::Every, |n| DownwashFrom::Neighbour(n.index));
        Some(Trial { effect: self.effect(values)?, downwash_from })
    }

    /// Starting values.
    pub fn initial(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.initial).collect()
    }

    /// Bounds.
    pub fn bounds(&self) -> Vec<Bound> {
        self.params.iter().map(|p| p.bound).collect()
    }

    /// The parameters of `values` that sit on an implausible edge of their box, by key.
    pub fn at_implausible_edge(&self, values: &[f64]) -> Vec<String> {
        self.params
            .iter()
            .zip(values)
            .filter(|(p, v)| {
                let tolerance = 1e-6 * p.bound.scale;
                (p.implausible_edges[0] && **v <= p.bound.min + tolerance)
                    || (p.implausible_edges[1] && **v >= p.bound.max - tolerance)
            })
            .map(|(p, _)| p.index.map_or(p.key.to_string(), |i| format!("{}[{i}]", p.key)))
            .collect()
    }

    /// The parameters as the effect's TOML keys, fixed ones too: numbers,
    /// or arrays for per-axis keys.
    pub fn params_json(&self, values: &[f64]) -> Map<String, Value> {
        let mut map = self.fitted_json(values);
        for (key, value) in &self.fixed {
            map.insert((*key).to_string(), value.clone());
        }
        map
    }

    /// `values` (one per fitted parameter, e.g. their standard errors) by the
    /// fitted parameters' TOML keys: numbers, or arrays for per-axis keys.
    pub fn fitted_json(&self, values: &[f64]) -> Map<String, Value> {
        let mut map = Map::new();
        for (p, v) in self.params.iter().zip(values) {
            match p.index {
                None => {
                    map.insert(p.key.to_string(), Value::from(*v));
                }
                Some(i) => {
                    let entry = map.entry(p.key.to_string()).or_insert_with(|| Value::Array(vec![]));
                    if let Value::Array(items) = entry {
                        items.resize(i + 1, Value::from(0.0));
                        items[i] = Value::from(*v);
                    }
                }
            }
        }
        map
    }

    /// The candidate with the parameters at `undetermined` (indices into
    /// `params`, each with a [`Param::fallback`]) fixed at their fallback.
    pub fn fixing(&self, undetermined: &[usize]) -> Candidate {
        let mut fixed = self.fixed.clone();
        let mut params = Vec::new();
        for (i, p) in self.params.iter().enumerate() {
            match p.fallback.filter(|_| undetermined.contains(&i)) {
                Some(value) => fixed.push((p.key, value.into())),
                None => params.push(*p),
            }
        }
        Candidate { params, fixed, ..self.clone() }
    }

    /// The effect with parameters `values`, built through the same
    /// deserializer that reads plant and model files.
    pub fn effect(&self, values: &[f64]) -> Option<Effect> {
        let mut table = self.params_json(values);
        table.insert("id".into(), Value::from(self.effect));
        if let Some(form) = self.form {
            table.insert("form".into(), Value::from(form));
        }
        serde_json::from_value(Value::Object(table)).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traits() -> DataTraits {
        DataTraits {
            has_vbat: false,
            mean_vbat: 0.0,
            vbat_range_v: 0.0,
            horizontal_speed_p99: 0.05,
            max_height_m: 1.0,
            min_height_m: 0.0,
            floor_z_m: 0.0,
            rotor_radius_m: 0.0225,
            mean_pwm: 40000.0,
            thrust_at_mean_pwm_n: 0.08,
        }
    }

    #[test]
    fn every_candidate_builds_its_effect_and_skips_say_why() {
        let all = library(&traits(), &[], &[("motor-lag", None), ("ground-effect", Some("linear"))]);
        assert_eq!(all.len(), 11);
        for c in &all {
            assert!(c.effect(&c.initial()).is_some(), "{} does not build", c.name());
        }
        let skipped = |name: &str| all.iter().find(|c| c.name() == name).unwrap().skipped.clone();
        assert!(skipped("battery-sag").unwrap().contains("vbat"));
        assert!(skipped("thrust-curve").unwrap().contains("vbat"));
        assert!(skipped("drag/linear").unwrap().contains("lateral"));
        assert!(skipped("motor-lag").unwrap().contains("already"));
        assert!(skipped("ground-effect/linear").unwrap().contains("already"));
        assert_eq!(skipped("ground-effect/cheeseman-bennett"), None, "another form stays, as a replacement");
        assert!(skipped("downwash").unwrap().contains("no other vehicle"));
    }

    #[test]
    fn each_neighbour_is_a_downwash_candidate_of_its_own_and_one_never_above_is_skipped() {
        let neighbour = |index: usize, samples_in_wake| NeighbourTraits {
            neighbour: Neighbour { index, name: format!("cf{}", index + 1) },
            samples_in_wake,
        };
        let all = library(&traits(), &[neighbour(0, 500), neighbour(1, 0)], &[]);
        let downwash: Vec<&Candidate> = all.iter().filter(|c| c.effect == "downwash").collect();
        let names: Vec<String> = downwash.iter().map(|c| c.name()).collect();
        assert_eq!(names, ["downwash from cf1", "downwash from cf2"]);
        assert_eq!(downwash[0].skipped, None);
        assert!(downwash[1].skipped.as_deref().unwrap().contains("cf2 never flies above"), "{:?}", downwash[1]);
        let trial = downwash[0].trial(&[0.4, 0.2]).unwrap();
        assert_eq!(trial.downwash_from, DownwashFrom::Neighbour(0));
        assert_eq!(trial.effect, Effect::Downwash(Downwash { spread: 0.2, ..Downwash::with_coefficient(0.4) }));
        let undetermined = downwash[0].fixing(&[1]);
        assert_eq!(undetermined.params.len(), 1, "the coefficient alone");
        let trial = undetermined.trial(&[0.4]).unwrap();
        assert_eq!(trial.effect, Effect::Downwash(Downwash::with_coefficient(0.4)), "the round jet's spread and core");
        assert_eq!(undetermined.fitted_json(&[0.01]).len(), 1, "uncertainty of the fitted parameter only");
        let present = library(&traits(), &[neighbour(0, 500)], &[("downwash", None)]);
        let skipped = present.iter().find(|c| c.effect == "downwash").unwrap().skipped.clone();
        assert!(skipped.unwrap().contains("already"), "the model has it: from every neighbour");
    }
}
