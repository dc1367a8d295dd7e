//! A simulated Crazyflie at the link level.
//!
//! [`SimCrazyflie`] implements `crazyflie_link::ConnectionTrait`, so
//! `Crazyflie::connect_from_link(Connection::new(Box::new(sim)), NoTocCache)`
//! runs crazyflie-lib's real connect path against it, and `sim-crazyflie`
//! serves it to the Python cflib over UDP (`tests/cflib/conformance.py`).
//! It answers what the firmware answers to both: the link service (echo,
//! source with the firmware's "Bitcraze Crazyflie", sink), the protocol and
//! firmware versions (platform port, version channel), the log and parameter
//! tables of contents (version 2: TOC info, then every item), parameter reads
//! and writes, the log reset, log blocks (version 2: create with or without
//! its first variables, append, start, stop, delete), the memory count, and
//! the supervisor's state bits and arming. Behind it runs
//! `sim_plant::lockstep::Simulation` (physics, sensors and the firmware
//! attitude law) in real time; it decodes legacy setpoints the way the
//! firmware does (thrust locked until one zero-thrust packet and again after
//! `notify_setpoint_stop`, below 1000 is 0,
//! cap 60000, pitch legacy-inverted, yaw absolute or an inverted rate after
//! `flightmode.stabModeYaw`), the commander watchdog (level after 500 ms,
//! stop after 2 s), stop and notify-stop packets, external poses and
//! positions, the high-level commander's `takeoff`, `land` and `stop` (flown
//! by `sim_plant::onboard_land` on the motion capture while external poses
//! arrive; a land stops the motors at its end, a take-off holds; a legacy or
//! stop setpoint ends them, an emergency stop wins), supervisor
//! and localization emergency stops, and streams the log
//! blocks it is asked for. Its motion capture goes out as NatNet frames
//! (with any injected fault) and, when tapped, its true state is queued for
//! the `<vehicle>/truth` stream ([`SimHandle::tap_truth`]). Every packet
//! that arrives is also kept, with the
//! time it was handed to the link and the time it arrived, for tests
//! ([`SimHandle::uplink`]) and as JSON lines ([`SimHandle::log_uplink_to`]).
//!
//! A radio link that goes down loses nothing at once: like the Crazyradio,
//! which resends a packet until it is acknowledged while crazyflie-link's
//! queue grows behind it, the packets wait and arrive late when the link
//! returns, unless the connection timed out first ([`LINK_TIMEOUT`]).

use std::collections::{BTreeMap, VecDeque};
use std::io::{LineWriter, Write};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use async_trait::async_trait;
use attitude_lqr::AttitudeCommand;
use crazyflie_link::{ConnectionStatus, ConnectionTrait, Packet, RadioLinkStatistics};
use ipc_types::{monotonic_now_ns, SampleHeader, SimTruth};
use sim_io::motive::MotiveStream;
use sim_io::truth::truth;
use sim_plant::commander_watchdog::{CommanderWatchdog, MOTORS_OFF};
use sim_plant::firmware_setpoint::FirmwareSetpoint;
use sim_plant::lockstep::{steps_per_sample, Simulation, Start};
use sim_plant::onboard_land::OnboardLand;
use sim_plant::plant_file::PlantConfig;
use tokio::sync::mpsc;

use radio::convert::{
    decode_external_pose, decode_height_move, legacy_thrust, LegacyPacket, COMMAND_LAND, COMMAND_STOP, COMMAND_TAKEOFF,
    HIGH_LEVEL_COMMANDER_PORT,
};
use radio::link_status::LinkStatus;

const PARAM_PORT: u8 = 2;
const COMMANDER_PORT: u8 = 3;
const MEMORY_PORT: u8 = 4;
const LOG_PORT: u8 = 5;
const LOCALIZATION_PORT: u8 = 6;
const GENERIC_SETPOINT_PORT: u8 = 7;
const SUPERVISOR_PORT: u8 = 9;
const PLATFORM_PORT: u8 = 13;
const LINK_PORT: u8 = 15;

/// The protocol version the simulated firmware reports (crazyflie-lib 0.8.2 accepts 12 and 13).
pub const PROTOCOL_VERSION: u8 = 12;
/// The firmware version string it reports.
pub const FIRMWARE_VERSION: &str = "2026.04 flightstack-sim";
/// Largest log block payload: a 30-byte CRTP payload less the block id and the 3-byte timestamp.
const MAX_LOG_BLOCK_BYTES: usize = 26;

/// Log variable types as the log TOC encodes them.
const LOG_U16: u8 = 2;
const LOG_U32: u8 = 3;
const LOG_F32: u8 = 7;
/// Parameter type of a writable u8.
const PARAM_U8: u8 = 0x08;
/// The firmware's log error codes (errno values).
const ENOENT: u8 = 2;
const E2BIG: u8 = 7;

