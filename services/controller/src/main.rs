//! `controller`: the position controller as a process. A 200 Hz
//! absolute-deadline loop feeds every new `<vehicle>/pose` and the newest
//! `<vehicle>/position-command` to [`PositionController`], publishes
//! `<vehicle>/setpoint` and `<vehicle>/controller-telemetry`, and counts its
//! own deadline misses in the telemetry.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use controller::{ControllerChoice, ControllerConfig, PositionController};
use ipc_types::{
    node_with_prefix, open_publisher, open_subscriber, AttitudeSetpoint, ControllerTelemetry, Pose, PositionCommand,
    SampleHeader,
};
use runtime::DeadlineTimer;
use sim_plant::plant_file::PlantConfig;

/// Command line of the `controller` process.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    vehicle: runtime::VehicleArg,
    /// Altitude law: pid, mrac-linear or mrac-rbf.
    #[arg(long, default_value = "mrac-rbf")]
    controller: String,
    /// Controller file (gains, MRAC design, rate); the thesis's without it.
    #[arg(long)]
    controller_config: Option<PathBuf>,
    /// Plant file naming the vehicle file and the floor height; the embedded thesis plant without it.
    #[arg(long)]
    plant: Option<PathBuf>,
}

fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::shutdown::install();
    let args = Args::parse();
    let choice = ControllerChoice::parse(&args.controller)
        .with_context(|| format!("--controller {:?}: expected pid, mrac-linear or mrac-rbf", args.controller))?;
    let config = match &args.controller_config {
        Some(file) => ControllerConfig::load(file)?,
        None => ControllerConfig::thesis(),
    };
    let plant = match &args.plant {
        Some(file) => PlantConfig::load(file)?,
        None => PlantConfig::thesis_default(),
    };
    let ground_z = plant.floor_z_m + plant.vehicle.geometry.contact_offset_m;
    let node = node_with_prefix("controller", None)?;
    let poses = open_subscriber::<Pose>(&node, &args.vehicle.name)?;
    let commands = open_subscriber::<PositionCommand>(&node, &args.vehicle.name)?;
    let setpoints = open_publisher::<AttitudeSetpoint>(&node, &args.vehicle.name)?;
    let telemetry = open_publisher::<ControllerTelemetry>(&node, &args.vehicle.name)?;
    let mut law = PositionController::new(config.clone(), choice, &plant.vehicle, ground_z);
    tracing::info!(controller = choice.name(), rate_hz = config.rate_hz, "controlling");

    let mut timer = DeadlineTimer::at_rate_hz(config.rate_hz);
    let mut command = PositionCommand::default();
    let mut sequence = 0u64;
    while !runtime::shutdown::requested() {
        timer.wait();
        poses.drain(|pose| law.observe_pose(&pose))?;
        if let Some(newest) = commands.latest()? {
            command = newest;
        }
        let mut out = law.update(&command, SampleHeader::now(sequence));
        out.telemetry.deadline_misses = timer.missed_count();
        // A non-finite output is refused by the bus; the vehicle then keeps
        // the last setpoint until the firmware watchdog acts.
        for result in [setpoints.publish(out.setpoint), telemetry.publish(out.telemetry)] {
            if let Err(e) = result {
                tracing::error!("not published: {e}");
            }
        }
        sequence += 1;
    }
    tracing::info!(
        ticks = sequence,
        late_ticks = timer.late_count(),
        missed_deadlines = timer.missed_count(),
        "stopped"
    );
    Ok(())
}
