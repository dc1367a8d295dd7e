//! The `radio` process flying the link-level simulated Crazyflie (in
//! process, `radio-sim`, or `sim-crazyflie` over cflib's UDP protocol) with the real
//! mocap, controller and waypointer processes, under injected faults: the
//! radio link down for 1 s, the controller killed in a half-metre hover
//! (the onboard land, judged from the `<vehicle>/truth` stream), an
//! emergency stop. What the radio handed to the link is read back from the
//! simulated Crazyflie's uplink log and matched against the setpoints the
//! recorder saw on the bus.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use common::{repo, scratch, Bus, Running, DEADLINE_HZ, POSE_HZ};
use ipc_types::{monotonic_now_ns, node_with_prefix, open_subscriber, AttitudeSetpoint, SimTruth, VehicleTelemetry};
use radio::convert::{rpyt_from_setpoint, LegacyPacket};
use sim_crazyflie::sim_link::{Uplink, UplinkRecord};

const MS: u64 = 1_000_000;

/// One flight at a time: each is six real-time processes, and four at once
/// on two cores would measure the machine, not the radio.
static ONE_FLIGHT_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
/// The radio's setpoint age limit, ns.
const MAX_AGE_NS: u64 = radio::service::MAX_SETPOINT_AGE_NS;

/// Which simulated Crazyflie the radio flies.
enum Link<'a> {
    /// In the radio process (`radio-sim`), with these fault-injection options.
    InProcess(&'a [&'a str]),
    /// `udp://`, the `sim-crazyflie` process.
    Udp,
}

/// The processes of one simulated-radio flight of a mission.
struct RadioFlight {
    radio: Running,
    controller: Running,
    others: Vec<Running>,
    uplink_log: PathBuf,
    recording: PathBuf,
}

impl RadioFlight {
    /// A flight of `deploy/missions/ground-effect-short.toml` with MRAC-RBF.
    fn start(bus: &Bus, dir: &Path, link: Link) -> Self {
        Self::start_mission(bus, dir, link, "ground-effect-short.toml", "mrac-rbf")
    }

    /// A flight of `deploy/missions/<mission>` with the altitude law `controller`.
    fn start_mission(bus: &Bus, dir: &Path, link: Link, mission: &str, controller: &str) -> Self {
        Self::start_on(bus, dir, link, mission, controller, &repo().join("deploy/plants/thesis-ground-effect.toml"))
    }

    /// [`Self::start_mission`] with the simulated Crazyflie flying `plant`.
    fn start_on(bus: &Bus, dir: &Path, link: Link, mission: &str, controller: &str, plant: &Path) -> Self {
        let root = repo();
        let port = common::free_udp_port().to_string();
        let listen = format!("127.0.0.1:{port}");
        let (uplink_log, recording) = (dir.join("uplink.jsonl"), dir.join("flight.mcap"));
        let recorder = Running::spawn(bus.command("recorder").arg("--out").arg(&recording));
        let command_port = common::free_udp_port().to_string();
        let natnet_command = format!("127.0.0.1:{command_port}");
        let mut mocap = bus.command("mocap");
        mocap.args(["--listen", &listen, "--server", "127.0.0.1", "--command-port", &command_port]);
        let mocap = Running::spawn(&mut mocap);
        let waypointer =
            Running::spawn(bus.command("waypointer").arg("--mission").arg(root.join("deploy/missions").join(mission)));
        let controller = Running::spawn(
            bus.command("controller")
                .args(["--controller", controller, "--controller-config"])
                .arg(root.join("deploy/controllers/thesis.toml")),
        );
        let mut others = vec![mocap, waypointer, recorder];
        let simulated = |command: &mut std::process::Command| {
            command.args([
                "--natnet-target",
                &listen,
                "--natnet-command",
                &natnet_command,
                "--rigid-body-id",
                "1",
                "--plant",
            ]);
            command.arg(plant).arg("--sim-uplink-log").arg(&uplink_log);
        };
        let mut radio = bus.command(match link {
            Link::InProcess(_) => "radio-sim",
            Link::Udp => "radio",
        });
        match link {
            Link::InProcess(faults) => {
                radio.args(faults);
                simulated(&mut radio);
            }
            Link::Udp => {
                let server = format!("127.0.0.1:{}", common::free_udp_port());
                let mut vehicle = bus.command("sim-crazyflie");
                simulated(vehicle.args(["--listen", &server]));
                others.push(Running::spawn(&mut vehicle));
                common::wait_for_udp_listener(&server);
                radio.args(["--uri", &format!("udp://{server}"), "--rigid-body-id", "1"]);
            }
        }
        Self { radio: Running::spawn(&mut radio), controller, others, uplink_log, recording }
    }

