//! `flightstack sim ...`.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Subcommand;
use controller::{ControllerChoice, ControllerConfig};
use indicatif::{ProgressBar, ProgressStyle};
use sim_plant::checks::run_checks;
use sim_plant::plant_file::PlantConfig;
use waypointer::Mission;

use experiment::fleet::FleetMember;
use experiment::record::{log_path, record_fleet, record_flight, LogFormat, Recording, WrittenLog};

fn parse_controller(name: &str) -> Result<ControllerChoice, String> {
    ControllerChoice::parse(name)
        .ok_or_else(|| format!("unknown controller `{name}` (known: pid, mrac-linear, mrac-rbf)"))
}

/// Subcommands of `flightstack sim`.
#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// Fly the plant with the firmware attitude loop in lockstep and print
    /// measured figures: hover PWM, a 10 degree roll step, the ground-effect
    /// ratio at Z/R = 1 and 2, and the real-time factor of a simulated minute.
    Check {
        /// Plant file [default: deploy/plants/thesis-ground-effect.toml, embedded].
        #[arg(long, value_name = "FILE")]
        plant: Option<PathBuf>,
        /// Seed of every random draw (sensor noise).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print a JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Fly a mission several times in lockstep with a truth plant and write
    /// one flight log per flight at the motion-capture rate (measured pose,
    /// motor PWM commands, battery voltage): data with effects the model
    /// lab is not told about. With --fleet, every vehicle of a fleet file in
    /// one airspace, each flight one MCAP recording holding them all.
    Record {
        /// The truth plant file.
        #[arg(long, value_name = "FILE", required_unless_present = "fleet", conflicts_with = "fleet")]
        plant: Option<PathBuf>,
        /// The mission file flown by every flight.
        #[arg(long, value_name = "FILE", required_unless_present = "fleet", conflicts_with = "fleet")]
        mission: Option<PathBuf>,
        /// A fleet file (or profile): its vehicles, each with its plant,
        /// mission, controller, seed and initial position, flown together in
        /// one airspace (flight i with each vehicle's seed + i).
        #[arg(long, value_name = "FILE")]
        fleet: Option<PathBuf>,
        /// How many flights (at least 1).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        flights: u32,
        /// Seed of flight 0's noise; flight i uses seed + i.
        #[arg(long, default_value_t = 1, conflicts_with = "fleet")]
        seed: u64,
        /// Directory the logs are written into (created if needed).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Log format [default: csv; with --fleet only mcap].
        #[arg(long, value_enum)]
        format: Option<LogFormat>,
        /// Altitude law: pid, mrac-linear or mrac-rbf.
        #[arg(long, default_value = "pid", value_parser = parse_controller, conflicts_with = "fleet")]
        controller: ControllerChoice,
    },
}

/// Runs a `flightstack sim` subcommand.
pub fn run(command: SimCommand) -> anyhow::Result<()> {
    match command {
        SimCommand::Record { fleet: Some(fleet), flights, out, format, .. } => {
            if format == Some(LogFormat::Csv) {
                bail!("--fleet writes one MCAP recording per flight holding every vehicle; a CSV log holds one");
            }
            record_fleet_flights(&fleet, flights, &out)
        }
        SimCommand::Record { plant, mission, flights, seed, out, format, controller, .. } => {
            let (Some(plant), Some(mission_file)) = (plant, mission) else {
                bail!("--plant and --mission are needed without --fleet");
            };
            let plant = PlantConfig::load(&plant)?;
            let format = format.unwrap_or(LogFormat::Csv);
            let mission = Mission::load(&mission_file)?;
            let recording = Recording {
                plant: &plant,
                mission: &mission,
                controller: ControllerConfig::thesis(),
                choice: controller,
                seed,
            };
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let bar = progress_bar(mission.duration_s() * f64::from(flights))?;
            let mut written = Vec::new();
            for index in 0..flights {
                bar.set_message(format!("flight {}/{flights}", index + 1));
                let done = mission.duration_s() * f64::from(index);
                let path = log_path(&out, index, format);
                let progress = |t: f64| bar.set_position((done + t) as u64);
                written.push(record_flight(&recording, index, format, &path, progress)?);
            }
            bar.finish_and_clear();
            println!(
                "flew {} {flights} time(s) with {} (seeds {seed}..{})",
                mission_file.display(),
                controller.name(),
                seed.wrapping_add(u64::from(flights - 1))
            );
            written.iter().for_each(print_written);
            Ok(())
        }
        SimCommand::Check { plant, seed, json } => {
            let config = match plant {
                Some(path) => PlantConfig::load(&path)?,
                None => PlantConfig::thesis_default(),
            };
            tracing::info!(plant = %config.source.display(), seed, "running the lockstep checks");
            let report = run_checks(&config, seed);
            let ratios = |pairs: &[(f64, f64)]| -> serde_json::Map<String, serde_json::Value> {
                pairs.iter().map(|(h, r)| (format!("{h}"), serde_json::json!(r))).collect()
            };
            if json {
                let out = serde_json::json!({
                    "plant": config.source.display().to_string(),
                    "seed": seed,
                    "hover_pwm": report.hover_pwm,
                    "hover_pwm_expected": report.hover_pwm_expected,
                    "roll_step_error_deg": report.roll_step_error_deg,
                    "ground_effect_ratio": ratios(&report.ground_effect_ratio),
                    "ground_effect_ratio_expected": ratios(&report.ground_effect_expected),
                    "real_time_factor": report.real_time_factor,
                });
                println!("{}", serde_json::to_string_pretty(&out)?);
            } else {
                println!("plant {} (seed {seed})", config.source.display());
                println!(
                    "hover PWM            {:>10.1}  (thrust map: {:.1})",
                    report.hover_pwm, report.hover_pwm_expected
                );
                println!("roll step error 1 s  {:>10.3} deg  (10 deg step)", report.roll_step_error_deg);
                for ((h, measured), (_, expected)) in
                    report.ground_effect_ratio.iter().zip(&report.ground_effect_expected)
                {
                    println!("F/F0 at Z/R = {h}      {measured:>10.4}  (eq 3.4: {expected:.4})");
                }
                println!("real-time factor     {:>10.0}x", report.real_time_factor);
            }
            Ok(())
        }
    }
}

