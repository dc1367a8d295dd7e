//! Velocity and acceleration from logged positions: a local quadratic
//! least-squares fit (a Savitzky-Golay smoothing differentiator written for
//! the actual, possibly jittery, timestamps) over a window of +-`half_window_s`
//! around each sample, within one segment. Samples whose window would reach
//! past a segment's ends are not used (their estimate would be one-sided),
//! so nothing is ever differentiated across a gap.
//!
//! The acceleration estimate is a weighted average of the true acceleration
//! over the window (its Peano kernel). The modelled force must be averaged
//! the same way, or every thrust step would look like a model error, so each
//! sample carries that kernel and its inputs (motor commands, attitude) are
//! the kernel-weighted averages of the logged ones.
//!
//! The same fits give the noise: the scatter of positions about their local
//! fit estimates the position noise, and the fit's own weights turn it into
//! the acceleration noise the differentiator passes on (the noise floor).
//!
//! A flight's neighbours (fleet logs, [`crate::neighbours`]) are read at
//! each raw sample's time and averaged with the same kernel, so their
//! downwash is evaluated from the same window as the vehicle's own forces.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::dataset::Flight;
use crate::neighbours::{kernel_average, NeighbourSample};

/// Default half-width of the differentiating window, s.
pub const DEFAULT_HALF_WINDOW_S: f64 = 0.08;

/// A logged instant with its estimated derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicSample {
    /// Which flight of the data set.
    pub flight: usize,
    /// Which segment of that flight (motor-lag filters restart per segment).
    pub segment: usize,
    /// Time, s.
    pub t_s: f64,
    /// Time since the flight's first sample, s.
    pub time_in_flight_s: f64,
    /// Logged position, m, world.
    pub position: Vector3<f64>,
    /// Estimated velocity, m/s, world.
    pub velocity: Vector3<f64>,
    /// Estimated acceleration, m/s^2, world.
    pub acceleration: Vector3<f64>,
    /// Logged attitude, body to world, averaged with the acceleration's kernel.
    pub attitude: UnitQuaternion<f64>,
    /// Logged motor PWM commands, averaged with the acceleration's kernel.
    pub pwm: [f64; 4],
    /// The acceleration estimate's averaging kernel over the raw log.
    pub kernel: KernelRef,
    /// Logged battery voltage, V.
    pub vbat: Option<f64>,
    /// The neighbours present over the sample's window.
    pub neighbours: NeighbourRange,
}

/// Where a sample's neighbours live: `Differentiated::neighbour_states[start..start + len]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NeighbourRange {
    /// First state.
    pub start: u32,
    /// How many.
    pub len: u16,
}

/// A neighbour at one sample, averaged over the sample's window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeighbourState {
    /// Which neighbour: an index into `Differentiated::neighbour_names`.
    pub neighbour: usize,
    /// Its kernel-averaged pose, commands and voltage.
    pub at: NeighbourSample,
}

/// Where a sample's averaging kernel lives: raw samples
/// `raw_start..raw_start + len` weighted by `Differentiated::kernel_weights[weights..weights + len]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct KernelRef {
    /// First raw sample of the window.
    pub raw_start: u32,
    /// Offset of its weights.
    pub weights: u32,
    /// Window length, samples.
    pub len: u16,
}

/// The logged inputs, every raw sample, for filters that need the whole
/// series (the motor lag) before the kernel averages them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RawInputs {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Logged PWM commands.
    pub pwm: Vec<[f64; 4]>,
    /// Whether a raw sample starts a new segment.
    pub segment_start: Vec<bool>,
}

