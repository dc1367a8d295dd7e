//! `sim-plant`: the plant simulator as a real-time process. Physics at the
//! plant file's rate (1 kHz) on an absolute-deadline loop, the firmware
//! attitude law at 500 Hz inside it (both from `lockstep::Simulation`),
//! attitude setpoints from `<vehicle>/setpoint`, `<vehicle>/vehicle-telemetry`
//! out, motion capture served as NatNet frames over UDP, like Motive (with
//! any `--mocap-fault` injected into them), and the true state on
//! `<vehicle>/truth` (simulation only) for tests. When the setpoints stop
//! for 100 ms in flight the vehicle lands itself, as the Crazyflie's
//! high-level commander would (`onboard_land`; `--no-onboard-land` leaves it
//! to the commander watchdog).

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;
use attitude_lqr::AttitudeCommand;
use clap::Parser;
use ipc_types::{
    monotonic_now_ns, node_with_prefix, open_publisher, open_subscriber, AttitudeSetpoint, ProcessState, SampleHeader,
    SimTruth, VehicleTelemetry,
};
use runtime::DeadlineTimer;
use sim_io::mocap_fault::MocapFaultArgs;
use sim_io::motive::MotiveStream;
use sim_io::truth::{truth, DEFAULT_TRUTH_HZ};
use sim_plant::commander_watchdog::CommanderWatchdog;
use sim_plant::lockstep::{steps_per_sample, Simulation, Start};
use sim_plant::onboard_land::{OnboardLand, ENGAGE_AFTER_NS};
use sim_plant::plant_file::PlantConfig;

/// Command line of the `sim-plant` process.
#[derive(Debug, Parser)]
#[command(name = "sim-plant", version, about)]
struct Args {
    #[command(flatten)]
    vehicle: runtime::VehicleArg,
    /// Plant file; the embedded thesis plant without it.
    #[arg(long)]
    plant: Option<PathBuf>,
    /// Where the NatNet frames go (the mocap process's data port).
    #[arg(long, default_value = "127.0.0.1:1511")]
    natnet_target: SocketAddr,
    /// Local address the NatNet frames are sent from (the "server" address).
    #[arg(long, default_value = "127.0.0.1:0")]
    natnet_bind: SocketAddr,
    /// The simulated Motive's command port (NAT_CONNECT answered with
    /// SERVERINFO: NatNet 4.1, a 10 MHz clock); unicast frames then go out
    /// only to a connected client. Without it, frames go out unasked.
    #[arg(long)]
    natnet_command: Option<SocketAddr>,
    /// Streaming id of the vehicle's rigid body.
    #[arg(long, default_value_t = 1)]
    rigid_body_id: i32,
    /// Vehicle telemetry rate, Hz (a divisor of the physics rate).
    #[arg(long, default_value_t = 100)]
    telemetry_hz: u32,
    /// Rate of the true state on `<vehicle>/truth` (simulation only), Hz (a divisor of the physics rate).
    #[arg(long, default_value_t = DEFAULT_TRUTH_HZ)]
    truth_hz: u32,
    #[command(flatten)]
    mocap_fault: MocapFaultArgs,
    /// When the setpoints stop in flight, leave the vehicle to the firmware's
    /// commander watchdog (level after 500 ms, motors off after 2 s) instead
    /// of landing it onboard after 100 ms.
    #[arg(long)]
    no_onboard_land: bool,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn telemetry(sim: &Simulation, sequence: u64) -> VehicleTelemetry {
    let flight = &sim.plant().state().flight;
    let [roll, pitch, yaw] = flight.euler().map(|a| a as f32);
    VehicleTelemetry {
        header: SampleHeader::now(sequence),
        roll_rad: roll,
        pitch_rad: pitch,
        yaw_rad: yaw,
        body_rates_radps: [flight.body_rates.x as f32, flight.body_rates.y as f32, flight.body_rates.z as f32],
        battery_v: sim.plant().battery_voltage_v() as f32,
        link_quality: 1.0,
        link_latency_ms: 0.0,
        motor_pwm: sim.motor_command(),
    }
}

/// Runs the `sim-plant` process: its command line from this process's
/// arguments, until SIGINT/SIGTERM.
pub fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::realtime::apply_from_env();
    runtime::shutdown::install();
    let args = Args::parse();
    let plant = match &args.plant {
        Some(file) => PlantConfig::load(file)?,
        None => PlantConfig::thesis_default(),
    };
    let physics_hz = plant.physics_rate_hz;
    let telemetry_every =
        steps_per_sample("--telemetry-hz", args.telemetry_hz, physics_hz).map_err(anyhow::Error::msg)?;
    let truth_every = steps_per_sample("--truth-hz", args.truth_hz, physics_hz).map_err(anyhow::Error::msg)?;
    let mocap_fault = args.mocap_fault.fault().map_err(anyhow::Error::msg)?;
    let node = node_with_prefix("sim-plant", None)?;
    let setpoints = open_subscriber::<AttitudeSetpoint>(&node, &args.vehicle.name)?;
    let telemetry_out = open_publisher::<VehicleTelemetry>(&node, &args.vehicle.name)?;
    let truth_out = open_publisher::<SimTruth>(&node, &args.vehicle.name)?;
    let mut heartbeat = runtime::HeartbeatSender::open(&node, &args.vehicle.name, "sim-plant")?;
    let start_ns = monotonic_now_ns();
    let mut natnet = MotiveStream::open(
        args.natnet_bind,
        args.natnet_target,
        args.natnet_command,
        args.rigid_body_id,
        start_ns,
        mocap_fault,
    )
    .with_context(|| {
        format!("NatNet sockets (frames from {}, command port {:?})", args.natnet_bind, args.natnet_command)
    })?;
    tracing::info!(
        physics_hz,
        mocap_hz = plant.mocap.rate_hz,
        natnet = %args.natnet_target,
        command = ?args.natnet_command,
        "simulating in real time"
    );
    if let Some(fault) = mocap_fault {
        tracing::warn!(?fault, "fault injection: motion capture");
    }

