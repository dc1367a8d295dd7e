//! `sim-plant`: the plant simulator as a real-time process, for one vehicle
//! or a fleet in one airspace (`--fleet`). Physics at the plant file's rate
//! (1 kHz) on an absolute-deadline loop, the firmware attitude law at 500 Hz
//! inside it (both from `lockstep::Simulation`; a fleet's in one
//! `sim_plant::fleet::Fleet`, with the downwash of each vehicle on those
//! below it and collisions logged), attitude setpoints from
//! `<vehicle>/setpoint`, `<vehicle>/vehicle-telemetry` out, motion capture
//! served as NatNet frames over UDP, like Motive (every body captured in a
//! step in one frame, with any `--mocap-fault` injected into them), and the
//! true state on `<vehicle>/truth` (simulation only) for tests. When a
//! vehicle's setpoints stop for 100 ms in flight it lands itself, as the
//! Crazyflie's high-level commander would (`onboard_land`;
//! `--no-onboard-land` leaves it to the commander watchdog). If `launch`
//! dies (SIGHUP, its parent-death signal) it flies on until every vehicle is
//! down with its motors off, then stops.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use ipc_types::{monotonic_now_ns, node_with_prefix, SampleHeader, VehicleTelemetry};
use runtime::DeadlineTimer;
use sim_io::mocap_fault::MocapFaultArgs;
use sim_io::motive::MotiveStream;
use sim_io::natnet_encode::NatNetEncoder;
use sim_io::truth::{truth, DEFAULT_TRUTH_HZ};
use sim_plant::fleet::{touching_distance_m, Fleet};
use sim_plant::lockstep::{steps_per_sample, Simulation, Start};
use sim_plant::plant_file::PlantConfig;

use crate::member::{FleetMember, Member};

/// Command line of the `sim-plant` process.
#[derive(Debug, Parser)]
#[command(name = "sim-plant", version, about)]
struct Args {
    #[command(flatten)]
    vehicle: runtime::VehicleArg,
    /// Plant file; the embedded thesis plant without it.
    #[arg(long)]
    plant: Option<PathBuf>,
    /// A fleet in one airspace instead of `--vehicle`, `--plant`,
    /// `--rigid-body-id` and `--seed`: a JSON list of vehicles, each
    /// `{"vehicle": "cf1", "plant": "plants/p.toml", "rigid_body_id": 1,
    /// "start_m": [x, y], "seed": 1}` (`plant` may be left out: the embedded
    /// thesis plant), resting on the floor at `start_m` (m, world ENU).
    #[arg(long, value_name = "JSON", conflicts_with_all = ["plant", "rigid_body_id", "seed"])]
    fleet: Option<String>,
    /// Two vehicles of a fleet whose centres come closer than this collide
    /// (logged as an error, with both names and the distance), m; without
    /// it, twice the largest vehicle's rotor reach (arm plus rotor radius).
    #[arg(long)]
    collision_distance_m: Option<f64>,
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

/// The vehicle telemetry of `sim` now, numbered by its sender.
fn telemetry(sim: &Simulation) -> impl FnOnce(u64) -> VehicleTelemetry + '_ {
    move |sequence| {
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
}

impl Args {
    /// The vehicles to simulate: the `--fleet` list, or the one vehicle of
    /// `--vehicle`, `--plant`, `--rigid-body-id` and `--seed` at the origin.
    fn members(&self) -> anyhow::Result<Vec<FleetMember>> {
        let Some(json) = &self.fleet else {
            return Ok(vec![FleetMember {
                vehicle: self.vehicle.name.clone(),
                plant: self.plant.clone(),
                rigid_body_id: self.rigid_body_id,
                start_m: [0.0, 0.0],
                seed: self.seed,
            }]);
        };
        FleetMember::parse_list(json).context("--fleet")
    }
}

/// Runs the `sim-plant` process: its command line from this process's
/// arguments, until SIGINT/SIGTERM.
pub fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::realtime::apply_from_env();
    runtime::shutdown::install();
    let args = Args::parse();
    let members = args.members()?;
    let plants = members.iter().map(FleetMember::load_plant).collect::<anyhow::Result<Vec<PlantConfig>>>()?;
    let physics_hz = plants[0].physics_rate_hz;
    // One Motive: one camera rate, so the bodies captured together go out in one frame.
    let mocap_hz = plants[0].mocap.rate_hz;
    if let Some((member, _)) = members.iter().zip(&plants).find(|(_, p)| p.mocap.rate_hz != mocap_hz) {
        anyhow::bail!(
            "--fleet: {}'s plant captures at another motion-capture rate than {}'s {mocap_hz} Hz (one Motive, one rate)",
            member.vehicle,
            members[0].vehicle
        );
    }
    if let Some((member, _)) = members.iter().zip(&plants).find(|(_, p)| p.physics_rate_hz != physics_hz) {
        anyhow::bail!(
            "--fleet: {}'s plant steps at another physics rate than {}'s {physics_hz} Hz",
            member.vehicle,
            members[0].vehicle
        );
    }
    let telemetry_every =
        steps_per_sample("--telemetry-hz", args.telemetry_hz, physics_hz).map_err(anyhow::Error::msg)?;
    let truth_every = steps_per_sample("--truth-hz", args.truth_hz, physics_hz).map_err(anyhow::Error::msg)?;
    let mocap_fault = args.mocap_fault.fault().map_err(anyhow::Error::msg)?;
    let node = node_with_prefix("sim-plant", None)?;
    let mut vehicles = members
        .iter()
        .zip(&plants)
        .map(|(m, plant)| Member::open(&node, &m.vehicle, plant))
        .collect::<anyhow::Result<Vec<Member>>>()?;
    let start_ns = monotonic_now_ns();
    let bodies: Vec<(i32, _)> = members.iter().map(|m| (m.rigid_body_id, mocap_fault)).collect();
    let encoder = NatNetEncoder::with_bodies(&bodies, start_ns);
    let mut natnet = MotiveStream::open(args.natnet_bind, args.natnet_target, args.natnet_command, encoder)
        .with_context(|| {
            format!("NatNet sockets (frames from {}, command port {:?})", args.natnet_bind, args.natnet_command)
        })?;
    tracing::info!(
        physics_hz,
        mocap_hz = plants[0].mocap.rate_hz,
        vehicles = members.len(),
        natnet = %args.natnet_target,
        command = ?args.natnet_command,
        "simulating in real time"
    );
    if let Some(fault) = mocap_fault {
        tracing::warn!(?fault, "fault injection: motion capture (every body)");
    }

