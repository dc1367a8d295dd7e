//! Sensor models: the motion-capture system (rate, noise, latency, latency
//! jitter, occluded frames) and the onboard gyro and attitude estimate the
//! firmware loop reads. Each draws from its own seeded generator, so a run is
//! deterministic for a given seed.

use std::collections::VecDeque;

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Deserialize;

use crate::state::FlightState;

/// Motion-capture settings.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MocapConfig {
    /// Frame rate, Hz.
    #[serde(default = "default_mocap_rate")]
    pub rate_hz: f64,
    /// Standard deviation of the position noise per axis, m.
    #[serde(default = "default_position_noise")]
    pub position_noise_m: f64,
    /// Standard deviation of the attitude noise per axis, rad.
    #[serde(default = "default_attitude_noise")]
    pub attitude_noise_rad: f64,
    /// Delay from capture to delivery, s.
    #[serde(default = "default_latency")]
    pub latency_s: f64,
    /// Largest extra delivery delay, s: each frame is late by a uniform draw
    /// in [0, this] on top of `latency_s`, never overtaking the frame before
    /// it (0: every frame exactly `latency_s` late).
    #[serde(default)]
    pub latency_jitter_s: f64,
    /// Share of frames delivered untracked (markers occluded), 0 to 1, each
    /// frame drawn independently (0: every frame tracked).
    #[serde(default)]
    pub occluded_fraction: f64,
}

fn default_mocap_rate() -> f64 {
    120.0
}
fn default_position_noise() -> f64 {
    2e-4
}
fn default_attitude_noise() -> f64 {
    2e-3
}
fn default_latency() -> f64 {
    0.005
}

impl Default for MocapConfig {
    fn default() -> Self {
        Self {
            rate_hz: default_mocap_rate(),
            position_noise_m: default_position_noise(),
            attitude_noise_rad: default_attitude_noise(),
            latency_s: default_latency(),
            latency_jitter_s: 0.0,
            occluded_fraction: 0.0,
        }
    }
}

/// Onboard sensing the firmware attitude loop reads.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnboardConfig {
    /// Standard deviation of the gyro noise per axis, rad/s.
    #[serde(default = "default_gyro_noise")]
    pub gyro_noise_rad_s: f64,
    /// Constant gyro bias, rad/s, body FLU.
    #[serde(default)]
    pub gyro_bias_rad_s: [f64; 3],
    /// Standard deviation of the onboard estimator's attitude error per axis, rad.
    #[serde(default = "default_estimate_noise")]
    pub attitude_noise_rad: f64,
}

fn default_gyro_noise() -> f64 {
    0.005
}
fn default_estimate_noise() -> f64 {
    0.001
}

impl Default for OnboardConfig {
    fn default() -> Self {
        Self {
            gyro_noise_rad_s: default_gyro_noise(),
            gyro_bias_rad_s: [0.0; 3],
            attitude_noise_rad: default_estimate_noise(),
        }
    }
}

/// One motion-capture frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    /// When the frame was captured, s of simulated time.
    pub capture_time_s: f64,
    /// When it is delivered, s of simulated time.
    pub delivery_time_s: f64,
    /// Measured position, m, world ENU.
    pub position: Vector3<f64>,
    /// Measured attitude, body FLU to world ENU.
    pub attitude: UnitQuaternion<f64>,
    /// Whether the body was tracked; an untracked (occluded) frame carries
    /// the last tracked frame's position and attitude, as Motive sends it
    /// (the measured ones if none was tracked yet).
    pub tracked: bool,
}

/// A small random rotation with `sigma` rad per axis.
fn rotation_noise(rng: &mut ChaCha8Rng, sigma: &Normal<f64>) -> UnitQuaternion<f64> {
    let axis_angle = Vector3::new(sigma.sample(rng), sigma.sample(rng), sigma.sample(rng));
    UnitQuaternion::from_scaled_axis(axis_angle)
}

fn normal(sigma: f64) -> Normal<f64> {
    Normal::new(0.0, sigma.max(0.0)).expect("a non-negative standard deviation")
}

/// The motion-capture system: samples the true state at its rate and
/// delivers each frame, in order, after its latency and jitter, occluded
/// frames untracked.
#[derive(Debug, Clone)]
pub struct Mocap {
    period_s: f64,
    latency_s: f64,
    latency_jitter_s: f64,
    occluded_fraction: f64,
    position_noise: Normal<f64>,
    attitude_noise: Normal<f64>,
    rng: ChaCha8Rng,
    frames_captured: u64,
    last_tracked: Option<(Vector3<f64>, UnitQuaternion<f64>)>,
    in_flight: VecDeque<MocapSample>,
}

