//! One vehicle of the simulated airspace: what the `sim-plant` process
//! needs to fly it (its command-line entry, [`FleetMember`]) and its edges
//! to the bus and its onboard fallbacks ([`Member`]): setpoints in, the
//! commander watchdog and the onboard land, telemetry and truth out.

use std::path::PathBuf;

use anyhow::Context;
use attitude_lqr::AttitudeCommand;
use ipc_types::{
    open_publisher, open_subscriber, AttitudeSetpoint, BusNode, ProcessState, SimTruth, StreamPublisher,
    StreamSubscriber, VehicleTelemetry,
};
use serde::Deserialize;
use sim_plant::commander_watchdog::CommanderWatchdog;
use sim_plant::firmware_setpoint::FirmwareSetpoint;
use sim_plant::lockstep::Simulation;
use sim_plant::onboard_land::{OnboardLand, ENGAGE_AFTER_NS};
use sim_plant::plant_file::PlantConfig;
use sim_plant::sensors::MocapSample;

/// One vehicle of `sim-plant --fleet`, as the JSON list gives it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetMember {
    /// Vehicle name (its streams' `<vehicle>/` part).
    pub vehicle: String,
    /// Plant file; the embedded thesis plant without it.
    #[serde(default)]
    pub plant: Option<PathBuf>,
    /// Streaming id of its rigid body in the simulated Motive's frames.
    pub rigid_body_id: i32,
    /// Where it rests on the floor at the start, x and y, m, world ENU.
    pub start_m: [f64; 2],
    /// Seed of its sensor noise.
    pub seed: u64,
}

impl FleetMember {
    /// The members of a `--fleet` JSON list; an error names the entry and
    /// the key, and refuses an empty list, a name twice and a rigid body twice.
    pub fn parse_list(json: &str) -> anyhow::Result<Vec<Self>> {
        let members: Vec<Self> = serde_json::from_str(json).context("a JSON list of vehicles")?;
        if members.is_empty() {
            anyhow::bail!("the list names no vehicle");
        }
        for (i, m) in members.iter().enumerate() {
            ipc_types::validate_vehicle_name(&m.vehicle).with_context(|| format!("entry {i}: key `vehicle`"))?;
            let earlier = &members[..i];
            if earlier.iter().any(|e| e.vehicle == m.vehicle) {
                anyhow::bail!("entry {i}: key `vehicle`: {:?} is named twice", m.vehicle);
            }
            if let Some(e) = earlier.iter().find(|e| e.rigid_body_id == m.rigid_body_id) {
                anyhow::bail!("entry {i}: key `rigid_body_id`: {} is {}'s too", m.rigid_body_id, e.vehicle);
            }
            if !m.start_m.iter().all(|c| c.is_finite()) {
                anyhow::bail!("entry {i}: key `start_m`: {:?} is not a finite position", m.start_m);
            }
        }
        Ok(members)
    }

    /// Its plant file, loaded (the embedded thesis plant without one).
    pub fn load_plant(&self) -> anyhow::Result<PlantConfig> {
        match &self.plant {
            Some(file) => PlantConfig::load(file).with_context(|| format!("{}'s plant", self.vehicle)),
            None => Ok(PlantConfig::thesis_default()),
        }
    }
}

/// A simulated vehicle's bus edges and onboard fallbacks.
pub struct Member {
    name: String,
    setpoints: StreamSubscriber<AttitudeSetpoint>,
    telemetry_out: StreamPublisher<VehicleTelemetry>,
    truth_out: StreamPublisher<SimTruth>,
    heartbeat: runtime::HeartbeatSender,
    command: AttitudeCommand,
    last_setpoint_ns: Option<u64>,
    watchdog: CommanderWatchdog,
    lander: OnboardLand,
    sent_telemetry: u64,
    sent_truth: u64,
}

impl Member {
    /// Opens `vehicle`'s streams on `node`; it flies `plant`.
    pub fn open(node: &BusNode, vehicle: &str, plant: &PlantConfig) -> anyhow::Result<Self> {
        Ok(Self {
            name: vehicle.to_owned(),
            setpoints: open_subscriber::<AttitudeSetpoint>(node, vehicle)?,
            telemetry_out: open_publisher::<VehicleTelemetry>(node, vehicle)?,
            truth_out: open_publisher::<SimTruth>(node, vehicle)?,
            heartbeat: runtime::HeartbeatSender::open(node, vehicle, "sim-plant")?,
            command: AttitudeCommand { euler: [0.0; 3], thrust_pwm: 0.0 },
            last_setpoint_ns: None,
            watchdog: CommanderWatchdog::default(),
            lander: OnboardLand::new(plant.vehicle.hover_pwm(), plant.floor_z_m),
            sent_telemetry: 0,
            sent_truth: 0,
        })
    }

