//! The command-line options of a simulated Crazyflie, shared by `radio-sim`
//! (in process, [`InProcess`]) and `sim-crazyflie` (served over UDP).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Mutex;

use anyhow::Context;
use sim_io::mocap_fault::MocapFaultArgs;
use sim_io::motive::MotiveStream;
use sim_io::natnet_encode::NatNetEncoder;
use sim_plant::plant_file::PlantConfig;

use crazyflie_link::ConnectionTrait;
use ipc_types::SimTruth;
use radio::process::InProcessVehicle;

use crate::sim_link::{SimCrazyflie, SimHandle};

/// How to build the simulated Crazyflie.
#[derive(Debug, Clone, clap::Args)]
pub struct SimVehicleArgs {
    /// Simulated Crazyflie: its plant file (the embedded thesis plant without it).
    #[arg(long)]
    pub plant: Option<PathBuf>,
    /// Simulated Crazyflie: where its motion capture sends NatNet frames, like Motive (none without it).
    #[arg(long)]
    pub natnet_target: Option<SocketAddr>,
    /// Simulated Crazyflie: its Motive's command port (NAT_CONNECT answered
    /// with SERVERINFO; unicast frames then go only to a connected client).
    #[arg(long)]
    pub natnet_command: Option<SocketAddr>,
    /// Simulated Crazyflie: seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Simulated Crazyflie: write every packet it receives to this file, one
    /// JSON object per line (hand-off and arrival times, ns CLOCK_MONOTONIC,
    /// and the decoded packet).
    #[arg(long)]
    pub sim_uplink_log: Option<PathBuf>,
    /// Simulated Crazyflie: faults of its motion capture.
    #[command(flatten)]
    pub mocap_fault: MocapFaultArgs,
}

impl SimVehicleArgs {
    /// Starts the simulated Crazyflie on the floor (its physics on a thread of its own),
    /// its motion capture naming `rigid_body_id` (1 if 0).
    pub fn start(&self, rigid_body_id: i32) -> anyhow::Result<(SimCrazyflie, SimHandle)> {
        let plant = match &self.plant {
            Some(file) => PlantConfig::load(file)?,
            None => PlantConfig::thesis_default(),
        };
        let fault = self.mocap_fault.fault().map_err(anyhow::Error::msg)?;
        let natnet = match self.natnet_target {
            Some(target) => {
                let bind = "127.0.0.1:0".parse().expect("a socket address");
                let encoder = NatNetEncoder::new(rigid_body_id.max(1), ipc_types::monotonic_now_ns(), fault);
                let stream = MotiveStream::open(bind, target, self.natnet_command, encoder);
                Some(stream.with_context(|| format!("NatNet sockets (command port {:?})", self.natnet_command))?)
            }
            None => None,
        };
        let (link, handle) = SimCrazyflie::with_natnet(&plant, self.seed, natnet);
        if let Some(path) = &self.sim_uplink_log {
            let file = std::fs::File::create(path).with_context(|| format!("uplink log {}", path.display()))?;
            handle.log_uplink_to(file);
        }
        Ok((link, handle))
    }
}

/// The simulated Crazyflie as the radio process's in-process vehicle: the
/// first connection is the one it was started with, each reconnect a new one.
pub struct InProcess {
    first: Mutex<Option<SimCrazyflie>>,
    handle: SimHandle,
}

impl InProcess {
    /// The vehicle `SimVehicleArgs::start` returned, its true state sampled
    /// at `truth_hz` (the error names `truth_flag` when that is no divisor of
    /// the physics rate).
    pub fn new(first: SimCrazyflie, handle: SimHandle, truth_flag: &str, truth_hz: u32) -> anyhow::Result<Self> {
        handle.tap_truth(truth_flag, truth_hz).map_err(anyhow::Error::msg)?;
        Ok(Self { first: Mutex::new(Some(first)), handle })
    }
}

impl InProcessVehicle for InProcess {
    fn connect(&self) -> Box<dyn ConnectionTrait + Send + Sync> {
        let first = self.first.lock().unwrap_or_else(|e| e.into_inner()).take();
        Box::new(first.unwrap_or_else(|| self.handle.connect()))
    }

    fn take_truth(&self) -> Vec<SimTruth> {
        self.handle.take_truth()
    }
}
