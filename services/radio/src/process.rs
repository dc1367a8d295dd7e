//! The `radio` process: the Crazyradio link between the bus and one
//! Crazyflie. Connects by URI (a timeout around every connect-time wait) and
//! wakes on every new setpoint, pose and flight event (their iceoryx2 event
//! services) and at least every 5 ms (the watchdog's deadline): each new
//! `<vehicle>/setpoint` goes out at once as a legacy RPYT setpoint, the
//! newest is repeated after 10 ms
//! without a newer one (the thrust-unlock zero packet first, never a setpoint
//! older than 50 ms: in flight `notify_setpoint_stop` and the onboard
//! high-level commander's `land` instead, on the floor a stop setpoint and
//! `notify_setpoint_stop`); every tracked `<vehicle>/pose` goes out as
//! external pose, also while it lands; the log blocks become
//! `<vehicle>/vehicle-telemetry`; an emergency-stop or disarm event stops the
//! motors at once. While no log block comes down it hands nothing over;
//! after 500 ms it takes the link for lost and reconnects (new log blocks,
//! thrust unlocked again), sending only setpoints that are fresh then.
//!
//! [`run`] flies a URI (`radio://`, `usb://`, `udp://` for a firmware SITL or
//! `sim-crazyflie`) or an [`InProcessVehicle`]: a vehicle simulated in the
//! same process (the `radio-sim` binary of the `sim-crazyflie` crate), whose
//! true state then goes out on `<vehicle>/truth`. The radio itself knows
//! nothing of the simulator.

use std::ops::ControlFlow;
use std::time::Duration;

use anyhow::Context;
use crazyflie_link::Connection;
use ipc_types::{
    monotonic_now_ns, node_with_prefix, open_listener, open_publisher, open_subscriber, AttitudeSetpoint, FlightEvent,
    FlightEventKind, Pose, ProcessState, SimTruth, VehicleTelemetry,
};
use std::sync::Arc;

use crazyflie_link::ConnectionTrait;
use tokio::sync::mpsc::error::TrySendError;

use crate::arming::{self, ArmingInputs, ArmingLimits, Refusal, POSES_BEFORE_RESET};
use crate::convert::external_pose_args;
use crate::downlink::DownlinkWatch;
use crate::service::{self, LinkHealth, Outgoing, SetpointGate, TelemetryAssembler, WATCHDOG_RATE_HZ};

/// The radio's options, whatever the vehicle: flatten them into a command line.
#[derive(Debug, Clone, clap::Args)]
pub struct LinkArgs {
    /// The vehicle whose streams the link carries.
    #[command(flatten)]
    pub vehicle: runtime::VehicleArg,
    /// Timeout of each connect-time wait, s.
    #[arg(long, default_value_t = 4.0)]
    pub connect_timeout_s: f64,
    /// Log block period, ms: 10 (100 Hz) to 16; the blocks are how the radio
    /// tells a stalled link within 50 ms.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(10..=crate::downlink::MAX_LOG_PERIOD_MS))]
    pub log_period_ms: u64,
    /// Arming: lowest battery voltage at rest before the motors unlock, V.
    #[arg(long, default_value_t = ArmingLimits::default().min_battery_v)]
    pub min_battery_v: f64,
    /// Arming: largest difference between the onboard yaw and Motive's
    /// before the motors unlock, degrees.
    #[arg(long, default_value_t = ArmingLimits::default().max_yaw_disagreement_deg)]
    pub max_yaw_disagreement_deg: f64,
    /// Motion-capture rigid body forwarded as external pose (any with 0).
    #[arg(long, default_value_t = 0)]
    pub rigid_body_id: i32,
}

/// A Crazyflie simulated in this process, flown through the same
/// crazyflie-lib code as a real one.
pub trait InProcessVehicle: Send + Sync {
    /// A new link to the vehicle: the first connection and each reconnect.
    fn connect(&self) -> Box<dyn ConnectionTrait + Send + Sync>;
    /// Its true states sampled since the last call, oldest first, for `<vehicle>/truth`.
    fn take_truth(&self) -> Vec<SimTruth>;
}