    /// Ctrl-C to every process and waits until each has ended: the
    /// controller first (the radio then stops the motors), the radio next
    /// (its shutdown stop packets), the recorder last, so it has every
    /// setpoint the radio could have sent.
    fn stop(mut self) -> (Vec<UplinkRecord>, Vec<AttitudeSetpoint>) {
        let stop = |process: &mut Running| {
            process.signal(libc::SIGINT);
            process.0.wait().unwrap()
        };
        stop(&mut self.controller);
        let radio_status = stop(&mut self.radio);
        assert!(radio_status.success(), "radio: {radio_status}");
        for process in &mut self.others {
            stop(process);
        }
        (uplink(&self.uplink_log), bus_setpoints(&self.recording))
    }
}

fn uplink(file: &Path) -> Vec<UplinkRecord> {
    std::fs::read_to_string(file)
        .unwrap()
        .lines()
        .enumerate()
        .map(|(i, line)| serde_json::from_str(line).unwrap_or_else(|e| panic!("{}:{}: {e}", file.display(), i + 1)))
        .collect()
}

fn bus_setpoints(recording: &Path) -> Vec<AttitudeSetpoint> {
    let bytes = std::fs::read(recording).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/cf1/setpoint")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect()
}

fn setpoints(uplink: &[UplinkRecord]) -> Vec<(UplinkRecord, LegacyPacket)> {
    uplink
        .iter()
        .filter_map(|r| match r.packet {
            Uplink::Setpoint(p) => Some((*r, p)),
            _ => None,
        })
        .collect()
}

/// For every setpoint handed to the link except the zero-thrust unlocks,
/// its age at hand-off: the newest bus setpoint with the same bytes
/// published before it. Panics on a setpoint that never was on the bus.
/// The recorder subscribes while the others start, so what went out in the
/// first 50 ms of its recording may come from samples before it and is left out.
fn hand_off_ages_ns(uplink: &[UplinkRecord], bus: &[AttitudeSetpoint]) -> Vec<(u64, u64)> {
    let recorded_from_ns = bus.iter().map(|sp| sp.header.timestamp_ns).min().expect("setpoints recorded");
    let mut published: HashMap<[u8; 14], Vec<u64>> = HashMap::new();
    for sp in bus {
        published
            .entry(LegacyPacket::from_rpyt(&rpyt_from_setpoint(sp)).to_bytes())
            .or_default()
            .push(sp.header.timestamp_ns);
    }
    setpoints(uplink)
        .into_iter()
        .filter(|(r, p)| {
            r.handed_ns > recorded_from_ns + MAX_AGE_NS && *p != LegacyPacket::from_rpyt(&radio::convert::Rpyt::UNLOCK)
        })
        .map(|(r, p)| {
            let stamps = published.get(&p.to_bytes()).unwrap_or_else(|| panic!("{p:?} was never on the bus"));
            let stamp = stamps.iter().filter(|&&t| t <= r.handed_ns).max().expect("published before it was sent");
            (r.handed_ns, r.handed_ns - stamp)
        })
        .collect()
}

/// The mean rate of events at `times_ns`, Hz.
fn rate_hz(times_ns: &[u64]) -> f64 {
    (times_ns.len() - 1) as f64 / ((times_ns[times_ns.len() - 1] - times_ns[0]) as f64 * 1e-9)
}

/// Asserts that `rate_hz`, the rate at which the radio handed setpoints to
/// the link while they were fresh, is what the radio promises: each new
/// setpoint at once, so at most the controller's (its deadlines and the
/// fresh poses between them), and the newest again after
/// [`radio::service::REPEAT_AFTER_NS`] without a newer one, so at least that
/// repeat's rate (a loaded radio hands over only the newest of the
/// setpoints that came while it waited); `tolerance_hz` either way.
fn assert_link_setpoint_rate(rate_hz: f64, tolerance_hz: f64, what: &str) {
    let repeat_hz = 1e9 / radio::service::REPEAT_AFTER_NS as f64;
    assert!(
        (repeat_hz - tolerance_hz..=DEADLINE_HZ + POSE_HZ + tolerance_hz).contains(&rate_hz),
        "{what} at {rate_hz:.2} Hz: expected at least the {repeat_hz} Hz repeat, at most the controller's \
         {DEADLINE_HZ} Hz deadlines and {POSE_HZ} Hz poses"
    );
}

