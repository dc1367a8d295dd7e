//! `waypointer`: the mission runner as a process. Waits for the first
//! tracked `<vehicle>/pose` (the start pose), then publishes
//! `<vehicle>/position-command` at 50 Hz on an absolute-deadline loop from
//! [`MissionRunner`], obeying land-now and emergency-stop events from
//! `<vehicle>/events`.

use std::path::PathBuf;
use std::time::Duration;

use clap::Parser;
use ipc_types::{
    node_with_prefix, open_publisher, open_subscriber, FlightEvent, FlightEventKind, Pose, PositionCommand,
    SampleHeader,
};
use runtime::DeadlineTimer;
use waypointer::{Mission, MissionRunner, StartPose};

/// Command line of the `waypointer` process.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    vehicle: runtime::VehicleArg,
    /// The mission file.
    #[arg(long)]
    mission: PathBuf,
    /// Command rate, Hz.
    #[arg(long, default_value_t = 50.0)]
    rate_hz: f64,
}

/// Yaw (rad) of a w, x, y, z quaternion, body FLU to world ENU.
fn yaw_of(q: &[f64; 4]) -> f64 {
    let [w, x, y, z] = *q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::shutdown::install();
    let args = Args::parse();
    anyhow::ensure!(args.rate_hz.is_finite() && args.rate_hz > 0.0, "--rate-hz must be above 0");
    let mission = Mission::load(&args.mission)?;
    let node = node_with_prefix("waypointer", None)?;
    let poses = open_subscriber::<Pose>(&node, &args.vehicle.name)?;
    let events = open_subscriber::<FlightEvent>(&node, &args.vehicle.name)?;
    let commands = open_publisher::<PositionCommand>(&node, &args.vehicle.name)?;

    tracing::info!(mission = %args.mission.display(), duration_s = mission.duration_s(), "waiting for the first pose");
    let start = loop {
        if runtime::shutdown::requested() {
            return Ok(());
        }
        match poses.latest()? {
            Some(pose) if pose.is_tracking_valid() => break pose,
            _ => std::thread::sleep(Duration::from_millis(5)),
        }
    };
    let [x_m, y_m, ground_z_m] = start.position_m;
    let mut runner =
        MissionRunner::new(mission, StartPose { x_m, y_m, yaw_rad: yaw_of(&start.orientation_wxyz), ground_z_m });
    tracing::info!(x_m, y_m, ground_z_m, "mission started");

    let mut timer = DeadlineTimer::at_rate_hz(args.rate_hz);
    let mut sequence = 0u64;
    while !runtime::shutdown::requested() {
        let tick = timer.wait();
        let t_s = tick.index as f64 * timer.period_s();
        events.drain(|event| match event.kind() {
            Ok(FlightEventKind::LandNow) => {
                tracing::warn!(t_s, "land now");
                runner.land_now(t_s);
            }
            Ok(FlightEventKind::EmergencyStop) => {
                tracing::warn!(t_s, "emergency stop");
                runner.emergency_stop();
            }
            Ok(FlightEventKind::Arm | FlightEventKind::Disarm) => {}
            Err(e) => tracing::warn!("ignored event: {e}"),
        })?;
        let command = runner.command_at(t_s, SampleHeader::now(sequence));
        if let Err(e) = commands.publish(command) {
            tracing::error!("position command not published: {e}");
        }
        sequence += 1;
    }
    tracing::info!(commands = sequence, missed_deadlines = timer.missed_count(), "stopped");
    Ok(())
}
