//! `diagnose`: where the model fails, which effect of the library is
//! missing, and the verdict. Every candidate is fitted on training flights
//! and scored on held-out flights (leave one flight out, or interleaved time
//! blocks for a single flight: [`crate::folds`]), so a candidate only wins by
//! predicting data it never saw.

use nalgebra::Vector3;
use serde::Serialize;
use serde_json::{Map, Value};
use sim_plant::effects::Downwash;

use crate::candidates::{
    candidate_name, library, Candidate, DataTraits, NeighbourTraits, MAX_RELATIVE_ERROR, WAKE_RADII,
};
use crate::derivatives::Differentiated;
use crate::equivalence;
use crate::evaluate::{residuals_at, thin};
use crate::fit::least_squares;
use crate::folds::{assign_folds, Fold};
use crate::model_file::Model;
use crate::model_forces::{ModelForces, Trial};
use crate::neighbours::Neighbour;
use crate::regions::{find_regions, BinnedFeature, Region};
use crate::stats::{autocorrelation, effective_n};

/// Tunables of a diagnosis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagnoseOptions {
    /// Most samples a single fit uses (evenly spread), for speed.
    pub max_fit_samples: usize,
    /// Most held-out samples scored per fold (evenly spread), for speed.
    pub max_heldout_samples: usize,
    /// Most folds.
    pub max_folds: usize,
    /// Length of the blocks the held-out improvement is tested over, s.
    pub block_s: f64,
    /// Smallest held-out reduction that counts, percent.
    pub min_reduction_pct: f64,
    /// Smallest z of the blocked improvement test that counts.
    pub min_z: f64,
    /// Penalty per fitted parameter in the ranking, percentage points.
    pub penalty_per_param_pct: f64,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        Self {
            max_fit_samples: 6000,
            max_heldout_samples: 40_000,
            max_folds: 5,
            block_s: 2.0,
            min_reduction_pct: 2.0,
            min_z: 3.0,
            penalty_per_param_pct: 0.5,
        }
    }
}

/// The three verdicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// A candidate effect explains the error on held-out data.
    MissingEffect,
    /// Nothing reduces held-out error beyond noise, and the residual is noise.
    Adequate,
    /// Structure remains that no candidate explains.
    Unexplained,
    /// A plausible candidate removes part of the error but the data is too
    /// thin to be sure: the sentence says what to fly next.
    Inconclusive,
}

/// One scored candidate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ranked {
    /// Effect id.
    pub effect: &'static str,
    /// Form, or null.
    pub form: Option<&'static str>,
    /// The neighbour whose downwash it is, or null.
    pub neighbour: Option<String>,
    /// Parameters fitted on all data, as the effect's TOML keys.
    pub params: Map<String, Value>,
    /// One standard error of each fitted parameter (autocorrelation-inflated);
    /// a parameter of `params` without one was fixed, not fitted.
    pub param_uncertainty: Map<String, Value>,
    /// Held-out force RMSE of the model as it is, N.
    pub heldout_rmse_before: f64,
    /// Held-out force RMSE with the candidate added, N.
    pub heldout_rmse_after: f64,
    /// 100 (1 - after / before).
    pub reduction_pct: f64,
    /// The reduction less the parameter penalty: the ranking key.
    pub score_pct: f64,
    /// z of the held-out improvement over blocks of time.
    pub significance_z: f64,
    /// Parameters that ended on an implausible edge of their search box, or
    /// outside the range where the effect makes sense: the fit wanted more
    /// than a plausible effect of this kind gives.
    pub at_limit: Vec<String>,
    /// Whether it reduces held-out error beyond noise with plausible parameters.
    pub significant: bool,
    /// The effect as fitted on all data, with its neighbour (`None` if its
    /// parameters make none).
    #[serde(skip)]
    pub fitted: Option<Trial>,
}

impl Ranked {
    /// `effect/form`, `effect` or `downwash from cf1`.
    pub fn name(&self) -> String {
        candidate_name(self.effect, self.form, self.neighbour.as_deref())
    }
}

impl Skipped {
    /// `effect/form`, `effect` or `downwash from cf1`.
    pub fn name(&self) -> String {
        candidate_name(self.effect, self.form, self.neighbour.as_deref())
    }
}