/// The differentiated data set and what the fits say about the noise.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Differentiated {
    /// Every usable sample of every flight, flight by flight, in time order.
    pub samples: Vec<KinematicSample>,
    /// The raw logged inputs.
    pub raw: RawInputs,
    /// Kernel weights (each kernel sums to 1), see [`KernelRef`].
    pub kernel_weights: Vec<f32>,
    /// Estimated position noise per axis, m (standard deviation).
    pub position_noise_m: [f64; 3],
    /// Acceleration noise the differentiator passes on per axis, m/s^2 (standard deviation).
    pub acceleration_noise_m_s2: [f64; 3],
    /// Samples left out because their window reached a segment's end.
    pub edge_samples_dropped: usize,
    /// Half-width of the differentiator's window, s.
    pub half_window_s: f64,
    /// The names of every flight's neighbours (a name in several flights is one neighbour).
    pub neighbour_names: Vec<String>,
    /// The neighbours at each sample, see [`NeighbourRange`].
    pub neighbour_states: Vec<NeighbourState>,
}

impl Differentiated {
    /// The neighbours present over `sample`'s window.
    pub fn neighbours_of(&self, sample: &KinematicSample) -> &[NeighbourState] {
        let start = sample.neighbours.start as usize;
        &self.neighbour_states[start..start + usize::from(sample.neighbours.len)]
    }

    /// The index of the neighbour of every flight's neighbours called `name`,
    /// added if it is new.
    fn neighbour_index(&mut self, name: &str) -> usize {
        self.neighbour_names.iter().position(|n| n == name).unwrap_or_else(|| {
            self.neighbour_names.push(name.to_string());
            self.neighbour_names.len() - 1
        })
    }
}

/// Differentiates every flight with a window of +-`half_window_s` seconds.
pub fn differentiate(flights: &[Flight], half_window_s: f64) -> Differentiated {
    let mut out = Differentiated { half_window_s, ..Differentiated::default() };
    let (mut noise_sq, mut noise_n) = ([0.0f64; 3], 0usize);
    let mut acc_var_sum = 0.0;
    for (flight_index, flight) in flights.iter().enumerate() {
        let t0 = flight.segments.first().and_then(|s| s.samples.first()).map(|s| s.t_s).unwrap_or(0.0);
        let neighbours: Vec<usize> = flight.neighbours.iter().map(|n| out.neighbour_index(&n.name)).collect();
        for (segment_index, segment) in flight.segments.iter().enumerate() {
            let samples = &segment.samples;
            let raw_offset = out.raw.t_s.len();
            // Each neighbour at each raw sample of the segment.
            let aligned: Vec<Vec<Option<NeighbourSample>>> =
                flight.neighbours.iter().map(|n| samples.iter().map(|s| n.at(s.t_s)).collect()).collect();
            for (k, s) in samples.iter().enumerate() {
                out.raw.t_s.push(s.t_s);
                out.raw.pwm.push(s.pwm);
                out.raw.segment_start.push(k == 0);
            }
            let (mut lo, mut hi) = (0usize, 0usize);
            for centre in samples {
                while samples[lo].t_s < centre.t_s - half_window_s {
                    lo += 1;
                }
                while hi + 1 < samples.len() && samples[hi + 1].t_s <= centre.t_s + half_window_s {
                    hi += 1;
                }
                let (first, last) = (samples[0].t_s, samples[samples.len() - 1].t_s);
                let full_window =
                    centre.t_s - first >= half_window_s - 1e-9 && last - centre.t_s >= half_window_s - 1e-9;
                if !full_window || hi - lo < 4 {
                    out.edge_samples_dropped += 1;
                    continue;
                }
                let Some(fit) = LocalQuadratic::fit(&samples[lo..=hi], centre.t_s) else {
                    out.edge_samples_dropped += 1;
                    continue;
                };
                let scatter = centre.position - fit.value;
                for (sum, d) in noise_sq.iter_mut().zip(scatter.iter()) {
                    *sum += d * d / (1.0 - fit.centre_leverage).max(1e-6);
                }
                noise_n += 1;
                acc_var_sum += fit.acceleration_variance_factor;
                let weights = out.kernel_weights.len() as u32;
                out.kernel_weights.extend(fit.kernel.iter().map(|&w| w as f32));
                let window = &samples[lo..=hi];
                let pwm = core::array::from_fn(|m| window.iter().zip(&fit.kernel).map(|(s, w)| w * s.pwm[m]).sum());
                let kernel = KernelRef { raw_start: (raw_offset + lo) as u32, weights, len: window.len() as u16 };
                let first_neighbour = out.neighbour_states.len();
                for (track, &neighbour) in aligned.iter().zip(&neighbours) {
                    if let Some(at) = kernel_average(&track[lo..=hi], &fit.kernel) {
                        out.neighbour_states.push(NeighbourState { neighbour, at });
                    }
                }
                let neighbour_range = NeighbourRange {
                    start: first_neighbour as u32,
                    len: (out.neighbour_states.len() - first_neighbour) as u16,
                };
                out.samples.push(KinematicSample {
                    flight: flight_index,
                    segment: segment_index,
                    t_s: centre.t_s,
                    time_in_flight_s: centre.t_s - t0,
                    position: centre.position,
                    velocity: fit.velocity,
                    acceleration: fit.acceleration,
                    attitude: average_attitude(|k| window[k].attitude, &fit.kernel),
                    pwm,
                    kernel,
                    vbat: centre.vbat,
                    neighbours: neighbour_range,
                });
            }
        }
    }
    if noise_n > 0 {
        let n = noise_n as f64;
        out.position_noise_m = noise_sq.map(|s| (s / n).sqrt());
        let factor = (acc_var_sum / n).sqrt();
        out.acceleration_noise_m_s2 = out.position_noise_m.map(|s| s * factor);
    }
    out
}

