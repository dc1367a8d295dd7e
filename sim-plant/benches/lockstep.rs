//! Benchmark: a 60 s lockstep simulation (1 kHz physics, 500 Hz firmware,
//! sensors, the default plant's ground effect) against a baseline measured in
//! the same run: the bare rigid body (no effects) stepped 60 000 times with
//! fixed motor PWMs and no firmware or sensors.
//!
//! Prints median and p99 wall time, the real-time factor (target: >= 1000x)
//! and the ratio to the baseline. Run with `cargo bench -p sim-plant`.
//! A hand-written harness because the figures wanted (p99, a ratio to a
//! baseline of the same run, the real-time factor) are not what criterion prints.

use std::hint::black_box;
use std::time::{Duration, Instant};

use attitude_lqr::AttitudeCommand;
use nalgebra::Vector3;
use sim_plant::forces::ForceModel;
use sim_plant::lockstep::{Simulation, Start};
use sim_plant::plant::Plant;
use sim_plant::plant_file::PlantConfig;
use sim_plant::state::FlightState;

const SIMULATED_S: f64 = 60.0;
const RUNS: usize = 21;

fn lockstep_minute(config: &PlantConfig, seed: u64) -> Duration {
    let mut sim = Simulation::new(config, Start::Hovering { position: [0.0, 0.0, 1.0] }, seed);
    sim.set_command(AttitudeCommand { euler: [0.0; 3], thrust_pwm: config.vehicle.hover_pwm() as f32 });
    let started = Instant::now();
    sim.run_for(SIMULATED_S);
    let elapsed = started.elapsed();
    black_box(sim.plant().state());
    elapsed
}

fn bare_rigid_body_minute(config: &PlantConfig) -> Duration {
    let model = ForceModel::new(config.vehicle, vec![], config.floor_z_m);
    let hover = config.vehicle.hover_pwm();
    let mut plant = Plant::airborne(model, FlightState::at_rest(Vector3::new(0.0, 0.0, 1.0)), [hover; 4]);
    let started = Instant::now();
    for _ in 0..(SIMULATED_S * 1000.0) as usize {
        plant.step(1e-3, [hover as u16; 4]);
    }
    let elapsed = started.elapsed();
    black_box(plant.state());
    elapsed
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let config = PlantConfig::thesis_default();
    let mut lockstep = Vec::with_capacity(RUNS);
    let mut baseline = Vec::with_capacity(RUNS);
    // Interleave the two so machine noise falls on both alike.
    for run in 0..RUNS {
        lockstep.push(lockstep_minute(&config, run as u64));
        baseline.push(bare_rigid_body_minute(&config));
    }
    lockstep.sort();
    baseline.sort();
    let (median, p99) = (percentile(&lockstep, 0.5), percentile(&lockstep, 0.99));
    let (base_median, base_p99) = (percentile(&baseline, 0.5), percentile(&baseline, 0.99));
    let rtf = |d: Duration| SIMULATED_S / d.as_secs_f64();
    println!("lockstep 60 s (1 kHz physics, 500 Hz firmware, sensors, ground effect), {RUNS} runs:");
    println!(
        "  median {:>9.2} ms  p99 {:>9.2} ms  real-time factor median {:>7.0}x  p99 {:>7.0}x",
        ms(median),
        ms(p99),
        rtf(median),
        rtf(p99)
    );
    println!("baseline: bare rigid body, RK4 at 1 kHz, no effects/firmware/sensors:");
    println!(
        "  median {:>9.2} ms  p99 {:>9.2} ms  real-time factor median {:>7.0}x",
        ms(base_median),
        ms(base_p99),
        rtf(base_median)
    );
    println!("ratio lockstep / baseline (median): {:.2}", median.as_secs_f64() / base_median.as_secs_f64());
    let verdict = if rtf(median) >= 1000.0 { "meets" } else { "MISSES" };
    println!("target real-time factor >= 1000x: {verdict} (median {:.0}x)", rtf(median));
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
