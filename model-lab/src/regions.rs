//! Where the model fails: the residual binned against each flight-envelope
//! variable, bins whose mean residual is significantly non-zero (allowing
//! for autocorrelated samples) merged into regions.

use nalgebra::Vector3;
use serde::Serialize;

use crate::derivatives::KinematicSample;
use crate::features::{Feature, ALL_FEATURES};
use crate::stats::{autocorrelation, effective_n};

/// Bins per feature (quantile bins: equal sample counts).
pub const BINS: usize = 12;
/// Fewest samples a bin needs to be judged.
pub const MIN_BIN_SAMPLES: usize = 50;
/// |t| above which a bin's mean counts as non-zero (about a 0.05 family-wise
/// level over every feature, bin and component examined).
pub const SIGNIFICANCE_T: f64 = 3.5;
/// Smallest mean residual that counts, as a fraction of the weight: below it a
/// bias is too small to matter even when significant.
pub const MIN_EFFECT_FRACTION_OF_WEIGHT: f64 = 0.005;

/// Which part of the residual vector is examined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Component {
    /// World z (up).
    Vertical,
    /// Horizontal, along the horizontal velocity (negative: braking).
    AlongVelocity,
}

impl Component {
    /// Its name in reports.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Vertical => "vertical",
            Self::AlongVelocity => "along-velocity",
        }
    }

    /// The component of `residual` at `sample`, `None` when undefined (no horizontal motion).
    pub fn of(&self, residual: &Vector3<f64>, sample: &KinematicSample) -> Option<f64> {
        match self {
            Self::Vertical => Some(residual.z),
            Self::AlongVelocity => {
                let v = sample.velocity.xy();
                (v.norm() > 0.05).then(|| residual.xy().dot(&v) / v.norm())
            }
        }
    }
}

/// One bin of one feature.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bin {
    /// Lower edge, in the feature's unit.
    pub from: f64,
    /// Upper edge.
    pub to: f64,
    /// Samples in the bin.
    pub n: usize,
    /// Mean residual component, N.
    pub mean_n: f64,
    /// Half-width of its 95 % confidence band (autocorrelation-aware), N.
    pub ci95_n: f64,
    /// Mean over its standard error.
    pub t: f64,
}

/// A binned feature: what the report plots.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BinnedFeature {
    /// The feature.
    pub feature: Feature,
    /// The residual component.
    pub component: Component,
    /// The bins, by increasing value.
    pub bins: Vec<Bin>,
}

/// A region of the envelope where the residual is significantly non-zero.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Region {
    /// The feature, e.g. `height`.
    pub feature: Feature,
    /// Its unit.
    pub unit: &'static str,
    /// The residual component.
    pub component: Component,
    /// Lower end of the region.
    pub from: f64,
    /// Upper end.
    pub to: f64,
    /// Samples in it.
    pub n: usize,
    /// Mean residual, N.
    pub mean_residual_n: f64,
    /// Mean residual, percent of the weight.
    pub mean_residual_pct_weight: f64,
    /// Smallest |t| of its bins.
    pub significance_t: f64,
    /// Share of the total residual energy its mean accounts for (n mean^2 / sum |r|^2).
    pub share: f64,
}

impl Region {
    /// One line: `height is 0.020 to 0.055 m (vertical residual +0.0211 N, +5.6 % of weight)`.
    pub fn describe(&self) -> String {
        format!(
            "{} is {:.3} to {:.3} {} ({} residual {:+.4} N, {:+.1} % of weight)",
            self.feature.name(),
            self.from,
            self.to,
            self.unit,
            self.component.name(),
            self.mean_residual_n,
            self.mean_residual_pct_weight
        )
    }
}