impl Mocap {
    /// A motion-capture model with its own random stream from `seed`.
    pub fn new(config: &MocapConfig, seed: u64) -> Self {
        Self {
            period_s: 1.0 / config.rate_hz,
            latency_s: config.latency_s,
            latency_jitter_s: config.latency_jitter_s,
            occluded_fraction: config.occluded_fraction,
            position_noise: normal(config.position_noise_m),
            attitude_noise: normal(config.attitude_noise_rad),
            rng: ChaCha8Rng::seed_from_u64(seed),
            frames_captured: 0,
            last_tracked: None,
            in_flight: VecDeque::with_capacity(16),
        }
    }

    /// Called once per physics step at simulated time `t_s` with the true
    /// state: captures any frame due and returns the next frame whose
    /// delivery time has come.
    pub fn update(&mut self, t_s: f64, truth: &FlightState) -> Option<MocapSample> {
        let next_capture = self.frames_captured as f64 * self.period_s;
        if t_s + 1e-12 >= next_capture {
            let noise = Vector3::new(
                self.position_noise.sample(&mut self.rng),
                self.position_noise.sample(&mut self.rng),
                self.position_noise.sample(&mut self.rng),
            );
            let measured =
                (truth.position + noise, truth.attitude * rotation_noise(&mut self.rng, &self.attitude_noise));
            // Draws only for the effects configured, so plants without them keep their random stream.
            let jitter_s =
                if self.latency_jitter_s > 0.0 { self.rng.random_range(0.0..=self.latency_jitter_s) } else { 0.0 };
            let tracked = !(self.occluded_fraction > 0.0 && self.rng.random_bool(self.occluded_fraction));
            if tracked {
                self.last_tracked = Some(measured);
            }
            let (position, attitude) = if tracked { measured } else { self.last_tracked.unwrap_or(measured) };
            let earliest_s = self.in_flight.back().map_or(f64::NEG_INFINITY, |last| last.delivery_time_s);
            self.in_flight.push_back(MocapSample {
                capture_time_s: t_s,
                delivery_time_s: (t_s + self.latency_s + jitter_s).max(earliest_s),
                position,
                attitude,
                tracked,
            });
            self.frames_captured += 1;
        }
        match self.in_flight.front() {
            Some(frame) if frame.delivery_time_s <= t_s + 1e-12 => self.in_flight.pop_front(),
            _ => None,
        }
    }
}

/// What the firmware reads: gyro rates and the onboard attitude estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnboardReading {
    /// Gyro rates, rad/s, body FLU.
    pub gyro: Vector3<f64>,
    /// Estimated roll, pitch, yaw, rad (bus convention).
    pub euler: [f64; 3],
}

/// The onboard gyro and attitude estimate.
#[derive(Debug, Clone)]
pub struct Onboard {
    gyro_noise: Normal<f64>,
    gyro_bias: Vector3<f64>,
    attitude_noise: Normal<f64>,
    rng: ChaCha8Rng,
}