/// Setpoints that reached the link more than the age limit after they were handed over.
fn arrived_late(uplink: &[UplinkRecord]) -> Vec<(UplinkRecord, LegacyPacket)> {
    setpoints(uplink).into_iter().filter(|(r, _)| r.arrived_ns - r.handed_ns > MAX_AGE_NS).collect()
}

/// Flies for `flight`, the simulated radio link down for `drop_s` seconds from 8 s on.
fn fly_with_link_drop(name: &str, drop_s: &str, flight: Duration) -> (Vec<UplinkRecord>, Vec<AttitudeSetpoint>) {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (bus, dir) = (Bus::new(name), scratch(name));
    let faults = ["--sim-drop-link-at-s", "8", "--sim-drop-link-for-s", drop_s];
    let radio = RadioFlight::start(&bus, &dir, Link::InProcess(&faults));
    std::thread::sleep(flight);
    radio.stop()
}

fn airborne(uplink: &[UplinkRecord]) -> bool {
    let thrusts: Vec<u16> = setpoints(uplink).iter().rev().take(200).map(|(_, p)| p.thrust).collect();
    thrusts.len() == 200 && thrusts.iter().all(|&t| t > 42000)
}

/// Waits up to 20 s until the last second of setpoints all lifted.
fn wait_airborne(flight: &RadioFlight) {
    for _ in 0..200 {
        std::thread::sleep(Duration::from_millis(100));
        if flight.uplink_log.exists() && airborne(&uplink(&flight.uplink_log)) {
            return;
        }
    }
    panic!("the simulated Crazyflie never took off");
}

/// Issue 11's arming checks in a whole flight: the radio selects the Kalman
/// estimator at connect and resets it once poses flow; with the battery
/// reading 3.6 V at rest (below the 3.7 V default) it never unlocks the
/// motors, while external poses go on.
#[test]
fn a_low_battery_keeps_the_motors_locked_and_the_kalman_filter_is_selected_and_reset() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (bus, dir) = (Bus::new("lowbattery"), scratch("lowbattery"));
    let root = repo().canonicalize().unwrap();
    let thesis = std::fs::read_to_string(root.join("deploy/plants/thesis-ground-effect.toml")).unwrap();
    let vehicles = format!("\"{}/deploy/vehicles/", root.display());
    let low_battery = thesis.replace("\"../vehicles/", &vehicles)
        + "\n[[effect]]\nid = \"battery-sag\"\nfull_voltage_v = 3.6\nempty_voltage_v = 3.0\n";
    let plant = dir.join("low-battery.toml");
    std::fs::write(&plant, low_battery).unwrap();
    let flight =
        RadioFlight::start_on(&bus, &dir, Link::InProcess(&[]), "ground-effect-short.toml", "mrac-rbf", &plant);
    // The mission idles 2 s, then takes off.
    std::thread::sleep(Duration::from_secs(6));
    let (uplink, _) = flight.stop();
    let writes: Vec<(u16, u8)> = uplink
        .iter()
        .filter_map(|r| if let Uplink::ParamWrite(id, v) = r.packet { Some((id, v)) } else { None })
        .collect();
    // sim_link's parameter ids: 4 stabilizer.estimator, 5 kalman.resetEstimation.
    assert!(writes.contains(&(4, 2)), "the Kalman estimator selected: {writes:?}");
    let resets: Vec<u8> = writes.iter().filter(|(id, _)| *id == 5).map(|&(_, v)| v).collect();
    assert_eq!(resets, [1, 0], "the Kalman filter reset once: {writes:?}");
    let poses = uplink.iter().filter(|r| matches!(r.packet, Uplink::ExternalPose(..))).count();
    assert!(poses > 400, "external poses went on: {poses}");
    let thrusts: Vec<u16> = setpoints(&uplink).iter().map(|(_, p)| p.thrust).collect();
    assert!(thrusts.is_empty(), "no setpoint at all, the thrust stays locked: {} sent", thrusts.len());
}