/// The log table of contents: (group, name, type). `fsAtt` is our attitude
/// app's own group (`deploy/firmware/app_flightstack_attitude`): a firmware
/// without it does not carry the app.
const LOG_TOC: [(&str, &str, u8); 19] = [
    ("stabilizer", "roll", LOG_F32),
    ("stabilizer", "pitch", LOG_F32),
    ("stabilizer", "yaw", LOG_F32),
    ("gyro", "x", LOG_F32),
    ("gyro", "y", LOG_F32),
    ("gyro", "z", LOG_F32),
    ("motor", "m1", LOG_U32),
    ("motor", "m2", LOG_U32),
    ("motor", "m3", LOG_U32),
    ("motor", "m4", LOG_U32),
    ("pm", "vbat", LOG_F32),
    ("supervisor", "info", LOG_U16),
    ("stateEstimate", "x", LOG_F32),
    ("stateEstimate", "y", LOG_F32),
    ("stateEstimate", "z", LOG_F32),
    ("fsAtt", "m1", LOG_U16),
    ("fsAtt", "m2", LOG_U16),
    ("fsAtt", "m3", LOG_U16),
    ("fsAtt", "m4", LOG_U16),
];

/// The parameter table of contents: (group, name), all writable u8.
/// `commander.enHighLevel` is kept as the firmware keeps it, deprecated and
/// without effect: since the push-based high-level commander
/// (crazyflie-firmware #903, deprecated in #1230) it always runs.
/// `stabilizer.estimator` (0 auto, 1 complementary, 2 Kalman) and
/// `kalman.resetEstimation` are stored and read back; the simulated estimate
/// is the motion capture while external poses arrive, whichever is chosen.
const PARAM_TOC: [(&str, &str); 6] = [
    ("flightmode", "stabModeYaw"),
    ("stabilizer", "controller"),
    ("stabilizer", "stop"),
    ("commander", "enHighLevel"),
    ("stabilizer", "estimator"),
    ("kalman", "resetEstimation"),
];

/// The link service's answer to a source request (`crtpservice.c`): this
/// string, zero-padded to a whole CRTP payload. cflib asks for it before
/// anything else and waits for it.
const LINK_SOURCE_ANSWER: &[u8] = b"Bitcraze Crazyflie";
/// A whole CRTP payload, bytes.
const CRTP_MAX_DATA: usize = 30;
/// Supervisor commands (`supervisor.c`, cflib's `supervisor.py`): the state
/// bit field on the info channel, arming on the command channel; a reply
/// carries the command with the high bit set.
const SUPERVISOR_GET_STATE: u8 = 0x0C;
const SUPERVISOR_ARM: u8 = 0x01;
const SUPERVISOR_EMERGENCY_STOP: u8 = 0x03;
const SUPERVISOR_REPLY: u8 = 0x80;

/// The onboard estimate follows the motion capture while external poses
/// come at most this far apart (the radio forwards them at 120 Hz).
const EXTERNAL_POSE_TIMEOUT: Duration = Duration::from_millis(50);

/// How many true states [`SimHandle::take_truth`] keeps between takes (5 s at 200 Hz); older ones are dropped.
pub const KEPT_TRUTH: usize = 1000;

/// True states sampled every `every_steps` physics steps, waiting to be taken.
struct TruthTap {
    every_steps: u64,
    sequence: u64,
    queue: VecDeque<SimTruth>,
}

/// One packet the simulated Crazyflie received, as decoded.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Uplink {
    /// A legacy RPYT setpoint (CRTP port 3), the wire fields.
    Setpoint(LegacyPacket),
    /// An external pose: position (m) and quaternion x, y, z, w.
    ExternalPose([f32; 3], [f32; 4]),
    /// A generic stop setpoint (port 7, channel 0, type 0), or the high-level commander's stop.
    Stop,
    /// `notify_setpoint_stop` with its remain-valid time, ms.
    NotifySetpointStop(u32),
    /// An external position without attitude (port 6, channel 0).
    ExternalPosition([f32; 3]),
    /// The high-level commander's `takeoff` (port 8, COMMAND_TAKEOFF_2).
    TakeOff {
        /// Where it climbs to, m, world z.
        target_z_m: f32,
        /// How long it takes, s.
        duration_s: f32,
    },
    /// The high-level commander's `land` (port 8, COMMAND_LAND_2).
    Land {
        /// Where it lands, m, world z.
        target_z_m: f32,
        /// How long it takes, s.
        duration_s: f32,
    },
    /// A supervisor or localization emergency stop.
    EmergencyStop,
    /// A parameter write: TOC id and value bytes.
    ParamWrite(u16, u8),
}