/// A candidate the data cannot inform.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    /// Effect id.
    pub effect: &'static str,
    /// Form, or null.
    pub form: Option<&'static str>,
    /// The neighbour whose downwash it would be, or null.
    pub neighbour: Option<String>,
    /// Why.
    pub reason: String,
}

/// The diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnosis {
    /// The verdict.
    pub verdict: Verdict,
    /// One paragraph saying why.
    pub explanation: String,
    /// Regions of the envelope with a significant residual, largest share first.
    pub regions: Vec<Region>,
    /// Candidates by score, best first, except that the simplest of the best
    /// and its equivalents stands first (the one named, and the one `model
    /// add` takes by default).
    pub ranking: Vec<Ranked>,
    /// Significant candidates whose fitted force corrections are
    /// indistinguishable from the best-scoring one's over the flown envelope
    /// ([`crate::equivalence`]) and whose held-out RMSE is as good
    /// ([`EQUIVALENT_RMSE_FRACTION`]): the data cannot tell them apart.
    pub equivalent: Vec<String>,
    /// Candidates not fitted, with the reason.
    pub skipped: Vec<Skipped>,
    /// Held-out force RMSE of the model as it is, N.
    pub heldout_rmse_before: f64,
    /// The RMSE no model can remove (the differentiator's noise), N.
    pub noise_floor_rmse_n: f64,
    /// How the noise floor was estimated.
    pub noise_floor_method: String,
    /// How the data was split for held-out scoring.
    pub validation: String,
    /// Samples scored.
    pub samples: usize,
    /// Binned residuals per feature (for the report's plots).
    #[serde(skip)]
    pub binned: Vec<BinnedFeature>,
}

/// Progress of a diagnosis: fits done out of fits planned.
pub type Progress<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// Diagnoses `model` against the differentiated flights `data`.
pub fn diagnose(model: &Model, data: &Differentiated, options: &DiagnoseOptions, progress: Progress) -> Diagnosis {
    let samples = &data.samples;
    let base = ModelForces::of(model);
    let all: Vec<usize> = (0..samples.len()).collect();
    let base_residuals = residuals_at(&base, data, &all);
    let weight = model.vehicle.weight_n();
    let (binned, regions) = find_regions(samples, &base_residuals, model.floor_z_m, weight);

    let traits = data_traits(model, data);
    let present: Vec<(&str, Option<&str>)> = model.effects.iter().map(|e| (e.id(), e.form())).collect();
    let (fitted, skipped): (Vec<Candidate>, Vec<Candidate>) =
        library(&traits, &neighbour_traits(data), &present).into_iter().partition(|c| c.skipped.is_none());
    let (folds, validation) = assign_folds(data, options.max_folds);
    let blocks: Vec<(usize, i64)> =
        samples.iter().map(|s| (s.flight, (s.time_in_flight_s / options.block_s).floor() as i64)).collect();

    let total_fits = fitted.len() * (folds.len() + 1);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total_fits);
    let context =
        ScoreContext { model, data, options, folds: &folds, blocks: &blocks, base_residuals: &base_residuals };
    // Two threads (this machine's cores), candidates dealt out alternately.
    let (evens, odds): (Vec<&Candidate>, Vec<&Candidate>) = {
        let (a, b): (Vec<_>, Vec<_>) = fitted.iter().enumerate().partition(|(i, _)| i % 2 == 0);
        (a.into_iter().map(|(_, c)| c).collect(), b.into_iter().map(|(_, c)| c).collect())
    };
    let (context, tick) = (&context, &tick);
    let mut ranking: Vec<Ranked> = std::thread::scope(|scope| {
        let other = scope.spawn(move || evens.into_iter().map(|c| context.score(c, tick)).collect::<Vec<_>>());
        let mut out: Vec<Ranked> = odds.into_iter().map(|c| context.score(c, tick)).collect();
        out.extend(other.join().expect("a scoring thread panicked"));
        out
    });
    ranking.sort_by(|a, b| b.score_pct.total_cmp(&a.score_pct));

    let noise_floor = model.force_model_with(&[]).total_mass_kg()
        * data.acceleration_noise_m_s2.iter().map(|s| s * s).sum::<f64>().sqrt();
    let heldout_rmse_before = rms_of(&base_residuals);
    let equivalents =
        name_the_simplest_equivalent(model, data, &base_residuals_all(data, &base), &mut ranking, noise_floor);
    let (verdict, mut explanation) = verdict(&ranking, &regions, heldout_rmse_before, noise_floor);
    if verdict == Verdict::MissingEffect {
        explanation.push_str(&equivalence_sentence(&ranking, &equivalents));
    }
    Diagnosis {
        verdict,
        explanation,
        equivalent: equivalents.names,
        regions,
        ranking,
        skipped: skipped
            .into_iter()
            .map(|c| Skipped {
                effect: c.effect,
                form: c.form,
                neighbour: c.neighbour.map(|n| n.name),
                reason: c.skipped.unwrap_or_default(),
            })
            .collect(),
        heldout_rmse_before,
        noise_floor_rmse_n: noise_floor,
        noise_floor_method: format!(
            "position noise from the scatter about the local quadratic fits ({:.2e}, {:.2e}, {:.2e} m), through the \
             differentiator's own weights to acceleration noise, times the mass",
            data.position_noise_m[0], data.position_noise_m[1], data.position_noise_m[2]
        ),
        validation,
        samples: samples.len(),
        binned,
    }
}