/// What the radio flies.
#[derive(Clone)]
pub enum Link {
    /// A Crazyflie URI: `radio://0/80/2M/E7E7E7E7E7`, `usb://0`, `udp://127.0.0.1:19850`.
    Uri(String),
    /// A vehicle simulated in this process.
    InProcess(Arc<dyn InProcessVehicle>),
}

impl Link {
    fn describe(&self) -> &str {
        match self {
            Self::Uri(uri) => uri,
            Self::InProcess(_) => "the simulated Crazyflie in this process",
        }
    }
}

/// Command line of the `radio` process.
#[derive(Debug, clap::Parser)]
#[command(name = "radio", version, about)]
struct Args {
    /// Crazyflie URI: `radio://0/80/2M/E7E7E7E7E7` (Crazyradio), `usb://0`,
    /// or `udp://127.0.0.1:19850` (a firmware SITL or sim-crazyflie).
    #[arg(long, default_value = "radio://0/80/2M/E7E7E7E7E7")]
    uri: String,
    /// Several Crazyflies instead of `--vehicle`, `--uri` and
    /// `--rigid-body-id`, each its own session in this one process (the
    /// Crazyflies of one Crazyradio share it): a JSON list of
    /// `{"vehicle": "cf1", "uri": "radio://0/80/2M/E7E7E7E701", "rigid_body_id": 1}`.
    /// The other flags apply to each.
    #[arg(long, value_name = "JSON", conflicts_with_all = ["uri", "rigid_body_id", "name"])]
    fleet: Option<String>,
    #[command(flatten)]
    link: LinkArgs,
}

/// One Crazyflie of `radio --fleet`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FleetMember {
    vehicle: String,
    uri: String,
    rigid_body_id: i32,
}

impl Args {
    /// Each Crazyflie to fly, with its options.
    fn crazyflies(&self) -> anyhow::Result<Vec<(LinkArgs, Link)>> {
        let Some(json) = &self.fleet else { return Ok(vec![(self.link.clone(), Link::Uri(self.uri.clone()))]) };
        let members: Vec<FleetMember> = serde_json::from_str(json).context("--fleet: a JSON list of Crazyflies")?;
        anyhow::ensure!(!members.is_empty(), "--fleet: the list names no Crazyflie");
        members
            .into_iter()
            .enumerate()
            .map(|(i, m)| {
                ipc_types::validate_vehicle_name(&m.vehicle)
                    .with_context(|| format!("--fleet: entry {i}: key `vehicle`"))?;
                let vehicle = runtime::VehicleArg { name: m.vehicle };
                Ok((LinkArgs { vehicle, rigid_body_id: m.rigid_body_id, ..self.link.clone() }, Link::Uri(m.uri)))
            })
            .collect()
    }
}

/// Runs the `radio` process: its command line from this process's
/// arguments, the Crazyflie at `--uri` (or each of `--fleet`), until SIGINT/SIGTERM.
pub fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::realtime::apply_from_env();
    runtime::shutdown::install();
    let args = <Args as clap::Parser>::parse();
    let crazyflies = args.crazyflies()?;
    if let Some((_, Link::Uri(uri))) =
        crazyflies.iter().find(|(_, l)| matches!(l, Link::Uri(u) if u.starts_with("sim://")))
    {
        anyhow::bail!(
            "--uri {uri}: the simulated Crazyflie in process is the `radio-sim` binary (a profile's radio = \"sim://\")"
        );
    }
    fly_each(&crazyflies)
}

/// Flies `link` until SIGINT/SIGTERM (a tokio runtime of its own; logging
/// and the shutdown flag set up by the caller); a failed first connect or a
/// bus error ends it with the error logged and exit status 1.
pub fn fly(args: &LinkArgs, link: Link) -> anyhow::Result<()> {
    fly_each(&[(args.clone(), link)])
}