/// An [`Uplink`] with the instant it arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    /// Arrival time.
    pub at: Instant,
    /// When the lib handed it to the link, ns, CLOCK_MONOTONIC (as bus timestamps);
    /// served over UDP, when the datagram reached `sim-crazyflie`.
    pub handed_ns: u64,
    /// When it arrived, ns, CLOCK_MONOTONIC.
    pub arrived_ns: u64,
    /// What arrived.
    pub packet: Uplink,
}

/// One line of the uplink log ([`SimHandle::log_uplink_to`]): a [`Received`] without the `Instant`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UplinkRecord {
    /// When the lib handed the packet to the link, ns, CLOCK_MONOTONIC.
    pub handed_ns: u64,
    /// When it arrived, ns, CLOCK_MONOTONIC.
    pub arrived_ns: u64,
    /// What arrived.
    pub packet: Uplink,
}

struct LogBlock {
    variables: Vec<usize>,
    period_ms: u64,
    next_ms: Option<u64>,
}

struct State {
    sim: Simulation,
    physics_hz: u32,
    start: Instant,
    /// `start` on CLOCK_MONOTONIC, ns.
    start_ns: u64,
    steps: u64,
    thrust_locked: bool,
    emergency: bool,
    watchdog: CommanderWatchdog,
    absolute_yaw: bool,
    params: [u8; PARAM_TOC.len()],
    command: AttitudeCommand,
    held_yaw_rad: f32,
    last_setpoint: Option<Instant>,
    /// The high-level commander's land, flown once a `land` arrived.
    lander: OnboardLand,
    /// When the newest external pose arrived.
    last_external_pose: Option<Instant>,
    blocks: BTreeMap<u8, LogBlock>,
    /// The newest [`KEPT_UPLINK`] packets received.
    received: VecDeque<Received>,
    uplink_log: Option<LineWriter<std::fs::File>>,
    link_up: bool,
    link_down_since: Option<Instant>,
    /// Packets handed to the link while it was down, with their hand-off time, ns.
    held: VecDeque<(u64, Packet)>,
    /// The link is back and `held` is being delivered: new packets queue behind it.
    draining: bool,
    natnet: Option<MotiveStream>,
    truth: Option<TruthTap>,
}

/// How many received packets [`SimHandle::uplink`] keeps (about 3 minutes of a flight).
pub const KEPT_UPLINK: usize = 1 << 16;

/// How long the radio link may lose every packet before the connection
/// closes (crazyflie-link's default receive timeout).
pub const LINK_TIMEOUT: Duration = Duration::from_millis(1000);

/// The current connection's ends on the vehicle side.
struct LinkEnd {
    downlink: mpsc::UnboundedSender<Packet>,
    status: Arc<LinkStatus>,
}

struct Shared {
    state: Mutex<State>,
    link: Mutex<LinkEnd>,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn link(&self) -> MutexGuard<'_, LinkEnd> {
        self.link.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn reply(&self, port: u8, channel: u8, data: Vec<u8>) {
        let _ = self.link().downlink.send(Packet::new(port, channel, data));
    }

    /// A new connection to the same vehicle; the previous one is closed.
    fn connect(self: &Arc<Self>) -> SimCrazyflie {
        let (tx, rx) = mpsc::unbounded_channel();
        let status = Arc::new(LinkStatus::open());
        let old = std::mem::replace(&mut *self.link(), LinkEnd { downlink: tx, status: status.clone() });
        old.status.close("replaced by a new connection");
        self.lock().held.clear();
        SimCrazyflie { shared: self.clone(), status, downlink: tokio::sync::Mutex::new(rx) }
    }
}

/// The simulated Crazyflie as a crazyflie-link connection.
pub struct SimCrazyflie {
    shared: Arc<Shared>,
    status: Arc<LinkStatus>,
    downlink: tokio::sync::Mutex<mpsc::UnboundedReceiver<Packet>>,
}

/// A handle on a running [`SimCrazyflie`] for tests and the `sim://` link.
#[derive(Clone)]
pub struct SimHandle(Arc<Shared>);

impl SimHandle {
    /// The packets received so far (the newest [`KEPT_UPLINK`]; the uplink log keeps them all).
    pub fn uplink(&self) -> Vec<Received> {
        self.0.lock().received.iter().copied().collect()
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.0.lock().sim.time_s()
    }

    /// Position of the simulated vehicle, m, world ENU.
    pub fn position_m(&self) -> [f64; 3] {
        let p = self.0.lock().sim.plant().state().flight.position;
        [p.x, p.y, p.z]
    }

    /// The motor commands the firmware law outputs now.
    pub fn motor_command(&self) -> [u16; 4] {
        self.0.lock().sim.motor_command()
    }

    /// Whether the thrust is still locked (no zero-thrust setpoint yet).
    pub fn thrust_locked(&self) -> bool {
        self.0.lock().thrust_locked
    }