fn rms_of(residuals: &[Vector3<f64>]) -> f64 {
    crate::residual::rms(residuals)
}

struct ScoreContext<'a> {
    model: &'a Model,
    data: &'a Differentiated,
    options: &'a DiagnoseOptions,
    folds: &'a [Fold],
    blocks: &'a [(usize, i64)],
    base_residuals: &'a [Vector3<f64>],
}

impl ScoreContext<'_> {
    /// Fits `candidate` on `indices` and returns its parameters, standard errors and residual autocorrelation.
    fn fit(&self, candidate: &Candidate, indices: &[usize]) -> (Vec<f64>, Option<Vec<f64>>, f64) {
        let train = thin(indices, self.options.max_fit_samples);
        let residual_fn = |theta: &[f64], out: &mut Vec<f64>| {
            out.clear();
            match candidate.trial(theta) {
                Some(trial) => {
                    let forces = ModelForces::trying(self.model, &trial);
                    out.extend(residuals_at(&forces, self.data, &train).iter().flat_map(|r| [r.x, r.y, r.z]));
                }
                None => out.resize(train.len() * 3, 1e6),
            }
        };
        let fit = least_squares(residual_fn, &candidate.initial(), &candidate.bounds());
        let mut scratch = Vec::new();
        residual_fn(&fit.params, &mut scratch);
        let rho = autocorrelation(&scratch, 3);
        (fit.params, fit.standard_errors, rho)
    }

    /// `candidate` with each parameter that has a fallback fixed at it where
    /// the fit on all data cannot determine it: its standard error (inflated)
    /// above [`MAX_RELATIVE_ERROR`] of its value, or none.
    fn determined(&self, candidate: &Candidate) -> Candidate {
        if candidate.params.iter().all(|p| p.fallback.is_none()) {
            return candidate.clone();
        }
        let all: Vec<usize> = (0..self.data.samples.len()).collect();
        let (theta, errors, rho) = self.fit(candidate, &all);
        let errors = self.inflated(errors, rho, theta.len());
        let undetermined: Vec<usize> = (0..theta.len())
            .filter(|&i| {
                let determined = errors[i] <= MAX_RELATIVE_ERROR * theta[i].abs(); // false for NaN
                candidate.params[i].fallback.is_some() && !determined
            })
            .collect();
        candidate.fixing(&undetermined)
    }

    /// Standard errors inflated for the autocorrelation `rho` of the fit's
    /// residuals (NaN for each of `n` parameters when the fit had none).
    fn inflated(&self, errors: Option<Vec<f64>>, rho: f64, n: usize) -> Vec<f64> {
        let fitted = self.options.max_fit_samples.min(self.data.samples.len());
        let inflation = (fitted as f64 / effective_n(fitted, rho)).sqrt();
        errors.map(|e| e.iter().map(|v| v * inflation).collect()).unwrap_or_else(|| vec![f64::NAN; n])
    }

    fn score(&self, candidate: &Candidate, tick: &dyn Fn()) -> Ranked {
        let candidate = &self.determined(candidate);
        let samples = &self.data.samples;
        let (mut scored, mut after_sq) = (Vec::new(), Vec::new());
        for fold in self.folds {
            let (theta, _, _) = self.fit(candidate, &fold.training);
            let heldout = thin(&fold.heldout, self.options.max_heldout_samples);
            let residuals = match candidate.trial(&theta) {
                Some(trial) => residuals_at(&ModelForces::trying(self.model, &trial), self.data, &heldout),
                None => heldout.iter().map(|&i| self.base_residuals[i]).collect(),
            };
            after_sq.extend(residuals.iter().map(|r| r.norm_squared()));
            scored.extend(heldout);
            tick();
        }
        let all: Vec<usize> = (0..samples.len()).collect();
        let (theta, errors, rho) = self.fit(candidate, &all);
        tick();
        let before_sq: Vec<f64> = scored.iter().map(|&i| self.base_residuals[i].norm_squared()).collect();
        let blocks: Vec<(usize, i64)> = scored.iter().map(|&i| self.blocks[i]).collect();
        let n = scored.len().max(1) as f64;
        let before = (before_sq.iter().sum::<f64>() / n).sqrt();
        let after = (after_sq.iter().sum::<f64>() / n).sqrt();
        let reduction_pct = if before > 0.0 { 100.0 * (1.0 - after / before) } else { 0.0 };
        let z = blocked_improvement_z(&blocks, &before_sq, &after_sq);
        let uncertainty = self.inflated(errors, rho, theta.len());
        // Parameters on an implausible edge of the search box, and ones an
        // effect file would refuse (a thrust curve falling with voltage, say).
        let mut at_limit = candidate.at_implausible_edge(&theta);
        for key in candidate.effect(&theta).map(|e| e.implausible_params()).unwrap_or_default() {
            if !at_limit.iter().any(|k| k == key) {
                at_limit.push(key.to_owned());
            }
        }
        let significant =
            reduction_pct >= self.options.min_reduction_pct && z >= self.options.min_z && at_limit.is_empty();
        Ranked {
            effect: candidate.effect,
            form: candidate.form,
            neighbour: candidate.neighbour.as_ref().map(|n| n.name.clone()),
            params: candidate.params_json(&theta),
            param_uncertainty: candidate.fitted_json(&uncertainty),
            heldout_rmse_before: before,
            heldout_rmse_after: after,
            reduction_pct,
            score_pct: reduction_pct - self.options.penalty_per_param_pct * theta.len() as f64,
            significance_z: z,
            at_limit,
            significant,
            fitted: candidate.trial(&theta),
        }
    }
}

