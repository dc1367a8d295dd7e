//! `waypointer`: the mission runner as a process. Averages the resting
//! vehicle's first [`START_POSES`] tracked `<vehicle>/pose`s into the start
//! pose (one sample would put its noise into every commanded height), then publishes
//! `<vehicle>/position-command` at 50 Hz on an absolute-deadline loop from
//! [`MissionRunner`], obeying land-now and emergency-stop events from
//! `<vehicle>/events`.

use std::path::PathBuf;
use std::time::Duration;

use crate::{Mission, MissionRunner, StartPoseEstimate, START_POSES};
use clap::Parser;
use ipc_types::{
    node_with_prefix, open_publisher, open_subscriber, FlightEvent, FlightEventKind, Pose, PositionCommand,
    ProcessState, SampleHeader,
};
use runtime::DeadlineTimer;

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

/// Runs the `waypointer` process: its command line from this process's
/// arguments, until SIGINT/SIGTERM.
pub fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::realtime::apply_from_env();
    runtime::shutdown::install();
    let args = Args::parse();
    anyhow::ensure!(args.rate_hz.is_finite() && args.rate_hz > 0.0, "--rate-hz must be above 0");
    let mission = Mission::load(&args.mission)?;
    let node = node_with_prefix("waypointer", None)?;
    let poses = open_subscriber::<Pose>(&node, &args.vehicle.name)?;
    let events = open_subscriber::<FlightEvent>(&node, &args.vehicle.name)?;
    let commands = open_publisher::<PositionCommand>(&node, &args.vehicle.name)?;
    let mut heartbeat = runtime::HeartbeatSender::open(&node, &args.vehicle.name, "waypointer")?;

    tracing::info!(
        mission = %args.mission.display(),
        duration_s = mission.duration_s(),
        "waiting for {START_POSES} tracked poses of the resting vehicle"
    );
    let mut resting = StartPoseEstimate::default();
    while resting.count() < START_POSES {
        if runtime::shutdown::requested() {
            return Ok(());
        }
        heartbeat.beat(ProcessState::Starting);
        poses.drain(|pose| {
            if pose.is_tracking_valid() {
                resting.add(pose.position_m, pose.yaw_rad());
            }
        })?;
        std::thread::sleep(Duration::from_millis(2));
    }
    let start = resting.estimate().expect("poses were averaged");
    let mut runner = MissionRunner::new(mission, start);
    tracing::info!(x_m = start.x_m, y_m = start.y_m, ground_z_m = start.ground_z_m, "mission started");

    let mut timer = DeadlineTimer::at_rate_hz(args.rate_hz);
    let mut sequence = 0u64;
    let mut vehicle_xy_m = None;
    while !runtime::shutdown::requested() {
        let tick = timer.wait();
        poses.drain(|pose| {
            if pose.is_tracking_valid() {
                vehicle_xy_m = Some([pose.position_m[0], pose.position_m[1]]);
            }
        })?;
        heartbeat.beat(ProcessState::Running);
        let t_s = tick.index as f64 * timer.period_s();
        events.drain(|event| match event.kind() {
            Ok(FlightEventKind::LandNow) => {
                tracing::warn!(t_s, ?vehicle_xy_m, "land now, where the vehicle is");
                runner.land_now(t_s, vehicle_xy_m);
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