    /// Take the radio link down (nothing comes down; what the lib hands to
    /// the link waits, as the Crazyradio's resends; after [`LINK_TIMEOUT`] the
    /// connection closes and the waiting packets are gone) or bring it back
    /// (the waiting packets arrive, late).
    pub fn set_link_up(&self, up: bool) {
        {
            let mut s = self.0.lock();
            s.link_up = up;
            s.link_down_since = if up { None } else { s.link_down_since.or(Some(Instant::now())) };
            s.draining = up;
        }
        // In order: what the lib hands over meanwhile waits behind the held packets.
        if !up {
            return;
        }
        loop {
            let next = {
                let mut s = self.0.lock();
                let next = if s.link_up { s.held.pop_front() } else { None };
                s.draining = next.is_some();
                next
            };
            let Some((handed_ns, packet)) = next else { break };
            self.0.handle(packet, handed_ns);
        }
    }

    /// Also write every packet that arrives from now on to `file`, one JSON
    /// object per line: `handed_ns`, `arrived_ns` (CLOCK_MONOTONIC) and the
    /// decoded `packet`.
    pub fn log_uplink_to(&self, file: std::fs::File) {
        self.0.lock().uplink_log = Some(LineWriter::new(file));
    }

    /// Open a new connection to the same simulated vehicle (a reconnect).
    pub fn connect(&self) -> SimCrazyflie {
        self.0.connect()
    }

    /// From now on sample the true state at `rate_hz` (a divisor of the
    /// physics rate; the error names `flag` otherwise) for [`Self::take_truth`].
    pub fn tap_truth(&self, flag: &str, rate_hz: u32) -> Result<(), String> {
        let mut s = self.0.lock();
        let every_steps = steps_per_sample(flag, rate_hz, s.physics_hz)?;
        s.truth = Some(TruthTap { every_steps, sequence: 0, queue: VecDeque::new() });
        Ok(())
    }

    /// The true states sampled since the last take, oldest first (at most
    /// [`KEPT_TRUTH`]), stamped with the CLOCK_MONOTONIC instant their
    /// simulated time stands for.
    pub fn take_truth(&self) -> Vec<SimTruth> {
        self.0.lock().truth.as_mut().map(|tap| tap.queue.drain(..).collect()).unwrap_or_default()
    }
}

impl SimCrazyflie {
    /// A simulated Crazyflie resting on the floor of `plant`; it starts
    /// simulating in real time at once, on a thread of its own.
    pub fn new(plant: &PlantConfig, seed: u64) -> (Self, SimHandle) {
        Self::with_natnet(plant, seed, None)
    }

    /// As [`SimCrazyflie::new`], serving motion capture as NatNet frames through `natnet`.
    pub fn with_natnet(plant: &PlantConfig, seed: u64, natnet: Option<MotiveStream>) -> (Self, SimHandle) {
        let state = State {
            sim: Simulation::new(plant, Start::OnFloor { x: 0.0, y: 0.0, yaw: 0.0 }, seed),
            physics_hz: plant.physics_rate_hz,
            start: Instant::now(),
            start_ns: monotonic_now_ns(),
            steps: 0,
            thrust_locked: true,
            emergency: false,
            watchdog: CommanderWatchdog::default(),
            absolute_yaw: false,
            params: [0; PARAM_TOC.len()],
            command: AttitudeCommand { euler: [0.0; 3], thrust_pwm: 0.0 },
            held_yaw_rad: 0.0,
            last_setpoint: None,
            lander: OnboardLand::new(plant.vehicle.hover_pwm(), plant.floor_z_m),
            last_external_pose: None,
            blocks: BTreeMap::new(),
            received: VecDeque::new(),
            uplink_log: None,
            link_up: true,
            link_down_since: None,
            held: VecDeque::new(),
            draining: false,
            natnet,
            truth: None,
        };
        let (tx, _) = mpsc::unbounded_channel();
        let link = LinkEnd { downlink: tx, status: Arc::new(LinkStatus::closed("not connected")) };
        let shared = Arc::new(Shared { state: Mutex::new(state), link: Mutex::new(link) });
        // The vehicle lives as long as a handle or a connection does.
        let vehicle = Arc::downgrade(&shared);
        std::thread::Builder::new()
            .name("sim-crazyflie".into())
            .spawn(move || run_physics(vehicle))
            .expect("spawn the simulated Crazyflie's physics thread");
        let connection = shared.connect();
        (connection, SimHandle(shared))
    }
}