/// z of the mean per-block drop in squared error (before - after), blocks as independent units.
fn blocked_improvement_z(blocks: &[(usize, i64)], before_sq: &[f64], after_sq: &[f64]) -> f64 {
    let mut sums: std::collections::BTreeMap<(usize, i64), f64> = std::collections::BTreeMap::new();
    for ((block, b), a) in blocks.iter().zip(before_sq).zip(after_sq) {
        *sums.entry(*block).or_default() += b - a;
    }
    let d: Vec<f64> = sums.into_values().collect();
    if d.len() < 3 {
        return 0.0;
    }
    let mean = crate::stats::mean(&d);
    let sd = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt();
    if sd <= 0.0 {
        return 0.0;
    }
    mean / (sd / (d.len() as f64).sqrt())
}

fn data_traits(model: &Model, data: &Differentiated) -> DataTraits {
    let samples = &data.samples;
    let has_vbat = !samples.is_empty() && samples.iter().all(|s| s.vbat.is_some());
    let mut vbat: Vec<f64> = samples.iter().filter_map(|s| s.vbat).collect();
    let mean_vbat = crate::stats::mean(&vbat);
    vbat.sort_by(f64::total_cmp);
    let percentile = |p: f64| vbat.get(((vbat.len().saturating_sub(1)) as f64 * p) as usize).copied().unwrap_or(0.0);
    let vbat_range_v = percentile(0.99) - percentile(0.01);
    let mut speeds: Vec<f64> = samples.iter().map(|s| s.velocity.xy().norm()).collect();
    speeds.sort_by(f64::total_cmp);
    let p99 = speeds.get((speeds.len() as f64 * 0.99) as usize).copied().unwrap_or(0.0);
    let heights = samples.iter().map(|s| s.position.z - model.floor_z_m);
    let (min_h, max_h) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| (lo.min(h), hi.max(h)));
    let mean_pwm = crate::stats::mean(&samples.iter().map(|s| s.pwm.iter().sum::<f64>() / 4.0).collect::<Vec<_>>());
    DataTraits {
        mean_pwm,
        thrust_at_mean_pwm_n: model.vehicle.thrust_map.thrust_n(mean_pwm),
        has_vbat,
        mean_vbat,
        vbat_range_v,
        horizontal_speed_p99: p99,
        max_height_m: max_h.max(0.0),
        min_height_m: min_h.max(0.0),
        floor_z_m: model.floor_z_m,
        rotor_radius_m: model.vehicle.geometry.rotor_radius_m,
    }
}