/// `flights` flights of the fleet in `fleet_file` (one airspace), each
/// recorded into `out/flight-NNN.mcap`.
fn record_fleet_flights(fleet_file: &Path, flights: u32, out: &Path) -> anyhow::Result<()> {
    let profile = launch::profile::Profile::load(fleet_file)?;
    if profile.airspaces().len() > 1 {
        bail!(
            "{}: its vehicles fly in {} airspaces (NatNet streams); a fleet recording is one airspace",
            fleet_file.display(),
            profile.airspaces().len()
        );
    }
    let longest = profile.vehicles.iter().map(|v| v.mission.duration_s()).fold(0.0, f64::max);
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let bar = progress_bar(longest * f64::from(flights))?;
    let mut recordings = Vec::new();
    for index in 0..flights {
        bar.set_message(format!("flight {}/{flights}", index + 1));
        let members: Vec<FleetMember> = profile.vehicles.iter().map(|v| v.lockstep_member(u64::from(index))).collect();
        let done = longest * f64::from(index);
        let progress = |t: f64| bar.set_position((done + t) as u64);
        let min_separation_m = profile.separation.as_ref().map(|s| s.min_m);
        recordings.push(record_fleet(&members, min_separation_m, &log_path(out, index, LogFormat::Mcap), progress)?);
    }
    bar.finish_and_clear();
    let names: Vec<&str> = profile.vehicles.iter().map(|v| v.name.as_str()).collect();
    println!("flew {} {flights} time(s): {} in one airspace", fleet_file.display(), names.join(", "));
    for recording in &recordings {
        for (name, log) in &recording.vehicles {
            print!("{name}: ");
            print_written(log);
        }
        for c in &recording.collisions {
            let (a, b) = c.vehicles;
            println!("collision: {} and {} {:.3} m apart at {:.2} s", names[a], names[b], c.distance_m, c.time_s);
        }
    }
    Ok(())
}

fn progress_bar(simulated_s: f64) -> anyhow::Result<ProgressBar> {
    let bar = ProgressBar::new(simulated_s.ceil() as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} simulated s ({elapsed})")
            .context("progress bar template")?,
    );
    Ok(bar)
}

fn print_written(log: &WrittenLog) {
    println!(
        "wrote {}: {} frames over {:.1} s; z {:.3}..{:.3} m, horizontal speed up to {:.2} m/s, \
         thrust {:.2}..{:.2} x weight, vbat {:.3}..{:.3} V",
        log.path.display(),
        log.frames,
        log.duration_s,
        log.z_m.0,
        log.z_m.1,
        log.max_horizontal_speed_m_s,
        log.thrust_over_weight.0,
        log.thrust_over_weight.1,
        log.vbat_v.0,
        log.vbat_v.1
    );
}