/// Steps the simulation to follow the wall clock and sends due log blocks,
/// on a thread of its own at 1 kHz absolute deadlines (tokio's timers are
/// millisecond-grained and would jitter the motion-capture frames).
fn run_physics(vehicle: std::sync::Weak<Shared>) {
    let mut timer = runtime::DeadlineTimer::at_rate_hz(1000.0);
    loop {
        timer.wait();
        let Some(shared) = vehicle.upgrade() else { return };
        let mut out = Vec::new();
        {
            let mut s = shared.lock();
            let now = Instant::now();
            if s.link_down_since.is_some_and(|since| now - since > LINK_TIMEOUT) {
                let link = shared.link();
                link.status.close("radio link timeout");
                s.held.clear();
            }
            let due = (now - s.start).as_nanos() as u64 * u64::from(s.physics_hz) / 1_000_000_000;
            let command = s.commanded(now);
            s.sim.set_command(command);
            let estimating = s.last_external_pose.is_some_and(|at| now - at <= EXTERNAL_POSE_TIMEOUT);
            while s.steps < due {
                let frame = s.sim.step();
                if let (Some(frame), true) = (frame, estimating) {
                    s.lander.observe(&frame);
                }
                if let (Some(frame), Some(natnet)) = (frame, s.natnet.as_mut()) {
                    natnet.send(&frame, monotonic_now_ns());
                }
                s.steps += 1;
                s.sample_truth();
                let time_ms = s.sim.time_ns() / 1_000_000;
                let values = s.log_values();
                let link_up = s.link_up;
                for (&id, block) in s.blocks.iter_mut() {
                    if let Some(next) = block.next_ms.filter(|&next| time_ms >= next) {
                        block.next_ms = Some(next + block.period_ms);
                        if link_up {
                            let mut data = vec![id];
                            data.extend_from_slice(&(time_ms as u32).to_le_bytes()[..3]);
                            for &v in &block.variables {
                                data.extend_from_slice(&values[v]);
                            }
                            out.push(data);
                        }
                    }
                }
            }
        }
        for data in out {
            shared.reply(LOG_PORT, 2, data);
        }
    }
}

impl State {
    /// Queues the true state when the truth is tapped and a sample is due.
    fn sample_truth(&mut self) {
        let (steps, stamp_ns) = (self.steps, self.start_ns + self.sim.time_ns());
        let Some(tap) = self.truth.as_mut().filter(|tap| steps.is_multiple_of(tap.every_steps)) else { return };
        if tap.queue.len() == KEPT_TRUTH {
            tap.queue.pop_front();
        }
        tap.queue.push_back(truth(&self.sim, SampleHeader::new(stamp_ns, tap.sequence)));
        tap.sequence += 1;
    }

    /// What the firmware flies now: nothing after an emergency stop; the
    /// high-level commander's land once one arrived (its own setpoints, so
    /// no watchdog); else the newest setpoint through the thrust lock and
    /// the commander watchdog.
    fn commanded(&mut self, now: Instant) -> AttitudeCommand {
        let held = match self.last_setpoint {
            _ if self.emergency => FirmwareSetpoint::NULL,
            _ if self.lander.engaged() => FirmwareSetpoint::HIGH_LEVEL,
            None => FirmwareSetpoint::NULL,
            Some(_) if self.thrust_locked => FirmwareSetpoint::attitude(MOTORS_OFF),
            Some(last) => FirmwareSetpoint::attitude(self.watchdog.apply(self.command, (now - last).as_nanos() as u64)),
        };
        // The app's shared decision picks the law that flies it.
        held.flown(&mut self.lander, self.sim.time_s())
    }

    /// Every log variable's bytes now, in TOC order, in the firmware's units.
    fn log_values(&self) -> Vec<Vec<u8>> {
        let flight = &self.sim.plant().state().flight;
        let [roll, pitch, yaw] = flight.euler().map(|a| a.to_degrees() as f32);
        let rates = [flight.body_rates.x, flight.body_rates.y, flight.body_rates.z].map(|r| r.to_degrees() as f32);
        let motors = self.sim.motor_command();
        let mut values: Vec<Vec<u8>> = vec![
            roll.to_le_bytes().to_vec(),
            // The legacy log convention: stabilizer.pitch is inverted (positive nose up).
            (-pitch).to_le_bytes().to_vec(),
            yaw.to_le_bytes().to_vec(),
        ];
        values.extend(rates.iter().map(|r| r.to_le_bytes().to_vec()));
        values.extend(motors.iter().map(|&m| u32::from(m).to_le_bytes().to_vec()));
        values.push((self.sim.plant().battery_voltage_v() as f32).to_le_bytes().to_vec());
        values.push(self.supervisor_info().to_le_bytes().to_vec());
        let estimate = self.lander.estimate().map_or([0.0; 3], |e| [e.position.x, e.position.y, e.position.z]);
        values.extend(estimate.iter().map(|&p| (p as f32).to_le_bytes().to_vec()));
        values.extend(motors.iter().map(|&m| m.to_le_bytes().to_vec()));
        values
    }