/// What the data offers about each neighbour: at how many samples it flew
/// above the vehicle within [`WAKE_RADII`] radii of the wake's axis, the
/// wake as the round jet's ([`Downwash::with_coefficient`]) and its radius
/// read off the law itself (the push there against the push on the axis at
/// the same height).
fn neighbour_traits(data: &Differentiated) -> Vec<NeighbourTraits> {
    let wake = Downwash::with_coefficient(1.0);
    let in_wake = |receiver: &Vector3<f64>, source: &Vector3<f64>| {
        let on_axis = Vector3::new(source.x, source.y, receiver.z);
        let (push, axis_push) =
            (wake.force_world(receiver, source, 1.0, 1.0).z, wake.force_world(&on_axis, source, 1.0, 1.0).z);
        axis_push < 0.0 && push <= axis_push * (-WAKE_RADII * WAKE_RADII).exp()
    };
    let mut counts = vec![0usize; data.neighbour_names.len()];
    for s in &data.samples {
        for n in data.neighbours_of(s).iter().filter(|n| in_wake(&s.position, &n.at.position)) {
            counts[n.neighbour] += 1;
        }
    }
    data.neighbour_names
        .iter()
        .zip(counts)
        .enumerate()
        .map(|(index, (name, samples_in_wake))| NeighbourTraits {
            neighbour: Neighbour { index, name: name.clone() },
            samples_in_wake,
        })
        .collect()
}

/// The base model's residuals at [`equivalence::compared_samples`].
fn base_residuals_all(data: &Differentiated, base: &ModelForces) -> (Vec<usize>, Vec<Vector3<f64>>) {
    let indices = equivalence::compared_samples(data);
    let residuals = residuals_at(base, data, &indices);
    (indices, residuals)
}

/// Held-out RMSEs within this fraction of the best's are as good; a
/// candidate further behind is told apart by the data, however alike its
/// correction looks.
pub const EQUIVALENT_RMSE_FRACTION: f64 = 0.05;

/// The significant candidates of other effects that explain the data the
/// same way as the best one ([`equivalence::indistinguishable`]) and score
/// as well on held-out data ([`EQUIVALENT_RMSE_FRACTION`]); of the
/// best and those, the simplest (a vehicle-level error first, then the fewest
/// parameters, then the score) moves to the top of `ranking`, so it is the
/// one named and added. Returns the others' names.
fn name_the_simplest_equivalent(
    model: &Model,
    data: &Differentiated,
    (indices, base): &(Vec<usize>, Vec<Vector3<f64>>),
    ranking: &mut [Ranked],
    noise_floor_n: f64,
) -> Equivalents {
    let Some(best) = ranking.iter().position(|r| r.significant) else { return Equivalents::default() };
    let correction = |r: &Ranked| r.fitted.map(|t| equivalence::correction(model, data, &t, base, indices));
    let Some(best_correction) = correction(&ranking[best]) else { return Equivalents::default() };
    let flat = |r: &Ranked| r.fitted.and_then(|t| equivalence::ground_effect_as_thrust_scale(&t.effect, model, data));
    // A ground effect that does not fade with height and a vehicle-level error are one thrust scale.
    let one_scale = |a: &Ranked, b: &Ranked| {
        (flat(a).is_some() && equivalence::is_vehicle_level(b.effect))
            || (flat(b).is_some() && equivalence::is_vehicle_level(a.effect))
    };
    let mut group: Vec<usize> = vec![best];
    for (i, r) in ranking.iter().enumerate() {
        if i == best || !r.significant || r.effect == ranking[best].effect {
            continue;
        }
        let as_good = r.heldout_rmse_after <= ranking[best].heldout_rmse_after * (1.0 + EQUIVALENT_RMSE_FRACTION);
        let alike =
            |c: Vec<f64>| equivalence::indistinguishable(equivalence::likeness(&best_correction, &c), noise_floor_n);
        if as_good && (one_scale(&ranking[best], r) || correction(r).is_some_and(alike)) {
            group.push(i);
        }
    }
    let flat_ratios = group
        .iter()
        .filter_map(|&i| {
            let (low, high, height) = flat(&ranking[i])?;
            Some(format!(
                "{} still gives {:.1} % more thrust with the rotors {height:.2} m up, where no ground effect acts \
                 ({:.1} % at the lowest height flown): a thrust scale, not a ground effect",
                ranking[i].name(),
                100.0 * high,
                100.0 * low
            ))
        })
        .collect();
    let simplest = *group
        .iter()
        .min_by_key(|&&i| (!equivalence::is_vehicle_level(ranking[i].effect), ranking[i].params.len(), i))
        .expect("the group holds the best");
    let names: Vec<String> = group.iter().filter(|&&i| i != simplest).map(|&i| ranking[i].name()).collect();
    ranking[..=simplest].rotate_right(1);
    Equivalents { names, flat_ratios }
}

