//! `flightstack sim record`: a mission flown several times in lockstep with a
//! truth plant, each flight written at the motion-capture rate as a real
//! lab's logger would write it, either as a log in the model lab's CSV schema
//! (`model_lab::csv_log`) or as a flightstack MCAP recording (`pose` and
//! `vehicle-telemetry` streams of vehicle [`RECORDED_VEHICLE`], as the
//! recorder process writes them); or a fleet flown in one airspace
//! ([`crate::fleet`]), written as one MCAP recording holding every vehicle's
//! streams under its name (`cf1/pose`, `cf2/pose`, ...). The CSV columns:
//!
//! - `t`: the frame's capture time, s of simulated time (0 at the start);
//! - `x, y, z, qw..qz`: the measured pose, with the plant's motion-capture
//!   noise, rate and latency;
//! - `m1..m4`: the firmware's motor PWM commands at the capture instant;
//! - `vbat`: the plant's battery terminal voltage at the capture instant plus
//!   Gaussian measurement noise of [`VBAT_NOISE_V`] (seeded).
//!
//! A log says nothing of the plant's effects: that is what the model lab must find.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::Context;
use controller::{ControllerChoice, ControllerConfig};
use ipc_types::{SampleHeader, VehicleTelemetry};
use model_lab::csv_log::CsvLogWriter;
use model_lab::dataset::LogSample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use recorder::{AnySample, McapRecorder};
use sim_plant::plant_file::PlantConfig;
use waypointer::Mission;

use sim_plant::fleet::Collision;

use super::fleet::{fly_fleet, FleetMember};
use super::flight::{fly_observed, pose_from, FlightSetup, FrameRecord};

/// The vehicle name MCAP recordings are written for (the processes' default).
pub const RECORDED_VEHICLE: &str = "cf1";

/// Standard deviation of the logged battery voltage's noise, V (the
/// Crazyflie's `pm.vbat` reads to about 10 mV).
pub const VBAT_NOISE_V: f64 = 0.005;

/// Mixed into the seed of the voltage noise so it draws apart from the sensors.
const VBAT_SEED_SALT: u64 = 0x7662_6174_5f6e_6f69;

/// Horizontal speed is estimated over this time span, s.
const SPEED_SPAN_S: f64 = 0.1;

/// Log formats `sim record` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// The model lab's CSV schema, one `flight-NNN.csv` per flight.
    Csv,
    /// Flightstack MCAP recordings, one `flight-NNN.mcap` per flight.
    Mcap,
}

/// What to record.
#[derive(Debug, Clone)]
pub struct Recording<'a> {
    /// The truth plant.
    pub plant: &'a PlantConfig,
    /// The mission flown by every flight.
    pub mission: &'a Mission,
    /// The controller file.
    pub controller: ControllerConfig,
    /// Which altitude law.
    pub choice: ControllerChoice,
    /// Seed of flight 0; flight i uses seed + i.
    pub seed: u64,
}

/// One written log and what it spans.
#[derive(Debug, Clone, PartialEq)]
pub struct WrittenLog {
    /// The file.
    pub path: PathBuf,
    /// Motion-capture frames (rows).
    pub frames: usize,
    /// Time covered, s.
    pub duration_s: f64,
    /// Lowest and highest measured z, m.
    pub z_m: (f64, f64),
    /// Highest horizontal speed of the measured positions over 0.1 s, m/s.
    pub max_horizontal_speed_m_s: f64,
    /// Lowest and highest commanded thrust (nominal thrust map) over the vehicle's weight.
    pub thrust_over_weight: (f64, f64),
    /// Lowest and highest logged battery voltage, V.
    pub vbat_v: (f64, f64),
}

/// The log file of flight `index` in `dir`: `flight-000.csv` (or `.mcap`), ...
pub fn log_path(dir: &Path, index: u32, format: LogFormat) -> PathBuf {
    let extension = match format {
        LogFormat::Csv => "csv",
        LogFormat::Mcap => "mcap",
    };
    dir.join(format!("flight-{index:03}.{extension}"))
}

/// Flies flight `index` of `recording` and writes its log to `path` in
/// `format`; `progress` receives the simulated seconds flown.
pub fn record_flight(
    recording: &Recording,
    index: u32,
    format: LogFormat,
    path: &Path,
    progress: impl FnMut(f64),
) -> anyhow::Result<WrittenLog> {
    let seed = recording.seed.wrapping_add(u64::from(index));
    let setup = FlightSetup {
        plant: recording.plant,
        controller: recording.controller.clone(),
        choice: recording.choice,
        mission: recording.mission,
        seed,
    };
    let mut log = FrameLog::new(seed);
    fly_observed(&setup, progress, |r: &FrameRecord| log.push(r));
    match format {
        LogFormat::Csv => write_csv(recording, seed, index, path, &log.samples)?,
        LogFormat::Mcap => write_mcap(path, &[(RECORDED_VEHICLE, &log)])?,
    }
    summarize(path, &log.samples, recording.plant).with_context(|| format!("{}: no frames recorded", path.display()))
}