    /// The supervisor's state bits (`supervisor.info`): can be armed, is
    /// armed, auto armed, can fly, is flying, tumbled, locked, crashed, then
    /// the high-level commander's control active and trajectory finished.
    fn supervisor_info(&self) -> u16 {
        let flying = self.sim.motor_command().iter().any(|&m| m > 0);
        let locked = self.emergency || self.watchdog.stopped();
        let time_s = self.sim.time_s();
        0b1111
            | (u16::from(flying) << 4)
            | (u16::from(locked) << 6)
            | (u16::from(self.lander.engaged()) << 8)
            | (u16::from(self.lander.trajectory_finished(time_s)) << 9)
    }

    /// Adds the log variables of a create or append packet (`{type, id u16}`
    /// each, from `entries`) to block `block`; the firmware's error code (0,
    /// ENOENT, E2BIG).
    fn append_log_variables(&mut self, block: u8, entries: &[u8]) -> u8 {
        let Some(b) = self.blocks.get_mut(&block) else { return ENOENT };
        let size = |v: usize| if LOG_TOC[v].2 == LOG_U16 { 2 } else { 4 };
        for entry in entries.chunks_exact(3) {
            let id = usize::from(u16::from_le_bytes([entry[1], entry[2]]));
            if id >= LOG_TOC.len() {
                return ENOENT;
            }
            if b.variables.iter().map(|&v| size(v)).sum::<usize>() + size(id) > MAX_LOG_BLOCK_BYTES {
                return E2BIG;
            }
            b.variables.push(id);
        }
        0
    }

    fn on_setpoint(&mut self, packet: LegacyPacket, now: Instant) {
        // A CRTP setpoint has a higher priority than the high-level commander's.
        self.lander.disengage();
        // crtp_commander_rpyt.c: only a raw thrust of exactly 0 unlocks.
        let thrust = legacy_thrust(f32::from(packet.thrust));
        if packet.thrust == 0 {
            self.thrust_locked = false;
        }
        let dt = self.last_setpoint.map_or(0.0, |t| (now - t).as_secs_f32().min(0.05));
        let measured_yaw = self.sim.plant().state().flight.euler()[2] as f32;
        if thrust == 0 {
            self.held_yaw_rad = measured_yaw;
        }
        let yaw = if self.absolute_yaw {
            packet.yaw.to_radians()
        } else {
            // Rate mode: the firmware inverts the legacy yaw rate, then integrates it.
            self.held_yaw_rad += -packet.yaw.to_radians() * dt;
            self.held_yaw_rad
        };
        self.command = AttitudeCommand {
            euler: [packet.roll.to_radians(), -packet.pitch.to_radians(), yaw],
            thrust_pwm: thrust.into(),
        };
        self.last_setpoint = Some(now);
    }

    fn stop_setpoint(&mut self, now: Instant) {
        self.lander.disengage();
        self.command = AttitudeCommand { euler: [0.0; 3], thrust_pwm: 0.0 };
        self.last_setpoint = Some(now);
    }
}

fn toc_item(index: u16, item_type: u8, group: &str, name: &str) -> Vec<u8> {
    let mut data = vec![2, (index & 0xff) as u8, (index >> 8) as u8, item_type];
    data.extend_from_slice(group.as_bytes());
    data.push(0);
    data.extend_from_slice(name.as_bytes());
    data.push(0);
    data
}

fn toc_info(len: usize, crc: u32) -> Vec<u8> {
    let mut data = vec![3];
    data.extend_from_slice(&(len as u16).to_le_bytes());
    data.extend_from_slice(&crc.to_le_bytes());
    data.extend_from_slice(&[16, 16]);
    data
}

impl Shared {
    /// A packet the lib hands to the link at `handed_ns`: it arrives now, or
    /// waits while the link is down.
    fn send(&self, packet: Packet, handed_ns: u64) {
        {
            let mut s = self.lock();
            if !s.link_up || s.draining {
                s.held.push_back((handed_ns, packet));
                return;
            }
        }
        self.handle(packet, handed_ns);
    }