/// The `kernel`-weighted mean of the attitudes `attitude(k)` of a window's
/// samples `k` (sign-aligned quaternion average).
pub(crate) fn average_attitude(attitude: impl Fn(usize) -> UnitQuaternion<f64>, kernel: &[f64]) -> UnitQuaternion<f64> {
    let middle = attitude(kernel.len() / 2);
    let reference = middle.into_inner();
    let sum = kernel.iter().enumerate().fold(nalgebra::Quaternion::new(0.0, 0.0, 0.0, 0.0), |acc, (k, w)| {
        let q = attitude(k).into_inner();
        let aligned = if q.dot(&reference) < 0.0 { -q } else { q };
        acc + aligned * *w
    });
    UnitQuaternion::try_new(sum, 1e-12).unwrap_or(middle)
}

/// p(tau) = a + b tau + c tau^2 fitted to one window.
struct LocalQuadratic {
    value: Vector3<f64>,
    velocity: Vector3<f64>,
    acceleration: Vector3<f64>,
    /// Leverage of the centre sample on its own fitted value.
    centre_leverage: f64,
    /// Var(2c) per unit position variance: 4 [(X^T X)^-1]_22.
    acceleration_variance_factor: f64,
    /// The Peano kernel of the acceleration estimate at each window sample,
    /// times its trapezoid width, normalised to sum to 1.
    kernel: Vec<f64>,
}