/// Bins every feature against both components and returns the binned
/// features (for plots) and the significant regions, largest share first.
pub fn find_regions(
    samples: &[KinematicSample],
    residuals: &[Vector3<f64>],
    floor_z_m: f64,
    weight_n: f64,
) -> (Vec<BinnedFeature>, Vec<Region>) {
    let total_energy: f64 = residuals.iter().map(|r| r.norm_squared()).sum::<f64>().max(1e-300);
    let context = (samples, residuals, floor_z_m, weight_n, total_energy);
    // One thread per component (this machine has two cores).
    let ((mut binned, mut regions), along) = std::thread::scope(|scope| {
        let along = scope.spawn(move || component_regions(Component::AlongVelocity, context));
        (component_regions(Component::Vertical, context), along.join().expect("a region thread panicked"))
    });
    binned.extend(along.0);
    regions.extend(along.1);
    regions.sort_by(|a, b| b.share.total_cmp(&a.share));
    (binned, regions)
}

type RegionContext<'a> = (&'a [KinematicSample], &'a [Vector3<f64>], f64, f64, f64);

/// The binned features and regions of one residual component.
fn component_regions(component: Component, context: RegionContext) -> (Vec<BinnedFeature>, Vec<Region>) {
    let (samples, residuals, floor_z_m, weight_n, total_energy) = context;
    let mut binned = Vec::new();
    let mut regions = Vec::new();
    let series: Vec<Option<f64>> = samples.iter().zip(residuals).map(|(s, r)| component.of(r, s)).collect();
    let present: Vec<f64> = series.iter().flatten().copied().collect();
    let rho = autocorrelation(&present, 1);
    for feature in ALL_FEATURES {
        let mut pairs: Vec<(f64, f64)> = samples
            .iter()
            .zip(&series)
            .filter_map(|(s, r)| Some((feature.value(s, floor_z_m)?, (*r)?)))
            .filter(|(x, r)| x.is_finite() && r.is_finite())
            .collect();
        if pairs.len() < MIN_BIN_SAMPLES * 2 {
            continue;
        }
        pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let bins = quantile_bins(&pairs, rho);
        regions.extend(merge_significant(feature, component, &bins, &pairs, total_energy, weight_n));
        binned.push(BinnedFeature { feature, component, bins });
    }
    (binned, regions)
}

fn quantile_bins(sorted: &[(f64, f64)], rho: f64) -> Vec<Bin> {
    let per_bin = (sorted.len() / BINS).max(MIN_BIN_SAMPLES);
    sorted
        .chunks(per_bin)
        .filter(|chunk| chunk.len() >= MIN_BIN_SAMPLES)
        .map(|chunk| {
            let n = chunk.len();
            let mean = chunk.iter().map(|p| p.1).sum::<f64>() / n as f64;
            let var = chunk.iter().map(|p| (p.1 - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            let se = (var / effective_n(n, rho)).sqrt().max(1e-300);
            Bin { from: chunk[0].0, to: chunk[n - 1].0, n, mean_n: mean, ci95_n: 1.96 * se, t: mean / se }
        })
        .collect()
}

fn merge_significant(
    feature: Feature,
    component: Component,
    bins: &[Bin],
    sorted: &[(f64, f64)],
    total_energy: f64,
    weight_n: f64,
) -> Vec<Region> {
    let matters = |b: &Bin| b.t.abs() > SIGNIFICANCE_T && b.mean_n.abs() > MIN_EFFECT_FRACTION_OF_WEIGHT * weight_n;
    let mut regions = Vec::new();
    let mut i = 0;
    while i < bins.len() {
        if !matters(&bins[i]) {
            i += 1;
            continue;
        }
        let sign = bins[i].mean_n.signum();
        let mut j = i;
        while j + 1 < bins.len() && matters(&bins[j + 1]) && bins[j + 1].mean_n.signum() == sign {
            j += 1;
        }
        let (from, to) = (bins[i].from, bins[j].to);
        let inside: Vec<f64> = sorted.iter().filter(|p| p.0 >= from && p.0 <= to).map(|p| p.1).collect();
        let n = inside.len();
        let mean = inside.iter().sum::<f64>() / n as f64;
        regions.push(Region {
            feature,
            unit: feature.unit(),
            component,
            from,
            to,
            n,
            mean_residual_n: mean,
            mean_residual_pct_weight: 100.0 * mean / weight_n,
            significance_t: bins[i..=j].iter().map(|b| b.t.abs()).fold(f64::INFINITY, f64::min),
            share: n as f64 * mean * mean / total_energy,
        });
        i = j + 1;
    }
    regions
}