/// Issue 11's yaw check in a whole flight: with the rigid body defined 20
/// degrees off the vehicle's forward axis (the simulated Motive's `twisted`
/// fault from the start), Motive's yaw and the onboard one disagree and the
/// motors stay locked under the default 10-degree limit; with the limit at
/// 30 degrees the same flight unlocks and lifts, so it is the yaw that kept them.
#[test]
fn a_rigid_body_twisted_20_degrees_keeps_the_motors_locked_until_the_limit_allows_it() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let twisted = ["--mocap-fault", "twisted", "--mocap-fault-at-s", "0"];
    let lifting_setpoints = |name: &str, limit: Option<&str>| {
        let (bus, dir) = (Bus::new(name), scratch(name));
        let mut args = twisted.to_vec();
        args.extend(limit.map(|deg| ["--max-yaw-disagreement-deg", deg]).into_iter().flatten());
        let flight = RadioFlight::start(&bus, &dir, Link::InProcess(&args));
        // The mission idles 2 s, then takes off.
        std::thread::sleep(Duration::from_secs(6));
        let (uplink, _) = flight.stop();
        assert!(uplink.iter().any(|r| matches!(r.packet, Uplink::ExternalPose(..))), "{name}: poses went on");
        setpoints(&uplink).iter().filter(|(_, p)| p.thrust > 0).count()
    };
    assert_eq!(lifting_setpoints("yawlocked", None), 0, "the motors stayed locked at the 10-degree default");
    let allowed = lifting_setpoints("yawallowed", Some("30"));
    assert!(allowed > 200, "with a 30-degree limit the motors unlock: {allowed} lifting setpoints");
}

#[test]
fn a_one_second_link_drop_reconnects_and_never_sends_a_stale_setpoint() {
    let (uplink, bus) = fly_with_link_drop("radiodrop", "1", Duration::from_secs(16));

    // The outage: nothing arrived for about a second, then the link came back.
    let arrivals: Vec<u64> = uplink.iter().map(|r| r.arrived_ns).collect();
    let (gap_at, gap) = arrivals.windows(2).map(|w| (w[0], w[1] - w[0])).max_by_key(|&(_, g)| g).unwrap();
    eprintln!("longest silence on the uplink: {} ms", gap / MS);
    assert!(gap > 800 * MS, "the link drop shows as a silence of {} ms", gap / MS);
    // Reconnected: absolute-yaw mode selected again, then flown on.
    let yaw_mode_writes = uplink.iter().filter(|r| r.packet == Uplink::ParamWrite(0, 1)).count();
    assert_eq!(yaw_mode_writes, 2, "one connect, one reconnect");
    // The Kalman filter is reset on the floor only, never after the reconnect in
    // the air (sim_link's parameter 5 is kalman.resetEstimation).
    let mut last_thrust = 0;
    for record in &uplink {
        match record.packet {
            Uplink::Setpoint(p) => last_thrust = p.thrust,
            Uplink::ParamWrite(5, 1) => assert_eq!(last_thrust, 0, "a Kalman reset in the air"),
            _ => {}
        }
    }
    let after: Vec<_> = setpoints(&uplink).into_iter().filter(|(r, _)| r.arrived_ns > gap_at + gap).collect();
    // The controller's failsafe saw no vehicle telemetry for 0.5 s (link
    // lost) and lands the vehicle where it is: setpoints flow again, the
    // landing's, not the mission's.
    assert!(after.len() > 400, "setpoints flow again after the reconnect: {}", after.len());
    assert_eq!(after.first().map(|(_, p)| p.thrust), Some(0), "the reconnect starts with the thrust unlock");

    let ages = hand_off_ages_ns(&uplink, &bus);
    let oldest = ages.iter().map(|&(_, age)| age).max().unwrap();
    eprintln!("{} setpoints handed to the link, the oldest {:.1} ms old", ages.len(), oldest as f64 / MS as f64);
    assert!(ages.len() > 2000);
    assert!(oldest <= MAX_AGE_NS, "a setpoint {} ms old was sent", oldest / MS);
    // Nor did any arrive stale: the radio stops handing setpoints over once
    // the log blocks stop (50 ms), and after 500 ms drops the connection
    // with whatever waited in the link's queue.
    let late = arrived_late(&uplink).len();
    assert_eq!(late, 0, "{late} setpoints waited out the outage in the link's queue");

    // Shutdown: a stop setpoint and notify_setpoint_stop are the last packets.
    let tail: Vec<_> = uplink.iter().rev().take(2).map(|r| r.packet).collect();
    assert_eq!(tail, [Uplink::NotifySetpointStop(0), Uplink::Stop]);
}