    /// Handle one packet from the lib, as the firmware would.
    fn handle(&self, packet: Packet, handed_ns: u64) {
        let (port, channel, data) = (packet.get_port(), packet.get_channel(), packet.get_data().clone());
        let (now, arrived_ns) = (Instant::now(), monotonic_now_ns());
        let mut s = self.lock();
        let record = |s: &mut State, packet: Uplink| {
            let received = Received { at: now, handed_ns, arrived_ns, packet };
            if let Some(log) = s.uplink_log.as_mut() {
                let line = serde_json::to_string(&UplinkRecord { handed_ns, arrived_ns, packet })
                    .expect("an uplink record serializes");
                if let Err(e) = writeln!(log, "{line}") {
                    tracing::warn!("uplink log not written: {e}");
                    s.uplink_log = None;
                }
            }
            if s.received.len() == KEPT_UPLINK {
                s.received.pop_front();
            }
            s.received.push_back(received);
        };
        match (port, channel, data.first().copied()) {
            (PLATFORM_PORT, 1, Some(0)) => self.reply(PLATFORM_PORT, 1, vec![0, PROTOCOL_VERSION]),
            (PLATFORM_PORT, 1, Some(1)) => {
                let mut reply = vec![1];
                reply.extend_from_slice(FIRMWARE_VERSION.as_bytes());
                self.reply(PLATFORM_PORT, 1, reply);
            }
            (PLATFORM_PORT, 1, Some(2)) => {
                let mut reply = vec![2];
                reply.extend_from_slice(b"Crazyflie 2.1 (simulated)");
                self.reply(PLATFORM_PORT, 1, reply);
            }
            (LOG_PORT, 0, Some(3)) => self.reply(LOG_PORT, 0, toc_info(LOG_TOC.len(), 0x5f1c_0001)),
            (LOG_PORT, 0, Some(2)) if data.len() >= 3 => {
                let index = u16::from_le_bytes([data[1], data[2]]);
                if let Some((group, name, item_type)) = LOG_TOC.get(usize::from(index)) {
                    self.reply(LOG_PORT, 0, toc_item(index, *item_type, group, name));
                }
            }
            (LOG_PORT, 1, Some(command)) => {
                let block = data.get(1).copied().unwrap_or(0);
                let error = match command {
                    // Reset: every block deleted.
                    5 => {
                        s.blocks.clear();
                        0
                    }
                    // Create (v2), with the first variables in the same packet
                    // (cflib sends them there, crazyflie-lib appends them).
                    6 => {
                        s.blocks.insert(block, LogBlock { variables: Vec::new(), period_ms: 10, next_ms: None });
                        s.append_log_variables(block, data.get(2..).unwrap_or_default())
                    }
                    // Append (v2): {type, id u16} each.
                    7 => s.append_log_variables(block, data.get(2..).unwrap_or_default()),
                    // Start: period in 10 ms units.
                    3 => {
                        let time_ms = s.sim.time_ns() / 1_000_000;
                        let period = u64::from(data.get(2).copied().unwrap_or(1).max(1)) * 10;
                        match s.blocks.get_mut(&block) {
                            Some(b) => {
                                b.period_ms = period;
                                b.next_ms = Some(time_ms + period);
                                0
                            }
                            None => ENOENT,
                        }
                    }
                    // Stop.
                    4 => match s.blocks.get_mut(&block) {
                        Some(b) => {
                            b.next_ms = None;
                            0
                        }
                        None => ENOENT,
                    },
                    // Delete.
                    2 => {
                        if s.blocks.remove(&block).is_some() {
                            0
                        } else {
                            ENOENT
                        }
                    }
                    _ => 1,
                };
                let reply = if command == 5 { vec![5, 0, 0] } else { vec![command, block, error] };
                self.reply(LOG_PORT, 1, reply);
            }
            (PARAM_PORT, 0, Some(3)) => self.reply(PARAM_PORT, 0, toc_info(PARAM_TOC.len(), 0x5f1c_0002)),
            (PARAM_PORT, 0, Some(2)) if data.len() >= 3 => {
                let index = u16::from_le_bytes([data[1], data[2]]);
                if let Some((group, name)) = PARAM_TOC.get(usize::from(index)) {
                    self.reply(PARAM_PORT, 0, toc_item(index, PARAM_U8, group, name));
                }
            }
            (PARAM_PORT, 1, _) if data.len() >= 2 => {
                let id = u16::from_le_bytes([data[0], data[1]]);
                if let Some(&value) = s.params.get(usize::from(id)) {
                    self.reply(PARAM_PORT, 1, vec![data[0], data[1], 0, value]);
                }
            }
            (PARAM_PORT, 2, _) if data.len() == 3 => {
                let id = u16::from_le_bytes([data[0], data[1]]);
                if usize::from(id) < PARAM_TOC.len() {
                    s.params[usize::from(id)] = data[2];
                    s.absolute_yaw = s.params[0] == 1;
                    if id == 2 && data[2] != 0 {
                        s.emergency = true;
                    }
                    record(&mut s, Uplink::ParamWrite(id, data[2]));
                    self.reply(PARAM_PORT, 2, data.clone());
                }
            }
            (MEMORY_PORT, 0, Some(1)) => self.reply(MEMORY_PORT, 0, vec![1, 0]),
            (COMMANDER_PORT, 0, _) => {
                if let Some(packet) = LegacyPacket::decode(&data) {
                    s.on_setpoint(packet, now);
                    record(&mut s, Uplink::Setpoint(packet));
                }
            }
            (GENERIC_SETPOINT_PORT, 0, Some(0)) => {
                s.stop_setpoint(now);
                record(&mut s, Uplink::Stop);
            }
            (GENERIC_SETPOINT_PORT, 1, Some(0)) if data.len() == 5 => {
                let ms = u32::from_le_bytes([data[1], data[2], data[3], data[4]]);
                // The commander drops to priority DISABLE, which locks the legacy thrust again.
                s.thrust_locked = true;
                record(&mut s, Uplink::NotifySetpointStop(ms));
            }
            (LOCALIZATION_PORT, 1, Some(8)) => {
                if let Some((pos, quat)) = decode_external_pose(&data) {
                    s.last_external_pose = Some(now);
                    record(&mut s, Uplink::ExternalPose(pos, quat));
                }
            }
            // External position only (cflib's `extpos.send_extpos`): {f32 x, y, z}.
            (LOCALIZATION_PORT, 0, _) if data.len() == 12 => {
                let f = |i: usize| f32::from_le_bytes([data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]]);
                s.last_external_pose = Some(now);
                record(&mut s, Uplink::ExternalPosition([f(0), f(1), f(2)]));
            }
            (HIGH_LEVEL_COMMANDER_PORT, 0, Some(COMMAND_LAND | COMMAND_TAKEOFF)) => {
                if let Some((command, target_z_m, duration_s)) = decode_height_move(&data) {
                    let time_s = s.sim.time_s();
                    if command == COMMAND_LAND {
                        s.lander.engage_to(time_s, target_z_m.into(), Some(duration_s.into()));
                        record(&mut s, Uplink::Land { target_z_m, duration_s });
                    } else {
                        s.lander.take_off_to(time_s, target_z_m.into(), duration_s.into());
                        record(&mut s, Uplink::TakeOff { target_z_m, duration_s });
                    }
                }
            }
            // The high-level commander's stop: its trajectory ends, motors off.
            (HIGH_LEVEL_COMMANDER_PORT, 0, Some(COMMAND_STOP)) => {
                s.stop_setpoint(now);
                record(&mut s, Uplink::Stop);
            }
            (LOCALIZATION_PORT, 1, Some(3)) | (SUPERVISOR_PORT, 1, Some(SUPERVISOR_EMERGENCY_STOP)) => {
                s.emergency = true;
                record(&mut s, Uplink::EmergencyStop);
            }
            (SUPERVISOR_PORT, 0, Some(SUPERVISOR_GET_STATE)) => {
                let mut reply = vec![SUPERVISOR_REPLY | SUPERVISOR_GET_STATE];
                reply.extend_from_slice(&s.supervisor_info().to_le_bytes());
                self.reply(SUPERVISOR_PORT, 0, reply);
            }
            // Arming: brushed Crazyflies arm themselves; success, armed.
            (SUPERVISOR_PORT, 1, Some(SUPERVISOR_ARM)) => {
                self.reply(SUPERVISOR_PORT, 1, vec![SUPERVISOR_REPLY | SUPERVISOR_ARM, 1, 1]);
            }
            // Link echo (ping, bandwidth tests): the same bytes back.
            (LINK_PORT, 0, _) => self.reply(LINK_PORT, 0, data),
            // Link source: the firmware's identification, which cflib waits for.
            (LINK_PORT, 1, _) => {
                let mut answer = LINK_SOURCE_ANSWER.to_vec();
                answer.resize(CRTP_MAX_DATA, 0);
                self.reply(LINK_PORT, 1, answer);
            }
            _ => {}
        }
    }
}