/// [`fly`] for several Crazyflies at once, each its own session (its log
/// lines tagged with its vehicle) in one runtime. A session that fails (a
/// failed first connect, a bus error) ends alone, its error logged: the
/// others fly on, since ending them would leave their Crazyflies to the
/// firmware watchdog, which stops the motors in the air. The process exits
/// with status 1 once every session has ended, if any failed.
fn fly_each(crazyflies: &[(LinkArgs, Link)]) -> anyhow::Result<()> {
    use tracing::Instrument;
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    // The sessions hold the bus's (single-threaded) iceoryx2 ports, so they
    // run as local tasks of this thread; crazyflie-lib's own tasks use the workers.
    let local = tokio::task::LocalSet::new();
    let result = local.block_on(&rt, async {
        let mut sessions = tokio::task::JoinSet::new();
        for (args, link) in crazyflies.iter().cloned() {
            let span = tracing::info_span!("crazyflie", vehicle = %args.vehicle.name);
            let session = async move {
                let ended = run(&args, &link).await;
                if let Err(e) = &ended {
                    tracing::error!("{e:#}");
                }
                ended.is_ok()
            };
            sessions.spawn_local(session.instrument(span));
        }
        let mut failed = 0;
        while let Some(ended) = sessions.join_next().await {
            match ended {
                Ok(true) => {}
                Ok(false) => failed += 1,
                Err(panic) => {
                    tracing::error!("a Crazyflie session panicked: {panic}");
                    failed += 1;
                }
            }
        }
        failed
    });
    rt.shutdown_timeout(Duration::from_millis(500));
    if result > 0 {
        std::process::exit(1);
    }
    Ok(())
}

/// The bus side of the link, kept across reconnects.
struct Bus {
    setpoints: ipc_types::StreamSubscriber<AttitudeSetpoint>,
    poses: ipc_types::StreamSubscriber<Pose>,
    events: ipc_types::StreamSubscriber<FlightEvent>,
    telemetry: ipc_types::StreamPublisher<VehicleTelemetry>,
    heartbeat: runtime::HeartbeatSender,
    /// An in-process vehicle's true state, published as it is sampled.
    truth: Option<(ipc_types::StreamPublisher<SimTruth>, Arc<dyn InProcessVehicle>)>,
}

/// Counters over the whole run.
#[derive(Debug, Default)]
struct Counters {
    setpoints: u64,
    poses: u64,
    late_ticks: u64,
    missed_ticks: u64,
    /// Ticks with nothing handed over because the link was stalled.
    held_back_ticks: u64,
    reconnects: u64,
}

/// How a session with a connected Crazyflie ended.
enum SessionEnd {
    /// SIGINT/SIGTERM: stop packets sent.
    Shutdown,
    /// The link closed, a send failed or no log block came for 500 ms: reconnect.
    LinkLost(String),
}

/// Waits, on this thread, for a new setpoint, pose or flight event of
/// `vehicle` or the watchdog's next deadline, and passes every wake-up to
/// `wakes`; ends when the receiver is gone. Wake-ups nobody takes (while
/// reconnecting) are dropped, not queued.
fn forward_wakes(vehicle: &str, wakes: &tokio::sync::mpsc::Sender<runtime::Wake>) -> anyhow::Result<()> {
    let node = node_with_prefix("radio-wakes", None)?;
    let listeners = [
        open_listener::<AttitudeSetpoint>(&node, vehicle)?,
        open_listener::<Pose>(&node, vehicle)?,
        open_listener::<FlightEvent>(&node, vehicle)?,
    ];
    let mut timer = runtime::DeadlineTimer::at_rate_hz(WATCHDOG_RATE_HZ);
    runtime::wake_loop(&listeners.iter().collect::<Vec<_>>(), &mut timer, |wake| {
        Ok::<_, anyhow::Error>(match wakes.try_send(wake) {
            Err(TrySendError::Closed(_)) => ControlFlow::Break(()),
            _ => ControlFlow::Continue(()),
        })
    })
}

