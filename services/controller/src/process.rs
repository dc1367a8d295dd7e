//! `controller`: the supervised position controller as a process. A loop
//! woken by its 200 Hz absolute deadlines and (with `compute_on =
//! "pose-and-deadline"`) by every new `<vehicle>/pose` feeds the poses and
//! the newest `<vehicle>/position-command` to [`SupervisedController`], with the
//! operator's `<vehicle>/events` and the battery and link from
//! `<vehicle>/vehicle-telemetry`; publishes `<vehicle>/setpoint`,
//! `<vehicle>/controller-telemetry` and `<vehicle>/failsafe`. Each step's
//! setpoint and telemetry carry its pose's timestamp, what woke it and how
//! long it took from the wake-up; the telemetry counts missed deadlines. In a
//! fleet it watches its neighbours' `<neighbour>/pose` for the separation.

use std::ops::ControlFlow;
use std::path::PathBuf;

use crate::config::ComputeOn;
use crate::pose_gate::PoseVerdict;
use crate::{ControllerChoice, ControllerConfig, ExternalInputs, SupervisedController};
use anyhow::Context;
use clap::Parser;
use failsafe::{Geofence, OperatorRequest};
use ipc_types::{
    monotonic_now_ns, node_with_prefix, open_listener, open_publisher, open_subscriber, AttitudeSetpoint, BusListener,
    ComputeTrigger, ControllerTelemetry, FailsafeState, FlightEvent, FlightEventKind, Heartbeat, Pose, PositionCommand,
    ProcessState, SampleHeader, VehicleTelemetry,
};
use runtime::DeadlineTimer;
use vehicle::VehicleParams;

/// Vehicle telemetry silent for this long means the link to the vehicle is lost, ns.
const LINK_SILENT_NS: u64 = 500_000_000;

/// The processes the flight cannot do without: their heartbeats are watched
/// (from the first one heard) and the oldest newest one goes to the supervisor.
const FLIGHT_CRITICAL: [&str; 4] = ["mocap", "waypointer", "sim-plant", "radio"];

/// Command line of the `controller` process.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    vehicle: runtime::VehicleArg,
    /// Altitude law: pid, mrac-linear or mrac-rbf.
    #[arg(long, default_value = "mrac-rbf")]
    controller: String,
    /// Controller file (gains, MRAC design, rate, pose gate, failsafe limits); the thesis's without it.
    #[arg(long)]
    controller_config: Option<PathBuf>,
    /// Vehicle file (mass, thrust map, geometry); the embedded thesis vehicle without it.
    #[arg(long)]
    vehicle_file: Option<PathBuf>,
    /// Height of the floor the vehicle stands on, m (world ENU).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    floor_z_m: f64,
    /// Geofence as JSON, `{"min_m":[x,y,z],"max_m":[x,y,z],"hard_margin_m":m,"max_speed_m_s":v}`
    /// (world ENU, m; `flightstack launch` passes the profile's); none without it.
    #[arg(long, value_parser = parse_geofence)]
    geofence: Option<Geofence>,
    /// Another vehicle of the fleet in the same airspace, whose
    /// `<neighbour>/pose` is watched (repeat for each); with
    /// `--min-separation-m` (`flightstack launch` passes a fleet's).
    #[arg(long = "neighbour", value_name = "VEHICLE", requires = "min_separation_m")]
    neighbours: Vec<String>,
    /// The fleet's minimum separation, m between centres: a neighbour closer
    /// than this makes the failsafe hold the vehicle where it is (the
    /// neighbour below it, or at its height with a name sorting after its
    /// own) or land it.
    #[arg(long, value_parser = parse_separation)]
    min_separation_m: Option<f64>,
}

fn parse_separation(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(m) if m.is_finite() && m > 0.0 => Ok(m),
        _ => Err(format!("{text:?} is not a distance above 0 m")),
    }
}

fn parse_geofence(text: &str) -> Result<Geofence, String> {
    let fence: Geofence = serde_json::from_str(text).map_err(|e| format!("not a geofence: {e}"))?;
    fence.check().map_err(|(key, reason)| format!("{key}: {reason}"))?;
    Ok(fence)
}