/// The equivalents of the named candidate, and the sentences about ground
/// effects among them that are thrust scales.
#[derive(Debug, Default)]
struct Equivalents {
    names: Vec<String>,
    flat_ratios: Vec<String>,
}

/// What the verdict adds about equivalent candidates and the vehicle
/// (naming the other significant vehicle-level candidates of `ranking`).
fn equivalence_sentence(ranking: &[Ranked], equivalents: &Equivalents) -> String {
    let equivalent = &equivalents.names;
    let named = &ranking[0];
    let others_vehicle_level: Vec<String> = ranking[1..]
        .iter()
        .filter(|r| r.significant && equivalence::is_vehicle_level(r.effect) && !equivalent.contains(&r.name()))
        .map(|r| format!("{} ({:.1} %)", r.name(), r.reduction_pct))
        .collect();
    let mut sentence = String::new();
    if !equivalent.is_empty() {
        sentence.push_str(&format!(
            " {} explain these logs alike and as well held out, so the logs cannot tell them apart; {} is the \
             simplest ({} parameter(s)).",
            std::iter::once(named.name()).chain(equivalent.iter().cloned()).collect::<Vec<_>>().join(", "),
            named.name(),
            named.params.len()
        ));
    }
    for flat in &equivalents.flat_ratios {
        sentence.push_str(&format!(" {flat}."));
    }
    if equivalence::is_vehicle_level(named.effect) {
        if !others_vehicle_level.is_empty() {
            sentence.push_str(&format!(
                " Other vehicle-level errors also explain much of it: {}.",
                others_vehicle_level.join(", ")
            ));
        }
        sentence.push_str(
            " This is the vehicle itself described wrongly (its mass or thrust map), not a missing effect: fix the \
             vehicle first (weigh it, measure its thrust map), then diagnose again for effects.",
        );
    } else if !equivalent.is_empty() {
        sentence.push_str(" Fly what separates them before trusting the name.");
    }
    sentence
}

/// Share of the error above the noise floor a winning candidate must remove
/// for the verdict to name it (below it, most of the structure is unexplained).
const MIN_EXPLAINED_SHARE: f64 = 0.5;
/// A region carrying this share of the residual energy is structure, not noise.
const MIN_REGION_SHARE: f64 = 0.03;
/// A residual RMSE within this factor of the noise floor counts as noise.
const NOISE_CONSISTENT_FACTOR: f64 = 1.3;