    let sims = members
        .iter()
        .zip(&plants)
        .map(|(m, plant)| Simulation::new(plant, Start::OnFloor { x: m.start_m[0], y: m.start_m[1], yaw: 0.0 }, m.seed))
        .collect();
    let touching_m =
        args.collision_distance_m.unwrap_or_else(|| touching_distance_m(plants.iter().map(|p| &p.vehicle)));
    let mut fleet = Fleet::new(sims, touching_m);
    let mut timer = DeadlineTimer::at_rate_hz(f64::from(physics_hz));
    let (mut steps, mut frames, mut collisions) = (0u64, 0u64, 0u64);
    let mut orphan = runtime::shutdown::OrphanStop::default();
    while !runtime::shutdown::requested() {
        // Its launcher died: the vehicles land onboard (their setpoints
        // stopped with the controllers), then the simulation stops.
        if orphan.due(fleet.vehicles().iter().all(|sim| sim.motor_command() == [0; 4])) {
            tracing::warn!("the launcher is gone and every vehicle is down with its motors off: stopping");
            break;
        }
        let tick = timer.wait();
        let now_ns = monotonic_now_ns();
        for (vehicle, sim) in vehicles.iter_mut().zip(fleet.vehicles_mut()) {
            vehicle.command(sim, now_ns, !args.no_onboard_land)?;
        }
        // Simulated time is the time since the start (tick n ends step n): the
        // steps of deadlines the loop missed are caught up here.
        while steps < tick.index {
            let step = fleet.step();
            for (vehicle, frame) in vehicles.iter_mut().zip(&step.frames) {
                vehicle.observe(frame.as_ref());
            }
            if step.frames.iter().any(Option::is_some) && natnet.send_frame(&step.frames, monotonic_now_ns()) {
                frames += 1;
            }
            for collision in &step.collisions {
                let (a, b) = collision.vehicles;
                collisions += 1;
                tracing::error!(
                    a = %members[a].vehicle,
                    b = %members[b].vehicle,
                    distance_m = format!("{:.3}", collision.distance_m),
                    simulated_s = format!("{:.2}", collision.time_s),
                    "collision"
                );
            }
            steps += 1;
            for (vehicle, sim) in vehicles.iter_mut().zip(fleet.vehicles()) {
                if steps.is_multiple_of(telemetry_every) {
                    vehicle.publish_telemetry(telemetry(sim))?;
                }
                if steps.is_multiple_of(truth_every) {
                    vehicle
                        .publish_truth(|sequence| truth(sim, SampleHeader::new(start_ns + sim.time_ns(), sequence)))?;
                }
            }
        }
    }
    tracing::info!(
        simulated_s = format!("{:.2}", fleet.vehicles()[0].time_s()),
        late_ticks = timer.late_count(),
        missed_deadlines = timer.missed_count(),
        frames,
        collisions,
        "stopped"
    );
    Ok(())
}