/// What a fleet recording holds.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetRecording {
    /// Each vehicle's name and what its streams span, in fleet order (every
    /// log's `path` is the one recording).
    pub vehicles: Vec<(String, WrittenLog)>,
    /// Every contact between two vehicles during the flight.
    pub collisions: Vec<Collision>,
}

/// Flies `members` in one airspace, each failsafe watching the others for
/// `min_separation_m` when given ([`fly_fleet`]), and writes every vehicle's
/// streams, under its name, into one MCAP recording at `path` (each vehicle's
/// logged voltage noise seeded by its own seed); `progress` receives the
/// simulated seconds flown.
pub fn record_fleet(
    members: &[FleetMember],
    min_separation_m: Option<f64>,
    path: &Path,
    progress: impl FnMut(f64),
) -> anyhow::Result<FleetRecording> {
    let mut logs: Vec<FrameLog> = members.iter().map(|m| FrameLog::new(m.setup.seed)).collect();
    let flown = fly_fleet(members, min_separation_m, progress, |i, r| logs[i].push(r))?;
    let named: Vec<(&str, &FrameLog)> = members.iter().map(|m| m.name.as_str()).zip(&logs).collect();
    write_mcap(path, &named)?;
    let vehicles = members
        .iter()
        .zip(&logs)
        .map(|(m, log)| {
            let written = summarize(path, &log.samples, m.setup.plant)
                .with_context(|| format!("{}: no frames of {} recorded", path.display(), m.name))?;
            Ok((m.name.clone(), written))
        })
        .collect::<anyhow::Result<_>>()?;
    Ok(FleetRecording { vehicles, collisions: flown.collisions })
}

/// One vehicle's delivered frames as a logger records them: each frame
/// with its log sample, whose battery voltage carries the logger's noise
/// ([`VBAT_NOISE_V`], seeded).
struct FrameLog {
    rng: ChaCha8Rng,
    noise: Normal<f64>,
    frames: Vec<FrameRecord>,
    samples: Vec<LogSample>,
}

impl FrameLog {
    /// An empty log whose voltage noise draws from `seed`.
    fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed ^ VBAT_SEED_SALT),
            noise: Normal::new(0.0, VBAT_NOISE_V).expect("a positive standard deviation"),
            frames: Vec::new(),
            samples: Vec::new(),
        }
    }

    fn push(&mut self, r: &FrameRecord) {
        self.frames.push(*r);
        self.samples.push(LogSample {
            t_s: r.frame.capture_time_s,
            position: r.frame.position,
            attitude: r.frame.attitude,
            pwm: r.vehicle.motor_pwm.map(f64::from),
            vbat: Some(r.vehicle.battery_voltage_v + self.noise.sample(&mut self.rng)),
        });
    }

    /// What the recorder writes of each frame, with the time it was received
    /// (its delivery), ns: a `pose` sample stamped with its capture time and
    /// a `vehicle-telemetry` sample of the same instant (onboard estimate,
    /// motor commands, the logged voltage).
    fn messages(&self) -> impl Iterator<Item = (u64, AnySample)> + '_ {
        (0u64..).zip(self.frames.iter().zip(&self.samples)).flat_map(|(sequence, (record, sample))| {
            let pose = pose_from(&record.frame, sequence);
            let received_ns = (record.frame.delivery_time_s * 1e9).round() as u64;
            let (euler, rates) = record.vehicle.onboard.map_or(([0.0; 3], [0.0; 3]), |r| (r.euler, r.gyro.into()));
            let telemetry = VehicleTelemetry {
                header: SampleHeader::new(pose.header.timestamp_ns, sequence),
                roll_rad: euler[0] as f32,
                pitch_rad: euler[1] as f32,
                yaw_rad: euler[2] as f32,
                body_rates_radps: rates.map(|r: f64| r as f32),
                battery_v: sample.vbat.unwrap_or_default() as f32,
                link_quality: 1.0,
                link_latency_ms: 0.0,
                motor_pwm: record.vehicle.motor_pwm,
            };
            [(received_ns, AnySample::Pose(pose)), (received_ns, AnySample::VehicleTelemetry(telemetry))]
        })
    }
}

fn write_csv(recording: &Recording, seed: u64, index: u32, path: &Path, samples: &[LogSample]) -> anyhow::Result<()> {
    let comments = [
        format!(
            "flightstack sim record: mission {}, controller {}, seed {seed}, flight {index}",
            recording.mission.name().unwrap_or("(unnamed)"),
            recording.choice.name()
        ),
        "t: capture time (s); x y z (m, world, z up); qw qx qy qz (body to world); m1..m4 PWM; vbat (V)".to_string(),
    ];
    let mut writer = CsvLogWriter::create(path, &comments)?;
    for sample in samples {
        writer.write(sample)?;
    }
    Ok(writer.finish()?)
}