#[test]
fn a_short_link_drop_queues_only_the_first_50_ms_and_keeps_the_connection() {
    let (uplink, bus) = fly_with_link_drop("radioblip", "0.3", Duration::from_secs(11));

    // 300 ms is below the radio's 500 ms and crazyflie-link's 1 s: the same connection flies on.
    let yaw_mode_writes = uplink.iter().filter(|r| r.packet == Uplink::ParamWrite(0, 1)).count();
    assert_eq!(yaw_mode_writes, 1, "no reconnect");
    // What the radio handed over before it saw the stall waited in the
    // link's queue and arrived late: all of it from the first 50 ms (plus a
    // watchdog period) of the outage, then nothing until the log blocks
    // came back; at most 60 ms of setpoints (deadlines and fresh poses).
    let late = arrived_late(&uplink);
    eprintln!("{} setpoints queued into the outage", late.len());
    assert!(!late.is_empty(), "the simulated link holds packets while down");
    let handed: Vec<u64> = late.iter().map(|(r, _)| r.handed_ns).collect();
    let window_ms = (handed[handed.len() - 1] - handed[0]) as f64 / 1e6;
    assert!(
        window_ms <= 60.0 && late.len() as f64 <= 0.060 * (DEADLINE_HZ + POSE_HZ),
        "{} setpoints over {window_ms:.1} ms went into the queue",
        late.len()
    );
    let back = late.last().unwrap().0.arrived_ns;
    let fresh = setpoints(&uplink).into_iter().find(|(r, _)| r.arrived_ns > back).expect("setpoints after the outage");
    assert!(fresh.0.arrived_ns - fresh.0.handed_ns <= MAX_AGE_NS, "then fresh ones");
    let oldest = hand_off_ages_ns(&uplink, &bus).iter().map(|&(_, age)| age).max().unwrap();
    assert!(oldest <= MAX_AGE_NS, "a setpoint {} ms old was handed over", oldest / MS);
}