impl Onboard {
    /// Onboard sensing with its own random stream from `seed`.
    pub fn new(config: &OnboardConfig, seed: u64) -> Self {
        Self {
            gyro_noise: normal(config.gyro_noise_rad_s),
            gyro_bias: Vector3::from(config.gyro_bias_rad_s),
            attitude_noise: normal(config.attitude_noise_rad),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// One reading of the true state.
    pub fn read(&mut self, truth: &FlightState) -> OnboardReading {
        let noise = Vector3::new(
            self.gyro_noise.sample(&mut self.rng),
            self.gyro_noise.sample(&mut self.rng),
            self.gyro_noise.sample(&mut self.rng),
        );
        let estimate = truth.attitude * rotation_noise(&mut self.rng, &self.attitude_noise);
        let (roll, pitch, yaw) = estimate.euler_angles();
        OnboardReading { gyro: truth.body_rates + self.gyro_bias + noise, euler: [roll, pitch, yaw] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mocap_delivers_at_its_rate_after_its_latency() {
        let config = MocapConfig {
            rate_hz: 100.0,
            position_noise_m: 0.0,
            attitude_noise_rad: 0.0,
            latency_s: 0.005,
            ..MocapConfig::default()
        };
        let mut mocap = Mocap::new(&config, 1);
        let truth = FlightState::at_rest(Vector3::new(1.0, 2.0, 3.0));
        let delivered: Vec<_> = (0..1000).filter_map(|k| mocap.update(k as f64 * 1e-3, &truth)).collect();
        assert_eq!(delivered.len(), 100);
        assert!((delivered[0].delivery_time_s - 0.005).abs() < 1e-12 && delivered[1].capture_time_s > 0.0099);
        assert_eq!(delivered[0].position, truth.position);
        assert!(delivered.iter().all(|s| s.tracked));
    }

    /// Two seconds of a body climbing at 1 m/s seen at 120 Hz through `config`.
    fn climb(config: &MocapConfig, seed: u64) -> Vec<MocapSample> {
        let mut mocap = Mocap::new(config, seed);
        (0..2000)
            .filter_map(|k| {
                let t = k as f64 * 1e-3;
                mocap.update(t, &FlightState::at_rest(Vector3::new(0.0, 0.0, t)))
            })
            .collect()
    }

    #[test]
    fn jitter_delays_each_frame_within_its_bound_in_capture_order() {
        let config = MocapConfig { position_noise_m: 0.0, latency_jitter_s: 0.004, ..MocapConfig::default() };
        let frames = climb(&config, 5);
        assert!(frames.len() >= 238, "{} frames", frames.len());
        // The frame is handed over on the first 1 ms physics step at or after its delivery time.
        let late: Vec<f64> = frames.iter().map(|s| s.delivery_time_s - s.capture_time_s - config.latency_s).collect();
        assert!(late.iter().all(|&l| (-1e-9..=0.004 + 1e-9).contains(&l)), "{late:?}");
        let mean = late.iter().sum::<f64>() / late.len() as f64;
        assert!((mean - 0.002).abs() < 0.0005, "mean extra delay {mean} s");
        assert!(frames.windows(2).all(|w| w[1].capture_time_s > w[0].capture_time_s));
        assert!(frames.windows(2).all(|w| w[1].delivery_time_s >= w[0].delivery_time_s));
        assert_eq!(frames, climb(&config, 5), "the seed repeats the jitter");
    }

    #[test]
    fn occluded_frames_are_untracked_at_the_last_tracked_pose() {
        let config = MocapConfig { position_noise_m: 0.0, occluded_fraction: 0.2, ..MocapConfig::default() };
        let frames = climb(&config, 9);
        let occluded = frames.iter().filter(|s| !s.tracked).count();
        assert!((30..=65).contains(&occluded), "{occluded} of {} occluded", frames.len());
        for pair in frames.windows(2) {
            if pair[0].tracked && !pair[1].tracked {
                assert_eq!(pair[1].position, pair[0].position, "an occluded frame repeats the last tracked one");
            }
            if pair[1].tracked {
                assert!((pair[1].position.z - pair[1].capture_time_s).abs() < 1e-9, "tracked frames measure");
            }
        }
        assert_eq!(frames, climb(&config, 9), "the seed repeats the occlusions");
    }

    #[test]
    fn noise_has_its_configured_spread_and_the_seed_repeats_it() {
        let config = MocapConfig { rate_hz: 1000.0, position_noise_m: 0.01, ..MocapConfig::default() };
        let truth = FlightState::at_rest(Vector3::zeros());
        let run = |seed| -> Vec<f64> {
            let mut mocap = Mocap::new(&MocapConfig { latency_s: 0.0, ..config }, seed);
            (0..4000).filter_map(|k| mocap.update(k as f64 * 1e-3, &truth)).map(|s| s.position.x).collect()
        };
        let xs = run(7);
        let std = (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt();
        assert!((std - 0.01).abs() < 0.001, "{std}");
        assert_eq!(xs, run(7));
        assert_ne!(xs, run(8));
    }

    #[test]
    fn gyro_adds_its_bias() {
        let config =
            OnboardConfig { gyro_noise_rad_s: 0.0, gyro_bias_rad_s: [0.01, 0.0, -0.02], attitude_noise_rad: 0.0 };
        let reading = Onboard::new(&config, 3).read(&FlightState::at_rest(Vector3::zeros()));
        assert_eq!(reading.gyro, Vector3::new(0.01, 0.0, -0.02));
    }
}