    /// Beats its heartbeat and sets `sim`'s command at `now_ns` (ns,
    /// CLOCK_MONOTONIC): the newest setpoint, through the commander
    /// watchdog, or the onboard land once setpoints stopped for 100 ms in
    /// flight (when `onboard_land`).
    pub fn command(&mut self, sim: &mut Simulation, now_ns: u64, onboard_land: bool) -> anyhow::Result<()> {
        self.heartbeat.beat(ProcessState::Running);
        if let Some(sp) = self.setpoints.latest()? {
            self.command =
                AttitudeCommand { euler: [sp.roll_rad, sp.pitch_rad, sp.yaw_rad], thrust_pwm: sp.thrust_pwm };
            self.last_setpoint_ns = Some(now_ns);
            self.lander.disengage();
        }
        let Some(since) = self.last_setpoint_ns else { return Ok(()) };
        let age_ns = now_ns - since;
        let flying = self.command.thrust_pwm > 0.0;
        if onboard_land && flying && age_ns > ENGAGE_AFTER_NS && !self.lander.engaged() {
            self.lander.engage(sim.time_s());
            tracing::warn!(vehicle = %self.name, age_ms = age_ns / 1_000_000, "setpoints stopped in flight: landing onboard");
        }
        // The onboard land is the high-level commander's; the app's shared
        // decision picks the law for it and for the ground station's setpoint.
        let held = if self.lander.engaged() {
            FirmwareSetpoint::HIGH_LEVEL
        } else {
            FirmwareSetpoint::attitude(self.watchdog.apply(self.command, age_ns))
        };
        sim.set_command(held.flown(&mut self.lander, sim.time_s()));
        Ok(())
    }

    /// Shows the onboard land the frame of motion capture it streamed, if any.
    pub fn observe(&mut self, frame: Option<&MocapSample>) {
        if let Some(frame) = frame {
            self.lander.observe(frame);
        }
    }

    /// Publishes the telemetry `sample` builds from its sequence number.
    pub fn publish_telemetry(&mut self, sample: impl FnOnce(u64) -> VehicleTelemetry) -> anyhow::Result<()> {
        self.telemetry_out.publish(sample(self.sent_telemetry))?;
        self.sent_telemetry += 1;
        Ok(())
    }

    /// Publishes the true state `sample` builds from its sequence number.
    pub fn publish_truth(&mut self, sample: impl FnOnce(u64) -> SimTruth) -> anyhow::Result<()> {
        self.truth_out.publish(sample(self.sent_truth))?;
        self.sent_truth += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fleet_list_parses_and_its_mistakes_name_entry_and_key() {
        let two = r#"[{"vehicle": "cf1", "rigid_body_id": 1, "start_m": [0.5, 0.0], "seed": 1},
                      {"vehicle": "cf2", "plant": "p.toml", "rigid_body_id": 2, "start_m": [-0.5, 0.0], "seed": 2}]"#;
        let members = FleetMember::parse_list(two).unwrap();
        assert_eq!(members[1].plant, Some(PathBuf::from("p.toml")));
        assert_eq!(members[0].start_m, [0.5, 0.0]);
        let twice = two.replace("\"cf2\"", "\"cf1\"");
        assert!(FleetMember::parse_list(&twice).unwrap_err().to_string().contains("entry 1: key `vehicle`"));
        let same_body = two.replace("\"rigid_body_id\": 2", "\"rigid_body_id\": 1");
        assert!(format!("{:#}", FleetMember::parse_list(&same_body).unwrap_err()).contains("rigid_body_id"));
        let unknown = two.replace("\"seed\": 2", "\"seed\": 2, \"yaw\": 1");
        assert!(format!("{:#}", FleetMember::parse_list(&unknown).unwrap_err()).contains("yaw"));
        assert!(FleetMember::parse_list("[]").is_err());
    }
}
