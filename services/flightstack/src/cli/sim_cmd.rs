//! `flightstack sim ...`.

use std::path::PathBuf;

use clap::Subcommand;
use sim_plant::checks::run_checks;
use sim_plant::plant_file::PlantConfig;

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
}

/// Runs a `flightstack sim` subcommand.
pub fn run(command: SimCommand) -> anyhow::Result<()> {
    match command {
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