/// The fallback of [`forward_wakes`]: a wake-up on every watchdog deadline,
/// as if samples had come, until the receiver is gone.
fn poll_on_deadlines(wakes: &tokio::sync::mpsc::Sender<runtime::Wake>) {
    let mut timer = runtime::DeadlineTimer::at_rate_hz(WATCHDOG_RATE_HZ);
    loop {
        let tick = timer.wait();
        let wake = runtime::Wake {
            samples: true,
            deadline: Some(tick),
            missed_deadlines: timer.missed_count(),
            woke_ns: monotonic_now_ns(),
        };
        if let Err(TrySendError::Closed(_)) = wakes.try_send(wake) {
            return;
        }
    }
}

async fn run(args: &LinkArgs, link: &Link) -> anyhow::Result<()> {
    let timeout = Duration::from_secs_f64(args.connect_timeout_s);
    // tokio's timers are millisecond-grained and iceoryx2's listeners block:
    // a thread of its own waits for a new setpoint, pose or event or the
    // watchdog's deadline and passes each wake-up on. It starts with the
    // first connection, so connecting is not counted as missed deadlines.
    let (tick_tx, mut ticks) = tokio::sync::mpsc::channel::<runtime::Wake>(4);
    let mut tick_tx = Some(tick_tx);
    let mut gate = SetpointGate::default();
    let mut counters = Counters::default();
    let mut connected_once = false;
    // The bus is opened once the vehicle answered: a failed first connect touches no shared memory.
    let mut bus_node: Option<(ipc_types::BusNode, Bus)> = None;
    while !runtime::shutdown::requested() {
        tracing::info!(link = link.describe(), "connecting");
        let stopped_for_good = gate.emergency_stopped();
        let connecting = async {
            let cf = match link {
                Link::InProcess(vehicle) => service::connect_link(Connection::new(vehicle.connect()), timeout).await?,
                Link::Uri(uri) => service::connect_uri(uri, timeout).await?,
            };
            if stopped_for_good {
                // An emergency stop may have been lost with the old link: first thing on the new one.
                service::within("emergency stop", timeout, cf.supervisor.send_emergency_stop()).await?;
            }
            let (info, logs) = service::configure(&cf, args.log_period_ms, timeout).await?;
            Ok::<_, service::RadioError>((cf, info, logs))
        };
        let (cf, info, logs) = match connecting.await {
            Ok(connected) => connected,
            // The first connect fails the process at once (no dongle, wrong URI, vehicle off).
            Err(e) if !connected_once => return Err(e.into()),
            Err(e) => {
                tracing::warn!("reconnect failed: {e}; retrying (no setpoint is sent meanwhile)");
                tokio::time::sleep(Duration::from_millis(200)).await;
                // Events keep coming meanwhile: an emergency stop goes out first on the new link.
                if let Some((_, bus)) = &mut bus_node {
                    bus.heartbeat.beat(ProcessState::Degraded);
                    if emergency_requested(&bus.events)? {
                        gate.emergency_stop();
                    }
                }
                continue;
            }
        };
        if connected_once {
            counters.reconnects += 1;
        }
        connected_once = true;
        if bus_node.is_none() {
            let node = node_with_prefix("radio", None)?;
            let bus = Bus {
                setpoints: open_subscriber::<AttitudeSetpoint>(&node, &args.vehicle.name)?,
                poses: open_subscriber::<Pose>(&node, &args.vehicle.name)?,
                events: open_subscriber::<FlightEvent>(&node, &args.vehicle.name)?,
                telemetry: open_publisher::<VehicleTelemetry>(&node, &args.vehicle.name)?,
                heartbeat: runtime::HeartbeatSender::open(&node, &args.vehicle.name, "radio")?,
                truth: match link {
                    Link::InProcess(vehicle) => {
                        // The truth stream starts with the bus: states sampled while connecting are dropped.
                        drop(vehicle.take_truth());
                        Some((open_publisher::<SimTruth>(&node, &args.vehicle.name)?, vehicle.clone()))
                    }
                    Link::Uri(_) => None,
                },
            };
            bus_node = Some((node, bus));
        }
        if let Some(tick_tx) = tick_tx.take() {
            let vehicle = args.vehicle.name.clone();
            std::thread::spawn(move || {
                // The watchdog must never stop: if waiting on the bus fails
                // (or panics), poll it on the watchdog's deadlines instead.
                let waited =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| forward_wakes(&vehicle, &tick_tx)));
                if !matches!(waited, Ok(Ok(()))) {
                    tracing::error!(
                        "waiting for the bus's events failed ({}); polling the bus at {WATCHDOG_RATE_HZ} Hz instead",
                        match &waited {
                            Ok(Err(e)) => format!("{e:#}"),
                            _ => "the thread panicked".to_owned(),
                        }
                    );
                    poll_on_deadlines(&tick_tx);
                }
            });
        }
        let Some((_, bus)) = &mut bus_node else { unreachable!("the bus was opened above") };
        tracing::info!(firmware = %info.firmware, "connected; absolute-yaw mode, log blocks every {} ms", args.log_period_ms);
        gate.new_link();
        while ticks.try_recv().is_ok() {}
        let ended = match session(args, bus, &cf, logs, &mut ticks, &mut gate, &mut counters).await {
            Ok(ended) => ended,
            Err(e) => {
                // A bus error ends the process, never without the stop packets.
                let _ = tokio::time::timeout(Duration::from_millis(500), service::stop(&cf)).await;
                return Err(e);
            }
        };
        match ended {
            SessionEnd::Shutdown => {
                let _ = tokio::time::timeout(Duration::from_millis(500), async {
                    // Give the uplink task time to flush the stop packets, then close the link.
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    cf.disconnect().await;
                })
                .await;
                break;
            }
            SessionEnd::LinkLost(reason) => {
                tracing::warn!("link lost ({reason}); reconnecting, no setpoint is sent meanwhile");
                // Closing drops whatever crazyflie-link still queues for the old link.
                let _ = tokio::time::timeout(Duration::from_millis(500), cf.disconnect()).await;
            }
        }
    }
    tracing::info!(
        sent_setpoints = counters.setpoints,
        sent_poses = counters.poses,
        late_ticks = counters.late_ticks,
        missed_ticks = counters.missed_ticks,
        held_back_ticks = counters.held_back_ticks,
        reconnects = counters.reconnects,
        "stopped"
    );
    Ok(())
}