/// Reads the truth stream every millisecond into `into` until `done` says so (or 40 s pass).
fn record_truth(
    truth: &ipc_types::StreamSubscriber<SimTruth>,
    into: &mut Vec<SimTruth>,
    done: impl Fn(&[SimTruth]) -> bool,
) {
    let give_up = std::time::Instant::now() + Duration::from_secs(40);
    while !done(into) {
        assert!(std::time::Instant::now() < give_up, "gave up waiting; the last state: {:?}", into.last());
        truth.drain(|s| into.push(s)).unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Whether the last second of `truth` hovered steadily near `z_m` (within 3 cm, under 2 cm/s).
fn steady_at(truth: &[SimTruth], z_m: f64) -> bool {
    let Some(last) = truth.last() else { return false };
    let second: Vec<_> =
        truth.iter().filter(|s| s.header.timestamp_ns + 1_000 * MS >= last.header.timestamp_ns).collect();
    second.len() >= 190
        && second
            .iter()
            .all(|s| (s.position_m[2] - z_m).abs() < 0.03 && s.velocity_mps[2].abs() < 0.02 && s.on_floor == 0)
}

#[test]
fn a_killed_controller_in_a_half_metre_hover_lands_onboard_within_5_s() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::new("radiokill");
    let dir = scratch("radiokill");
    let node = node_with_prefix("radio-kill-test", Some(&bus.prefix)).unwrap();
    let truth = open_subscriber::<SimTruth>(&node, "cf1").unwrap();
    let telemetry = open_subscriber::<VehicleTelemetry>(&node, "cf1").unwrap();
    let mut flight = RadioFlight::start_mission(&bus, &dir, Link::InProcess(&[]), "hover-half-metre.toml", "mrac-rbf");
    let mut states = Vec::new();
    record_truth(&truth, &mut states, |t| steady_at(t, 0.5));
    let flying = telemetry.latest().unwrap().unwrap();
    assert!(flying.link_quality == 1.0 && flying.link_latency_ms > 0.0, "link health measured: {flying:?}");
    flight.controller.0.kill().unwrap();
    let killed_ns = monotonic_now_ns();
    let kill_z = states.last().unwrap().position_m[2];
    record_truth(&truth, &mut states, |t| t.last().is_some_and(|s| s.header.timestamp_ns > killed_ns + 6_000 * MS));
    let (uplink, bus) = flight.stop();

    // The radio: notify_setpoint_stop, then the land, once the last setpoint aged past 50 ms.
    let after_kill: Vec<&UplinkRecord> = uplink.iter().filter(|r| r.arrived_ns > killed_ns).collect();
    let notify =
        after_kill.iter().position(|r| r.packet == Uplink::NotifySetpointStop(0)).expect("notify_setpoint_stop");
    let land = *after_kill[notify + 1];
    let Uplink::Land { target_z_m, duration_s } = land.packet else { panic!("after the notify: {:?}", land.packet) };
    eprintln!(
        "land packet {:.1} ms after the kill: to z {target_z_m} m over {duration_s:.2} s (from {kill_z:.3} m)",
        (land.arrived_ns - killed_ns) as f64 / 1e6
    );
    assert!(land.arrived_ns <= killed_ns + 200 * MS, "the land after {} ms", (land.arrived_ns - killed_ns) / MS);
    let height = kill_z - f64::from(radio::service::LAND_TARGET_Z_M);
    assert!(
        target_z_m == radio::service::LAND_TARGET_Z_M && (f64::from(duration_s) - height / 0.2).abs() < 0.1,
        "{:?}",
        land.packet
    );
    let end_ns = killed_ns + 6_000 * MS;
    let before_end = |r: &&&UplinkRecord| r.arrived_ns < end_ns;
    assert!(!after_kill.iter().filter(before_end).any(|r| r.packet == Uplink::Stop), "no stop packet: the land flies");
    // External poses keep going to the onboard estimator while it lands.
    let poses: Vec<u64> = after_kill[notify..]
        .iter()
        .filter(|r| {
            matches!(r.packet, Uplink::ExternalPose(..))
                && r.arrived_ns < land.arrived_ns + (f64::from(duration_s) * 1e9) as u64
        })
        .map(|r| r.handed_ns)
        .collect();
    let pose_hz = rate_hz(&poses);
    eprintln!("external poses during the land: {} at {pose_hz:.1} Hz", poses.len());
    assert!((pose_hz - 120.0).abs() <= 5.0, "external poses at {pose_hz:.1} Hz during the land");
    // Until the kill only fresh setpoints: the last one published before it, repeated up to 50 ms.
    let oldest = hand_off_ages_ns(&uplink, &bus).iter().map(|&(_, age)| age).max().unwrap();
    assert!(oldest <= MAX_AGE_NS, "a setpoint {} ms old was sent", oldest / MS);
    let last_handed = setpoints(&uplink).last().unwrap().0.handed_ns;
    assert!(
        last_handed <= killed_ns + MAX_AGE_NS,
        "setpoints went on {} ms after the kill",
        (last_handed - killed_ns) / MS
    );

    // The vehicle, from the truth stream: down softly, motors off, within 5 s, never up.
    let after: Vec<&SimTruth> =
        states.iter().filter(|s| s.header.timestamp_ns > killed_ns && s.header.timestamp_ns <= end_ns).collect();
    let down = |s: &&SimTruth| s.on_floor == 1 && s.motor_pwm == [0; 4];
    let landed_at = after.iter().rposition(|s| !down(s)).map_or(0, |i| i + 1);
    let landed = after.get(landed_at).expect("on the floor with the motors off by 6 s after the kill");
    // Every arrival on the floor (a bounce is one more) and the speed just before it.
    let touchdowns: Vec<(u64, f64)> = after
        .windows(2)
        .filter(|w| w[0].on_floor == 0 && w[1].on_floor == 1)
        .map(|w| (w[1].header.timestamp_ns, w[0].velocity_mps[2].abs()))
        .collect();
    let (first_touch_ns, _) = *touchdowns.first().expect("it touched down");
    let touchdown_speed = touchdowns.iter().map(|&(_, v)| v).fold(0.0, f64::max);
    let highest = after.iter().map(|s| s.position_m[2]).fold(f64::MIN, f64::max);
    let to_floor_s = (landed.header.timestamp_ns - killed_ns) as f64 / 1e9;
    let touchdown_s = (first_touch_ns - killed_ns) as f64 / 1e9;
    eprintln!(
        "onboard land: first touchdown {touchdown_s:.2} s after the kill, {} touchdown(s), the fastest at \
         {touchdown_speed:.3} m/s; on the floor with the motors off {to_floor_s:.2} s after the kill; highest \
         {highest:.3} m ({:+.1} cm from {kill_z:.3} m)",
        touchdowns.len(),
        (highest - kill_z) * 100.0
    );
    assert!(to_floor_s <= 5.0, "on the floor with the motors off {to_floor_s:.2} s after the kill");
    assert!(touchdown_speed < 0.5, "touched down at {touchdown_speed:.3} m/s");
    assert!(highest - kill_z <= 0.05, "rose {:.1} cm", (highest - kill_z) * 100.0);
}

#[test]
fn an_emergency_stop_event_reaches_the_link_within_10_ms() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::new("radioestop");
    let dir = scratch("radioestop");
    let flight = RadioFlight::start(&bus, &dir, Link::InProcess(&[]));
    wait_airborne(&flight);
    let event = bus.command("flightstack").args(["event", "emergency-stop"]).output().unwrap();
    assert!(event.status.success(), "{}", String::from_utf8_lossy(&event.stderr));
    let said = String::from_utf8(event.stdout).unwrap();
    let sent_ns: u64 = said.split_whitespace().rev().nth(1).and_then(|n| n.parse().ok()).expect(&said);
    std::thread::sleep(Duration::from_millis(200));
    let (uplink, _) = flight.stop();

    let stop = uplink.iter().find(|r| r.packet == Uplink::EmergencyStop).expect("an emergency stop on the link");
    let latency_ms = (stop.arrived_ns - sent_ns) as f64 / 1e6;
    eprintln!("emergency stop on the link {latency_ms:.2} ms after the event");
    assert!(latency_ms <= 10.0, "emergency stop after {latency_ms:.2} ms");
    let after: Vec<_> = uplink.iter().filter(|r| r.arrived_ns > stop.arrived_ns).map(|r| r.packet).collect();
    assert!(!after.iter().any(|p| matches!(p, Uplink::Setpoint(_))), "no setpoint after the emergency stop: {after:?}");

    // While it flew: setpoints at their rate, external poses at the mocap rate, the unlock first.
    let flown: Vec<_> = setpoints(&uplink).into_iter().filter(|(r, _)| r.arrived_ns < stop.arrived_ns).collect();
    assert_eq!(flown[0].1, LegacyPacket::from_rpyt(&radio::convert::Rpyt::UNLOCK), "the thrust unlock first");
    let setpoint_times: Vec<u64> = flown.iter().map(|(r, _)| r.handed_ns).skip(100).collect();
    let pose_times: Vec<u64> = uplink
        .iter()
        .filter(|r| matches!(r.packet, Uplink::ExternalPose(..)) && r.arrived_ns < stop.arrived_ns)
        .map(|r| r.handed_ns)
        .skip(100)
        .collect();
    let (setpoint_hz, pose_hz) = (rate_hz(&setpoint_times), rate_hz(&pose_times));
    eprintln!("setpoints {setpoint_hz:.2} Hz, external poses {pose_hz:.2} Hz");
    assert_link_setpoint_rate(setpoint_hz, 5.0, "setpoints handed to the link");
    assert!((pose_hz - 120.0).abs() <= 5.0, "external poses at {pose_hz:.2} Hz");
}

