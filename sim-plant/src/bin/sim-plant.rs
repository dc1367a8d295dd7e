//! `sim-plant`: the plant simulator as a real-time process. Physics at the
//! plant file's rate (1 kHz) on an absolute-deadline loop, the firmware
//! attitude law at 500 Hz inside it (both from `lockstep::Simulation`),
//! attitude setpoints from `<vehicle>/setpoint`, `<vehicle>/vehicle-telemetry`
//! out, and motion capture served as NatNet frames over UDP, like Motive.

use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;

use anyhow::Context;
use attitude_lqr::AttitudeCommand;
use clap::Parser;
use ipc_types::{
    monotonic_now_ns, node_with_prefix, open_publisher, open_subscriber, AttitudeSetpoint, SampleHeader,
    VehicleTelemetry,
};
use runtime::DeadlineTimer;
use sim_plant::lockstep::{Simulation, Start};
use sim_plant::natnet_encode::{encode_frame, FrameTiming, MotiveBody};
use sim_plant::plant_file::PlantConfig;

/// The commander watchdog (Crazyflie firmware): no setpoint for this long
/// levels the vehicle, ns.
const LEVEL_AFTER_NS: u64 = 500_000_000;
/// No setpoint for this long stops the motors until the process restarts, ns.
const STOP_AFTER_NS: u64 = 2_000_000_000;

/// Command line of the `sim-plant` process.
#[derive(Debug, Parser)]
#[command(version, about)]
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
    /// Streaming id of the vehicle's rigid body.
    #[arg(long, default_value_t = 1)]
    rigid_body_id: i32,
    /// Vehicle telemetry rate, Hz (a divisor of the physics rate).
    #[arg(long, default_value_t = 100)]
    telemetry_hz: u32,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// The commander watchdog's verdict on a setpoint `age_ns` old.
fn watchdog(command: AttitudeCommand, age_ns: u64, stopped: &mut bool) -> AttitudeCommand {
    *stopped |= age_ns > STOP_AFTER_NS;
    if *stopped {
        AttitudeCommand { euler: [0.0; 3], thrust_pwm: 0.0 }
    } else if age_ns > LEVEL_AFTER_NS {
        AttitudeCommand { euler: [0.0, 0.0, command.euler[2]], ..command }
    } else {
        command
    }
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
        motor_pwm: sim.motor_command(),
    }
}

fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::shutdown::install();
    let args = Args::parse();
    let plant = match &args.plant {
        Some(file) => PlantConfig::load(file)?,
        None => PlantConfig::thesis_default(),
    };
    let physics_hz = plant.physics_rate_hz;
    anyhow::ensure!(
        args.telemetry_hz > 0 && physics_hz % args.telemetry_hz == 0,
        "--telemetry-hz {} must divide the physics rate {physics_hz} Hz",
        args.telemetry_hz
    );
    let node = node_with_prefix("sim-plant", None)?;
    let setpoints = open_subscriber::<AttitudeSetpoint>(&node, &args.vehicle.name)?;
    let telemetry_out = open_publisher::<VehicleTelemetry>(&node, &args.vehicle.name)?;
    let socket = UdpSocket::bind(args.natnet_bind).with_context(|| format!("bind {}", args.natnet_bind))?;
    tracing::info!(physics_hz, mocap_hz = plant.mocap.rate_hz, natnet = %args.natnet_target, "simulating in real time");

    let mut sim = Simulation::new(&plant, Start::OnFloor { x: 0.0, y: 0.0, yaw: 0.0 }, args.seed);
    let telemetry_every = u64::from(physics_hz / args.telemetry_hz);
    let mut timer = DeadlineTimer::at_rate_hz(f64::from(physics_hz));
    let start_ns = monotonic_now_ns();
    let (mut steps, mut frames, mut sent_telemetry) = (0u64, 0i32, 0u64);
    let mut command = AttitudeCommand { euler: [0.0; 3], thrust_pwm: 0.0 };
    let mut last_setpoint_ns: Option<u64> = None;
    let mut stopped = false;
    while !runtime::shutdown::requested() {
        let tick = timer.wait();
        let now_ns = monotonic_now_ns();
        if let Some(sp) = setpoints.latest()? {
            command = AttitudeCommand { euler: [sp.roll_rad, sp.pitch_rad, sp.yaw_rad], thrust_pwm: sp.thrust_pwm };
            last_setpoint_ns = Some(now_ns);
        }
        if let Some(since) = last_setpoint_ns {
            sim.set_command(watchdog(command, now_ns - since, &mut stopped));
        }
        // Simulated time is the time since the start (tick n ends step n): the
        // steps of deadlines the loop missed are caught up here.
        while steps < tick.index {
            if let Some(frame) = sim.step() {
                let timing = FrameTiming {
                    timestamp_s: frame.capture_time_s,
                    mid_exposure_ticks: start_ns + (frame.capture_time_s * 1e9) as u64,
                    transmit_ticks: monotonic_now_ns(),
                };
                let body = MotiveBody::from_enu(args.rigid_body_id, &frame.position, &frame.attitude, true);
                if let Err(e) = socket.send_to(&encode_frame(frames, &timing, &[body]), args.natnet_target) {
                    tracing::warn!("NatNet frame not sent: {e}");
                }
                frames = frames.wrapping_add(1);
            }
            steps += 1;
            if steps.is_multiple_of(telemetry_every) {
                telemetry_out.publish(telemetry(&sim, sent_telemetry))?;
                sent_telemetry += 1;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_watchdog_levels_then_stops_for_good() {
        let command = AttitudeCommand { euler: [0.1, 0.2, 0.3], thrust_pwm: 40000.0 };
        let mut stopped = false;
        assert_eq!(watchdog(command, 100_000_000, &mut stopped), command);
        let level = watchdog(command, 600_000_000, &mut stopped);
        assert_eq!((level.euler, level.thrust_pwm), ([0.0, 0.0, 0.3], 40000.0));
        assert_eq!(watchdog(command, 2_100_000_000, &mut stopped).thrust_pwm, 0.0);
        assert!(stopped);
        assert_eq!(watchdog(command, 0, &mut stopped).thrust_pwm, 0.0, "locked until restart");
    }
}