/// Drains `events`; whether an emergency stop or a disarm was among them.
fn emergency_requested(events: &ipc_types::StreamSubscriber<FlightEvent>) -> anyhow::Result<bool> {
    let mut stop = false;
    events.drain(|event| match event.kind() {
        Ok(FlightEventKind::EmergencyStop | FlightEventKind::Disarm) => stop = true,
        Ok(kind) => tracing::info!(?kind, "event (the controller and waypointer act on it)"),
        Err(e) => tracing::warn!("bad event: {e}"),
    })?;
    Ok(stop)
}

/// While emergency-stopped, the supervisor's emergency stop is sent again this often, ns.
const EMERGENCY_REPEAT_NS: u64 = 100_000_000;

/// One connection's life: setpoints, poses, events, log blocks,
/// until shutdown (stop packets sent) or the link is lost.
async fn session(
    args: &LinkArgs,
    bus: &mut Bus,
    cf: &crazyflie_lib::Crazyflie,
    mut logs: tokio::sync::mpsc::UnboundedReceiver<service::LogSample>,
    ticks: &mut tokio::sync::mpsc::Receiver<runtime::Wake>,
    gate: &mut SetpointGate,
    counters: &mut Counters,
) -> anyhow::Result<SessionEnd> {
    let lost = |e: crazyflie_lib::Error| SessionEnd::LinkLost(e.to_string());
    let period_ns = (1e9 / WATCHDOG_RATE_HZ) as u64;
    let mut telemetry = TelemetryAssembler::default();
    let mut newest: Option<AttitudeSetpoint> = None;
    let mut stats_timer = tokio::time::interval(Duration::from_secs(1));
    let (mut link, mut reported_battery) = (LinkHealth::default(), false);
    // The echo round trip is measured beside the loop, so a slow answer never holds a setpoint back.
    type Ping<'a> = std::pin::Pin<Box<dyn std::future::Future<Output = Option<f64>> + Send + 'a>>;
    let no_ping = || -> Ping<'_> { Box::pin(std::future::pending()) };
    let (mut ping, mut ping_pending) = (no_ping(), false);
    let mut last_index = None;
    let mut downlink = DownlinkWatch::new(monotonic_now_ns());
    let mut last_emergency_ns: Option<u64> = None;
    let mut stalled = false;
    let limits =
        ArmingLimits { min_battery_v: args.min_battery_v, max_yaw_disagreement_deg: args.max_yaw_disagreement_deg };
    let (mut arming_inputs, mut poses_forwarded, mut last_refusal) = (ArmingInputs::default(), 0u32, None::<Refusal>);
    let disconnected = cf.wait_disconnect();
    tokio::pin!(disconnected);
    // Its launcher died: the controller with it, so the onboard land flies
    // (the stale-setpoint rule below); once the motors are off, the radio stops.
    let (mut orphan, mut motors_off) = (runtime::shutdown::OrphanStop::default(), false);
    while !runtime::shutdown::requested() && !orphan.due(motors_off) {
        tokio::select! {
            reason = &mut disconnected => return Ok(SessionEnd::LinkLost(reason)),
            wake = ticks.recv() => {
                let wake = wake.context("the radio's wake-up thread ended")?;
                if let Some(tick) = wake.deadline {
                    // Late: woke more than 0.2 periods after the deadline; missed: deadlines skipped.
                    counters.late_ticks += u64::from(tick.lateness_ns * 5 > period_ns);
                    counters.missed_ticks += last_index.map_or(0, |last: u64| tick.index.saturating_sub(last + 1));
                    last_index = Some(tick.index);
                }
                bus.heartbeat.beat(if stalled { ProcessState::Degraded } else { ProcessState::Running });
                let now_ns = monotonic_now_ns();
                if let Some((publisher, vehicle)) = &bus.truth {
                    for sample in vehicle.take_truth() {
                        publisher.publish(sample)?;
                    }
                }
                if emergency_requested(&bus.events)? {
                    gate.emergency_stop();
                    last_emergency_ns = None;
                }
                // Sent at once, then again every 100 ms: a packet lost with the link must not be the only one.
                if gate.emergency_stopped() && last_emergency_ns.is_none_or(|t| now_ns - t >= EMERGENCY_REPEAT_NS) {
                    if let Err(e) = cf.supervisor.send_emergency_stop().await {
                        return Ok(lost(e));
                    }
                    if last_emergency_ns.is_none() {
                        tracing::warn!("emergency stop sent; the Crazyflie stays locked until it is restarted");
                    }
                    last_emergency_ns = Some(now_ns);
                }
                if downlink.lost(now_ns) {
                    let silent_ms = crate::downlink::LOST_NS / 1_000_000;
                    return Ok(SessionEnd::LinkLost(format!("no log block for {silent_ms} ms")));
                }
                if downlink.stalled(now_ns) != stalled {
                    stalled = !stalled;
                    if stalled {
                        tracing::warn!(
                            "no log block for {} ms: link stalled, holding setpoints and poses back",
                            crate::downlink::STALL_NS / 1_000_000
                        );
                    } else {
                        tracing::info!("log blocks again: link back, fresh setpoints only");
                    }
                }
                let mut tracked = Vec::new();
                bus.poses.drain(|p| {
                    if p.tracking_valid == 1 && (args.rigid_body_id == 0 || p.rigid_body_id == args.rigid_body_id) {
                        tracked.push(p);
                    }
                })?;
                if stalled {
                    // Anything handed over now would wait in the link's queue and arrive stale.
                    counters.held_back_ticks += 1;
                    continue;
                }
                for pose in &tracked {
                    let (pos, quat) = external_pose_args(pose);
                    if let Err(e) = cf.localization.external_pose.send_external_pose(pos, quat).await {
                        return Ok(lost(e));
                    }
                    counters.poses += 1;
                    poses_forwarded += 1;
                    arming_inputs.motive_yaw_rad = Some(pose.yaw_rad());
                    gate.pose_forwarded(pose);
                }
                // Never in the air: a reset restarts the estimate the onboard attitude law flies on.
                if !arming_inputs.estimator_reset && poses_forwarded >= POSES_BEFORE_RESET && !gate.flying() {
                    if let Err(e) = service::reset_kalman(cf).await {
                        return Ok(lost(e));
                    }
                    arming_inputs.estimator_reset = true;
                    tracing::info!("Kalman estimator reset on the external poses");
                }
                arming_inputs.onboard_yaw_rad = telemetry.yaw_rad().map(f64::from);
                arming_inputs.battery_v = telemetry.battery_v().map(f64::from);
                let refusal = arming::check(&limits, &arming_inputs).err();
                let kind = |r: &Option<Refusal>| r.as_ref().map(std::mem::discriminant);
                if kind(&refusal) != kind(&last_refusal) {
                    match &refusal {
                        Some(r @ (Refusal::Waiting | Refusal::EstimatorNotReset)) => tracing::info!("{r}"),
                        Some(r) => tracing::warn!("{r}"),
                        None => tracing::info!("arming checks passed: the motors may unlock"),
                    }
                }
                last_refusal = refusal;
                gate.set_refusal(refusal);
                if let Some(sp) = bus.setpoints.latest()? {
                    newest = Some(sp);
                }
                // The age is judged now, not at the tick's start: the poses above
                // were awaited on the link, and a setpoint must be fresh when handed over.
                let decision = gate.tick(monotonic_now_ns(), newest.as_ref());
                match decision {
                    Outgoing::Stop => tracing::warn!(
                        "setpoints stopped (none newer than 50 ms): stop setpoint and notify_setpoint_stop sent"
                    ),
                    Outgoing::Land(plan) => tracing::warn!(
                        duration_s = plan.duration_s,
                        "setpoints stopped in flight (none newer than 50 ms): notify_setpoint_stop and the \
                         high-level commander's land sent; external poses go on"
                    ),
                    Outgoing::UnlockThen(_) => tracing::info!("setpoints arrived: thrust unlocked, streaming them"),
                    _ => {}
                }
                counters.setpoints += u64::from(matches!(decision, Outgoing::Setpoint(_) | Outgoing::UnlockThen(_)));
                match service::send(cf, decision, newest.as_ref()).await {
                    Ok(service::Sent::All) => {}
                    Ok(service::Sent::UnlockOnly) => gate.unlock_only(),
                    Err(e) => return Ok(lost(e)),
                }
            }
            Some(sample) = logs.recv() => {
                downlink.heard(monotonic_now_ns());
                if let Some(sample) = telemetry.push(&sample, link) {
                    motors_off = sample.motor_pwm == [0; 4];
                    if let Err(e) = bus.telemetry.publish(sample) {
                        tracing::warn!("vehicle telemetry not published: {e}");
                    }
                }
                if let (false, Some(v)) = (reported_battery, telemetry.battery_v()) {
                    reported_battery = true;
                    tracing::info!(battery_v = format!("{v:.2}"), "vehicle telemetry streaming");
                }
            }
            _ = stats_timer.tick() => {
                link.quality = cf.link_service.get_statistics().await.link_quality.unwrap_or(1.0);
                // One echo at a time (the lib gives up after 1 s): a late answer is never taken for the next one's.
                if !std::mem::replace(&mut ping_pending, true) {
                    ping = Box::pin(async { cf.link_service.ping().await.ok() });
                }
            }
            round_trip_ms = &mut ping => {
                if let Some(ms) = round_trip_ms {
                    link.latency_ms = ms as f32;
                }
                (ping, ping_pending) = (no_ping(), false);
            }
        }
    }
    // Never leave the firmware's watchdog to catch a stopped stream.
    let stopped = tokio::time::timeout(Duration::from_millis(500), service::stop(cf)).await;
    tracing::info!(stop_sent = matches!(stopped, Ok(Ok(()))), "shutdown: stop setpoint and notify_setpoint_stop sent");
    Ok(SessionEnd::Shutdown)
}