#[async_trait]
impl ConnectionTrait for SimCrazyflie {
    async fn wait_close(&self) -> String {
        self.status.wait_closed().await
    }

    async fn close(&self) {
        self.status.close("closed by the client");
        // What waited for the link goes with the connection (unless a newer one holds the link).
        if Arc::ptr_eq(&self.shared.link().status, &self.status) {
            self.shared.lock().held.clear();
        }
    }

    async fn status(&self) -> ConnectionStatus {
        self.status.status()
    }

    async fn wait_disconnect(&self) {
        self.wait_close().await;
    }

    async fn send_packet(&self, packet: Packet) -> crazyflie_link::error::Result<()> {
        if self.status.closed_reason().is_some() {
            return Err(crazyflie_link::Error::Timeout);
        }
        self.shared.send(packet, monotonic_now_ns());
        Ok(())
    }

    async fn recv_packet(&self) -> crazyflie_link::error::Result<Packet> {
        let mut downlink = self.downlink.lock().await;
        tokio::select! {
            packet = downlink.recv() => packet.ok_or(crazyflie_link::Error::Timeout),
            _ = self.status.wait_closed() => Err(crazyflie_link::Error::Timeout),
        }
    }

    async fn link_statistics(&self) -> Option<RadioLinkStatistics> {
        let up = self.shared.lock().link_up;
        Some(RadioLinkStatistics { link_quality: if up { 1.0 } else { 0.0 }, ..Default::default() })
    }
}