    let mut sim = Simulation::new(&plant, Start::OnFloor { x: 0.0, y: 0.0, yaw: 0.0 }, args.seed);
    let mut timer = DeadlineTimer::at_rate_hz(f64::from(physics_hz));
    let (mut steps, mut frames, mut sent_telemetry, mut sent_truth) = (0u64, 0u64, 0u64, 0u64);
    let mut command = AttitudeCommand { euler: [0.0; 3], thrust_pwm: 0.0 };
    let mut last_setpoint_ns: Option<u64> = None;
    let mut watchdog = CommanderWatchdog::default();
    let mut lander = OnboardLand::new(plant.vehicle.hover_pwm(), plant.floor_z_m);
    while !runtime::shutdown::requested() {
        let tick = timer.wait();
        heartbeat.beat(ProcessState::Running);
        let now_ns = monotonic_now_ns();
        if let Some(sp) = setpoints.latest()? {
            command = AttitudeCommand { euler: [sp.roll_rad, sp.pitch_rad, sp.yaw_rad], thrust_pwm: sp.thrust_pwm };
            last_setpoint_ns = Some(now_ns);
            lander.disengage();
        }
        if let Some(since) = last_setpoint_ns {
            let age_ns = now_ns - since;
            let flying = command.thrust_pwm > 0.0;
            if !args.no_onboard_land && flying && age_ns > ENGAGE_AFTER_NS && !lander.engaged() {
                lander.engage(sim.time_s());
                tracing::warn!(age_ms = age_ns / 1_000_000, "setpoints stopped in flight: landing onboard");
            }
            let flown = if lander.engaged() { lander.command(sim.time_s()) } else { watchdog.apply(command, age_ns) };
            sim.set_command(flown);
        }
        // Simulated time is the time since the start (tick n ends step n): the
        // steps of deadlines the loop missed are caught up here.
        while steps < tick.index {
            let frame = sim.step();
            if let Some(frame) = &frame {
                lander.observe(frame);
            }
            if frame.is_some_and(|frame| natnet.send(&frame, monotonic_now_ns())) {
                frames += 1;
            }
            steps += 1;
            if steps.is_multiple_of(telemetry_every) {
                telemetry_out.publish(telemetry(&sim, sent_telemetry))?;
                sent_telemetry += 1;
            }
            if steps.is_multiple_of(truth_every) {
                truth_out.publish(truth(&sim, SampleHeader::new(start_ns + sim.time_ns(), sent_truth)))?;
                sent_truth += 1;
            }
        }
    }
    tracing::info!(
        simulated_s = format!("{:.2}", sim.time_s()),
        late_ticks = timer.late_count(),
        missed_deadlines = timer.missed_count(),
        frames,
        "stopped"
    );
    Ok(())
}