/// Writes every vehicle's frames (name, log) under its name, all vehicles'
/// messages in the order they were received.
fn write_mcap(path: &Path, vehicles: &[(&str, &FrameLog)]) -> anyhow::Result<()> {
    let file = File::create(path).with_context(|| format!("{}: cannot write", path.display()))?;
    let mut mcap = McapRecorder::new(BufWriter::new(file))?;
    let mut messages: Vec<(u64, &str, AnySample)> = vehicles
        .iter()
        .flat_map(|(name, log)| log.messages().map(move |(received_ns, sample)| (received_ns, *name, sample)))
        .collect();
    messages.sort_by_key(|(received_ns, _, _)| *received_ns);
    for (received_ns, vehicle, sample) in &messages {
        mcap.write(vehicle, sample, *received_ns)?;
    }
    mcap.finish()?;
    Ok(())
}

fn summarize(path: &Path, samples: &[LogSample], plant: &PlantConfig) -> Option<WrittenLog> {
    let (first, last) = (samples.first()?, samples.last()?);
    let range = |values: &mut dyn Iterator<Item = f64>| {
        values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    let span = ((SPEED_SPAN_S * plant.mocap.rate_hz).round() as usize).max(1);
    let max_horizontal_speed_m_s = samples
        .windows(span + 1)
        .map(|w| (w[span].position - w[0].position).xy().norm() / (w[span].t_s - w[0].t_s))
        .fold(0.0, f64::max);
    let thrust_map = &plant.vehicle.thrust_map;
    let thrust = |s: &LogSample| s.pwm.iter().map(|&p| thrust_map.thrust_n(p).max(0.0)).sum::<f64>();
    Some(WrittenLog {
        path: path.to_path_buf(),
        frames: samples.len(),
        duration_s: last.t_s - first.t_s,
        z_m: range(&mut samples.iter().map(|s| s.position.z)),
        max_horizontal_speed_m_s,
        thrust_over_weight: range(&mut samples.iter().map(|s| thrust(s) / plant.vehicle.weight_n())),
        vbat_v: range(&mut samples.iter().filter_map(|s| s.vbat)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recorded_flight_reads_back_alike_from_csv_and_mcap_with_nothing_of_the_plant() {
        let text = "name = \"hop\"\n[[segment]]\nkind = \"idle\"\nduration_s = 1.0\n\
                    [[segment]]\nkind = \"takeoff\"\nheight_m = 0.3\nduration_s = 3.0\n";
        let mission = Mission::from_toml(text, "hop.toml").unwrap();
        let plant = PlantConfig::thesis_default();
        let recording = Recording {
            plant: &plant,
            mission: &mission,
            controller: ControllerConfig::thesis(),
            choice: ControllerChoice::Pid,
            seed: 7,
        };
        let dir = std::env::temp_dir().join(format!("flightstack-record-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = log_path(&dir, 0, LogFormat::Csv);
        let written = record_flight(&recording, 0, LogFormat::Csv, &path, |_| {}).unwrap();
        let mcap = dir.join("same-flight.mcap");
        let in_mcap = record_flight(&recording, 0, LogFormat::Mcap, &mcap, |_| {}).unwrap();
        assert_eq!(in_mcap.frames, written.frames);
        let flight = model_lab::csv_log::read_csv_log(&path, None).unwrap();
        let from_mcap = model_lab::mcap_log::read_mcap_log(&mcap, None).unwrap();
        assert_eq!(from_mcap.len(), flight.len(), "{:?}", from_mcap.notes);
        for (a, b) in flight.segments[0].samples.iter().zip(&from_mcap.segments[0].samples) {
            assert!((a.t_s - b.t_s).abs() < 1e-6 && (a.position - b.position).norm() < 1e-5, "{a:?} {b:?}");
            assert!(a.attitude.angle_to(&b.attitude) < 1e-6 && a.pwm == b.pwm, "{a:?} {b:?}");
            assert!((a.vbat.unwrap() - b.vbat.unwrap()).abs() < 1e-4, "{a:?} {b:?}");
        }
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(flight.segments.len(), 1, "{:?}", flight.notes);
        assert_eq!(flight.len(), written.frames);
        assert!((written.frames as f64 - 4.0 * plant.mocap.rate_hz).abs() <= 2.0, "{written:?}");
        assert!(!text.contains("ground") && !text.contains("thesis-ground-effect"), "the log names the plant");
        let samples = &flight.segments[0].samples;
        assert_eq!(samples[0].pwm, [0.0; 4], "motors off while idle");
        let last = samples.last().unwrap();
        assert!((last.position.z - 0.315).abs() < 0.02 && last.pwm.iter().all(|&p| p > 30000.0), "{last:?}");
        let nominal = sim_plant::plant::NOMINAL_BATTERY_VOLTAGE_V;
        assert!(samples.iter().all(|s| (s.vbat.unwrap() - nominal).abs() < 6.0 * VBAT_NOISE_V));
        assert!(written.max_horizontal_speed_m_s < 0.05 && written.z_m.1 > 0.3, "{written:?}");
    }
}