/// The verdict and its sentence. `adequate` only when the held-out residual
/// is within [`NOISE_CONSISTENT_FACTOR`] of the noise floor and no region
/// stands out; every sentence states the measured ratio to the floor.
fn verdict(ranking: &[Ranked], regions: &[Region], before: f64, floor: f64) -> (Verdict, String) {
    let excess = (before * before - floor * floor).max(1e-300);
    let ratio = if floor > 0.0 { before / floor } else { f64::INFINITY };
    let of_floor = format!("{ratio:.2} times the noise floor ({floor:.4} N)");
    match ranking.iter().find(|r| r.significant) {
        Some(best) => {
            let explained = (before.powi(2) - best.heldout_rmse_after.powi(2)) / excess;
            let name = best.name();
            if explained >= MIN_EXPLAINED_SHARE {
                (
                    Verdict::MissingEffect,
                    format!(
                        "{name} cuts the held-out force RMSE from {:.4} N to {:.4} N ({:.1} %, z = {:.1}); it removes {:.0} % of \
                         the error above the noise floor (the residual was {of_floor}).",
                        best.heldout_rmse_before, best.heldout_rmse_after, best.reduction_pct, best.significance_z, 100.0 * explained.min(1.0)
                    ),
                )
            } else {
                (
                    Verdict::Unexplained,
                    format!(
                        "the best candidate, {name}, removes only {:.0} % of the error above the noise floor (the residual is \
                         {of_floor}); structure remains that no effect of the library explains{}.",
                        100.0 * explained,
                        where_(regions)
                    ),
                )
            }
        }
        None if ratio <= NOISE_CONSISTENT_FACTOR && !regions.iter().any(|r| r.share >= MIN_REGION_SHARE) => (
            Verdict::Adequate,
            format!(
                "no candidate reduces the held-out error beyond noise, and the residual ({before:.4} N RMS) is {of_floor}, \
                 within the {NOISE_CONSISTENT_FACTOR} that counts as noise, with no region standing out."
            ),
        ),
        None if ranking.first().is_some_and(promising) => {
            let best = &ranking[0];
            (
                Verdict::Inconclusive,
                format!(
                    "{} cuts the held-out force RMSE {:.1} % with {} but z = {:.1}, too little to be sure, and the \
                     residual ({before:.4} N RMS) is {of_floor}: the data cannot decide. Fly {}; then diagnose again with \
                     every flight.",
                    best.name(),
                    best.reduction_pct,
                    serde_json::Value::Object(best.params.clone()),
                    best.significance_z,
                    what_to_fly(best.effect)
                ),
            )
        }
        None => (
            Verdict::Unexplained,
            format!(
                "no candidate reduces the held-out error beyond noise with plausible parameters{}, yet the residual \
                 ({before:.4} N RMS) is {of_floor}{}.",
                implausible_note(ranking),
                where_(regions)
            ),
        ),
    }
}

/// A held-out reduction this large (percent) from a plausible candidate is
/// worth more data, even when too uncertain to name.
const INCONCLUSIVE_MIN_REDUCTION_PCT: f64 = 5.0;
/// ... and its blocked improvement must at least point the right way (z).
const INCONCLUSIVE_MIN_Z: f64 = 1.0;

/// Whether a candidate that is not significant still points at an effect
/// the data is too thin to confirm: plausible parameters, a material held-out
/// reduction, an improvement test leaning its way.
fn promising(r: &Ranked) -> bool {
    !r.significant
        && r.at_limit.is_empty()
        && r.reduction_pct >= INCONCLUSIVE_MIN_REDUCTION_PCT
        && r.significance_z >= INCONCLUSIVE_MIN_Z
}

/// What to fly so the data can decide on `effect`.
fn what_to_fly(effect: &str) -> &'static str {
    match effect {
        "ground-effect" => "more take-offs and landings, and hovers at a few heights below 10 cm",
        "ceiling-effect" => "hovers at a few distances under the ceiling",
        "drag" => "faster horizontal flight, back and forth",
        "battery-sag" => "a longer flight that drains the battery",
        "motor-lag" => "quick thrust steps (short climbs and stops)",
        "downwash" => "longer hovers under the neighbour, at a few heights below it",
        _ => "hovers and vertical accelerations at several thrusts, and weigh the vehicle",
    }
}

/// Names the best candidate that only fits with parameters at their limits.
fn implausible_note(ranking: &[Ranked]) -> String {
    match ranking.first() {
        Some(r) if !r.at_limit.is_empty() && r.reduction_pct > 0.0 => format!(
            " ({} would cut it {:.0} %, but only with {} at or past the edge of the plausible range)",
            r.name(),
            r.reduction_pct,
            r.at_limit.join(", ")
        ),
        Some(r) if r.reduction_pct > 0.5 => format!(
            " (the best, {}, cuts it {:.1} % with {}, z = {:.1}: too little to be sure)",
            r.name(),
            r.reduction_pct,
            serde_json::Value::Object(r.params.clone()),
            r.significance_z
        ),
        _ => String::new(),
    }
}

