//! `flightstack experiment`.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;
use controller::{ControllerChoice, ControllerConfig};
use indicatif::{ProgressBar, ProgressStyle};
use sim_plant::plant_file::PlantConfig;
use waypointer::Mission;

use crate::experiment::{self, mission_sections, Experiment, SectionKind};

/// Arguments of `flightstack experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// Mission file [default: deploy/missions/ground-effect-cycles.toml].
    #[arg(long, value_name = "FILE")]
    mission: Option<PathBuf>,
    /// Controllers to fly, comma separated: pid, mrac-linear, mrac-rbf.
    #[arg(long, value_delimiter = ',', default_value = "pid,mrac-linear,mrac-rbf")]
    controllers: Vec<String>,
    /// Plant file [default: deploy/plants/thesis-ground-effect.toml, embedded].
    #[arg(long, value_name = "FILE")]
    plant: Option<PathBuf>,
    /// Controller file [default: deploy/controllers/thesis.toml, embedded].
    #[arg(long, value_name = "FILE")]
    controller_config: Option<PathBuf>,
    /// Keep the adaptive weights across touchdowns (the thesis's flaw, Fig. 5.6).
    #[arg(long)]
    no_reset: bool,
    /// Seed of the sensor noise (the same for every controller).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the results as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write PNG plots into DIR.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
}

/// Runs `flightstack experiment`.
pub fn run(args: ExperimentArgs) -> anyhow::Result<()> {
    let mission_path = args
        .mission
        .clone()
        .unwrap_or_else(|| super::repository_root().join("deploy/missions/ground-effect-cycles.toml"));
    let mission = Mission::load(&mission_path)?;
    let plant = match &args.plant {
        Some(path) => PlantConfig::load(path)?,
        None => PlantConfig::thesis_default(),
    };
    let mut controller = match &args.controller_config {
        Some(path) => ControllerConfig::load(path)?,
        None => ControllerConfig::thesis(),
    };
    if args.no_reset {
        controller.mrac.reset_on_touchdown = false;
    }
    let mut choices = Vec::new();
    for name in &args.controllers {
        match ControllerChoice::parse(name) {
            Some(choice) => choices.push(choice),
            None => bail!("--controllers: unknown controller `{name}` (known: pid, mrac-linear, mrac-rbf)"),
        }
    }
    let sections = mission_sections(&mission);
    let count = |kind| sections.iter().filter(|s| s.0 == kind).count();
    let experiment = Experiment { plant: &plant, mission: &mission, controller, choices, seed: args.seed };

    let total = mission.duration_s() * experiment.choices.len() as f64;
    let bar = ProgressBar::new(total.ceil() as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} simulated s ({elapsed})")
            .context("progress bar template")?,
    );
    bar.set_message(format!("flying {} controller(s)", experiment.choices.len()));
    let flights = experiment::run(&experiment, &|flown| bar.set_position(flown as u64));
    bar.finish_and_clear();

    println!(
        "mission {} ({} take-offs, {} landings), plant {}, seed {}",
        mission_path.display(),
        count(SectionKind::Takeoff),
        count(SectionKind::Landing),
        plant.source.display(),
        args.seed
    );
    experiment::print_table(&flights);
    for (choice, _, result) in &flights {
        let rise =
            result.first_takeoff_rise_vs_later_pct.map(|pct| format!("rise time {pct:+.1} % against the later ones"));
        let delay = result.first_takeoff_delay_s.zip(result.later_takeoffs_delay_s).map(|(first, later)| {
            format!("10 % of the step reached {first:.2} s after it, the later ones after {later:.2} s")
        });
        let said: Vec<String> = rise.into_iter().chain(delay).collect();
        if !said.is_empty() {
            println!("{}: first take-off {}", choice.name(), said.join("; "));
        }
    }
    if let Some(dir) = &args.report {
        for file in experiment::write_report(dir, &flights)? {
            println!("wrote {}", file.display());
        }
    }
    if let Some(file) = &args.json {
        let controllers: serde_json::Map<String, serde_json::Value> = flights
            .iter()
            .map(|(choice, _, result)| Ok((choice.name().to_string(), serde_json::to_value(result)?)))
            .collect::<Result<_, serde_json::Error>>()?;
        let json = serde_json::json!({
            "mission": mission_path.display().to_string(),
            "plant": plant.source.display().to_string(),
            "seed": args.seed,
            "reset_on_touchdown": experiment.controller.mrac.reset_on_touchdown,
            "controllers": controllers,
            "sections": { "takeoff": count(SectionKind::Takeoff), "landing": count(SectionKind::Landing) },
        });
        std::fs::write(file, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", file.display()))?;
        println!("wrote {}", file.display());
    }
    Ok(())
}