impl LocalQuadratic {
    fn fit(window: &[crate::dataset::LogSample], t_centre: f64) -> Option<Self> {
        let mut xtx = Matrix3::<f64>::zeros();
        let mut xty = [Vector3::<f64>::zeros(); 3];
        for s in window {
            let tau = s.t_s - t_centre;
            let row = Vector3::new(1.0, tau, tau * tau);
            xtx += row * row.transpose();
            for (axis, rhs) in xty.iter_mut().enumerate() {
                *rhs += row * s.position[axis];
            }
        }
        let inv = xtx.try_inverse()?;
        let coef: [Vector3<f64>; 3] = xty.map(|rhs| inv * rhs);
        // Acceleration weights w_j (2c = sum w_j p_j), then the Peano kernel
        // K(t_k) = sum_j w_j (t_j - t_k)+ : 2c = integral of K(s) p''(s) ds.
        let row = inv.row(2) * 2.0;
        let w: Vec<f64> = window
            .iter()
            .map(|s| {
                let tau = s.t_s - t_centre;
                row[0] + row[1] * tau + row[2] * tau * tau
            })
            .collect();
        let n = window.len();
        // Suffix sums make it O(n): K(t_k) = sum_{j > k} w_j t_j - t_k sum_{j > k} w_j.
        let (mut s0, mut s1) = (0.0, 0.0);
        let mut kernel = vec![0.0; n];
        for k in (0..n).rev() {
            let tk = window[k].t_s - t_centre;
            let left = if k > 0 { window[k].t_s - window[k - 1].t_s } else { 0.0 };
            let right = if k + 1 < n { window[k + 1].t_s - window[k].t_s } else { 0.0 };
            kernel[k] = (s1 - tk * s0) * 0.5 * (left + right);
            s0 += w[k];
            s1 += w[k] * tk;
        }
        let total: f64 = kernel.iter().sum();
        if total.abs() < 1e-12 {
            return None;
        }
        kernel.iter_mut().for_each(|k| *k /= total);
        Some(Self {
            value: Vector3::new(coef[0][0], coef[1][0], coef[2][0]),
            velocity: Vector3::new(coef[0][1], coef[1][1], coef[2][1]),
            acceleration: Vector3::new(2.0 * coef[0][2], 2.0 * coef[1][2], 2.0 * coef[2][2]),
            centre_leverage: inv[(0, 0)],
            acceleration_variance_factor: 4.0 * inv[(2, 2)],
            kernel,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{LogSample, Segment};

    fn flight_of(f: impl Fn(f64) -> [f64; 3], dt: f64, n: usize, noise: impl Fn(usize) -> f64) -> Flight {
        let samples = (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                let p = f(t);
                LogSample {
                    t_s: t,
                    position: Vector3::new(p[0] + noise(k), p[1], p[2]),
                    attitude: UnitQuaternion::identity(),
                    pwm: [0.0; 4],
                    vbat: None,
                }
            })
            .collect();
        Flight { name: "test".into(), segments: vec![Segment { samples }], ..Flight::default() }
    }

    #[test]
    fn a_parabola_is_differentiated_exactly_away_from_the_edges() {
        let flight = flight_of(|t| [1.0 + 2.0 * t + 1.5 * t * t, 0.0, -0.5 * t * t], 1.0 / 120.0, 240, |_| 0.0);
        let d = differentiate(&[flight], 0.05);
        assert!(
            d.samples.len() > 200 && d.edge_samples_dropped >= 10,
            "{} {}",
            d.samples.len(),
            d.edge_samples_dropped
        );
        for s in &d.samples {
            assert!((s.velocity.x - (2.0 + 3.0 * s.t_s)).abs() < 1e-8);
            assert!((s.acceleration.x - 3.0).abs() < 1e-6 && (s.acceleration.z + 1.0).abs() < 1e-6);
        }
        // Every used window lies inside the log.
        assert!(
            d.samples.first().unwrap().t_s >= 0.05 - 1e-9
                && d.samples.last().unwrap().t_s <= 239.0 / 120.0 - 0.05 + 1e-9
        );
    }

    #[test]
    fn the_noise_estimate_recovers_the_position_noise() {
        // Deterministic pseudo-noise with standard deviation 1e-3.
        let noise = |k: usize| 1e-3 * 3f64.sqrt() * (((k * 7919 + 13) % 1000) as f64 / 500.0 - 1.0);
        let flight = flight_of(|t| [0.2 * t, 0.0, 1.0], 0.005, 4000, noise);
        let d = differentiate(&[flight], 0.05);
        assert!((d.position_noise_m[0] - 1e-3).abs() < 1.5e-4, "{:?}", d.position_noise_m);
        assert!(d.acceleration_noise_m_s2[0] > 0.0 && d.position_noise_m[1] < 1e-12);
    }
}