fn where_(regions: &[Region]) -> String {
    regions.first().map(|r| format!("; it is largest where {}", r.describe())).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::Feature;
    use crate::regions::Component;
    use proptest::prelude::*;

    fn ranked(significant: bool, before: f64, after: f64) -> Ranked {
        Ranked {
            effect: "ground-effect",
            form: Some("linear"),
            neighbour: None,
            params: Map::new(),
            param_uncertainty: Map::new(),
            heldout_rmse_before: before,
            heldout_rmse_after: after,
            reduction_pct: 100.0 * (1.0 - after / before),
            score_pct: 100.0 * (1.0 - after / before),
            significance_z: 3.0,
            at_limit: Vec::new(),
            significant,
            fitted: None,
        }
    }

    fn region(share: f64) -> Region {
        Region {
            feature: Feature::Height,
            unit: "m",
            component: Component::Vertical,
            from: 0.0,
            to: 0.05,
            n: 100,
            mean_residual_n: 0.02,
            mean_residual_pct_weight: 5.0,
            significance_t: 4.0,
            share,
        }
    }

    #[test]
    fn a_residual_four_and_a_half_times_the_floor_is_never_adequate_even_without_regions() {
        // The real log of issue 12: 0.0204 N RMS against a 0.0045 N floor, no candidate significant.
        let (verdict, sentence) = verdict(&[ranked(false, 0.0204, 0.0203)], &[], 0.0204, 0.0045);
        assert_eq!(verdict, Verdict::Unexplained, "{sentence}");
        assert!(sentence.contains("4.53 times the noise floor"), "{sentence}");
    }

    proptest! {
        /// Over every path: `adequate` only within 1.3 times the noise floor
        /// with no region standing out, and every sentence states the ratio.
        #[test]
        fn adequate_only_within_the_noise_and_every_sentence_states_the_ratio(
            before in 1e-4f64..1.0,
            floor in 1e-5f64..1.0,
            candidates in prop::collection::vec((any::<bool>(), 0.0f64..1.2, 0.0f64..5.0), 0..4),
            shares in prop::collection::vec(0.0f64..0.2, 0..3),
        ) {
            let ranking: Vec<Ranked> =
                candidates.iter().map(|&(significant, kept, z)| Ranked {
                    significance_z: z,
                    ..ranked(significant, before, before * kept)
                }).collect();
            let regions: Vec<Region> = shares.iter().map(|&s| region(s)).collect();
            let (verdict, sentence) = verdict(&ranking, &regions, before, floor);
            let ratio = before / floor;
            if verdict == Verdict::Adequate {
                prop_assert!(ratio <= NOISE_CONSISTENT_FACTOR, "adequate at {ratio} times the floor: {sentence}");
                prop_assert!(regions.iter().all(|r| r.share < MIN_REGION_SHARE), "{sentence}");
            }
            if verdict == Verdict::Inconclusive {
                prop_assert!(sentence.contains("Fly "), "an inconclusive verdict says what to fly: {sentence}");
            }
            let stated = format!("{ratio:.2} times the noise floor");
            prop_assert!(sentence.contains(&stated), "{sentence} does not say {stated}");
        }
    }

    #[test]
    fn a_plausible_ground_effect_on_too_little_data_is_inconclusive_and_says_what_to_fly() {
        // As on a real 18 s log with a nominal model: 19 % held-out reduction at z = 2.0.
        let best = Ranked { significance_z: 2.0, ..ranked(false, 0.0178, 0.0144) };
        let (said, sentence) = verdict(&[best], &[], 0.0178, 0.0049);
        assert_eq!(said, Verdict::Inconclusive, "{sentence}");
        assert!(sentence.contains("ground-effect/linear") && sentence.contains("take-offs and landings"), "{sentence}");
        let weak = Ranked { significance_z: 0.5, ..ranked(false, 0.0178, 0.0144) };
        assert_eq!(verdict(&[weak], &[], 0.0178, 0.0049).0, Verdict::Unexplained, "no lean, no promise");
    }
}