#[test]
fn the_radio_flies_over_the_cflib_udp_protocol_as_to_a_firmware_sitl() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::new("radioudp");
    let dir = scratch("radioudp");
    let flight = RadioFlight::start(&bus, &dir, Link::Udp);
    wait_airborne(&flight);
    std::thread::sleep(Duration::from_secs(2));
    let (uplink, bus) = flight.stop();

    assert!(uplink.iter().any(|r| r.packet == Uplink::ParamWrite(0, 1)), "absolute-yaw mode selected over UDP");
    let ages = hand_off_ages_ns(&uplink, &bus);
    let oldest = ages.iter().map(|&(_, age)| age).max().unwrap();
    assert!(oldest <= MAX_AGE_NS, "a setpoint {} ms old was sent", oldest / MS);
    let times: Vec<u64> = ages.iter().map(|&(at, _)| at).skip(100).collect();
    let rate = rate_hz(&times);
    eprintln!("over UDP: {} setpoints at {rate:.2} Hz, the oldest {:.1} ms old", ages.len(), oldest as f64 / 1e6);
    assert_link_setpoint_rate(rate, 5.0, "setpoints over UDP");
    let tail: Vec<_> = uplink.iter().rev().take(2).map(|r| r.packet).collect();
    assert_eq!(tail, [Uplink::NotifySetpointStop(0), Uplink::Stop], "stop packets on shutdown");
}