/// Runs the `controller` process: its command line from this process's
/// arguments, until SIGINT/SIGTERM.
pub fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::realtime::apply_from_env();
    runtime::shutdown::install();
    let args = Args::parse();
    let choice = ControllerChoice::parse(&args.controller)
        .with_context(|| format!("--controller {:?}: expected pid, mrac-linear or mrac-rbf", args.controller))?;
    let config = match &args.controller_config {
        Some(file) => ControllerConfig::load(file)?,
        None => ControllerConfig::thesis(),
    };
    let vehicle_params = match &args.vehicle_file {
        Some(file) => VehicleParams::load(file)?,
        None => VehicleParams::thesis(),
    };
    anyhow::ensure!(args.floor_z_m.is_finite(), "--floor-z-m must be a finite height, got {}", args.floor_z_m);
    let ground_z = args.floor_z_m + vehicle_params.geometry.contact_offset_m;
    let vehicle = &args.vehicle.name;
    anyhow::ensure!(
        !args.neighbours.contains(vehicle),
        "--neighbour {vehicle}: a vehicle is not its own neighbour (its poses would bar its own landing)"
    );
    let node = node_with_prefix("controller", None)?;
    let poses = open_subscriber::<Pose>(&node, vehicle)?;
    let commands = open_subscriber::<PositionCommand>(&node, vehicle)?;
    let events = open_subscriber::<FlightEvent>(&node, vehicle)?;
    let vehicle_telemetry = open_subscriber::<VehicleTelemetry>(&node, vehicle)?;
    let heartbeats = open_subscriber::<Heartbeat>(&node, vehicle)?;
    let setpoints = open_publisher::<AttitudeSetpoint>(&node, vehicle)?;
    let telemetry = open_publisher::<ControllerTelemetry>(&node, vehicle)?;
    let failsafe_out = open_publisher::<FailsafeState>(&node, vehicle)?;
    let mut heartbeat = runtime::HeartbeatSender::open(&node, vehicle, "controller")?;
    let mut law = SupervisedController::new(config.clone(), choice, &vehicle_params, ground_z, args.geofence);
    let neighbour_poses =
        args.neighbours.iter().map(|n| open_subscriber::<Pose>(&node, n)).collect::<Result<Vec<_>, _>>()?;
    if let Some(min_m) = args.min_separation_m {
        // At one height the vehicle whose name sorts first holds; the others give way and land.
        law = law.with_separation(min_m, args.neighbours.iter().map(|n| n > vehicle).collect());
    }
    tracing::info!(
        controller = choice.name(),
        rate_hz = config.rate_hz,
        geofence = ?args.geofence,
        neighbours = ?args.neighbours,
        min_separation_m = ?args.min_separation_m,
        "controlling"
    );

    // With poses as a trigger the loop also wakes on the pose stream's event.
    let pose_listener = match config.compute_on {
        ComputeOn::PoseAndDeadline => Some(open_listener::<Pose>(&node, vehicle)?),
        ComputeOn::Deadline => None,
    };
    let wake_on: Vec<&BusListener> = pose_listener.iter().collect();
    // Its first deadline is now: the bus is open, the loop starts at once.
    let mut timer = DeadlineTimer::at_rate_hz(config.rate_hz);
    let mut command: Option<PositionCommand> = None;
    let mut newest_vehicle: Option<VehicleTelemetry> = None;
    let mut heard: [Option<u64>; FLIGHT_CRITICAL.len()] = [None; FLIGHT_CRITICAL.len()];
    let mut last_action = law.decision().action;
    let mut unpublished = 0u64;
    let mut sequence = 0u64;
    runtime::wake_loop(&wake_on, &mut timer, |wake| -> anyhow::Result<ControlFlow<()>> {
        heartbeat.beat(ProcessState::Running);
        let mut fresh_pose = false;
        poses.drain(|pose| {
            fresh_pose |= law.observe_pose(&pose) == PoseVerdict::Usable;
        })?;
        // Between deadlines only a pose the law can use is worth a step.
        let trigger = match (wake.deadline, fresh_pose) {
            (Some(_), _) => ComputeTrigger::Deadline,
            (None, true) => ComputeTrigger::Pose,
            (None, false) => return Ok(ControlFlow::Continue(())),
        };
        if let Some(newest) = commands.latest()? {
            command = Some(newest);
        }
        for (i, neighbour) in neighbour_poses.iter().enumerate() {
            if let Some(pose) = neighbour.latest()? {
                law.observe_neighbour(i, &pose);
            }
        }
        if let Some(newest) = vehicle_telemetry.latest()? {
            newest_vehicle = Some(newest);
        }
        heartbeats.drain(|beat| {
            if let Some(i) = FLIGHT_CRITICAL.iter().position(|&p| p == beat.process_name()) {
                heard[i] = heard[i].max(Some(beat.header.timestamp_ns));
            }
        })?;
        let mut operator = None;
        events.drain(|event| match event.kind() {
            Ok(FlightEventKind::EmergencyStop) => operator = Some(OperatorRequest::EmergencyStop),
            Ok(FlightEventKind::LandNow) if operator.is_none() => operator = Some(OperatorRequest::LandNow),
            Ok(_) => {}
            Err(e) => tracing::warn!("ignored event: {e}"),
        })?;
        let header = SampleHeader::new(wake.woke_ns, sequence);
        let external = ExternalInputs {
            heartbeat_age_ns: heard.iter().flatten().min().map(|&t| header.timestamp_ns.saturating_sub(t)),
            link_lost: newest_vehicle
                .is_some_and(|t| header.timestamp_ns.saturating_sub(t.header.timestamp_ns) > LINK_SILENT_NS),
            battery_v: newest_vehicle.map(|t| f64::from(t.battery_v)),
            operator,
        };
        let mut out = law.update(command.as_ref(), header, &external);
        let compute_ns = monotonic_now_ns().saturating_sub(wake.woke_ns);
        out.control.setpoint.compute_ns = compute_ns;
        out.control.telemetry.compute_ns = compute_ns;
        out.control.telemetry.trigger = trigger.as_u8();
        out.control.telemetry.deadline_misses = wake.missed_deadlines;
        let decision = law.decision();
        if decision.action != last_action {
            tracing::warn!(action = ?decision.action, reason = ?decision.reason, "failsafe");
            last_action = decision.action;
        }
        // The law's non-finite output never gets here: the supervised
        // controller flies the blind descent instead. Telemetry that still
        // holds one (weights gone to NaN) is refused by the bus and logged.
        let results = [
            setpoints.publish(out.control.setpoint),
            telemetry.publish(out.control.telemetry),
            failsafe_out.publish(out.failsafe),
        ];
        for result in results {
            if let Err(e) = result {
                // Every tick would be a flood: the 1st, 2nd, 4th, 8th... failure.
                unpublished += 1;
                if unpublished.is_power_of_two() {
                    tracing::error!(failures = unpublished, "not published: {e}");
                }
            }
        }
        sequence += 1;
        Ok(ControlFlow::Continue(()))
    })?;
    tracing::info!(
        steps = sequence,
        late_ticks = timer.late_count(),
        missed_deadlines = timer.missed_count(),
        "stopped"
    );
    Ok(())
}
