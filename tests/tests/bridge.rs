//! Two machines on one: bus A flies the vehicle (sim-plant, mocap and
//! controller as launch's plan starts them), bus B is the ground station
//! (the waypointer flying the mission, the recorder); two `bridge`s carry
//! cf1's poses and telemetry from A to B and the position commands from B
//! to A over Zenoh on loopback. The mission flown from B lifts the vehicle
//! on A, B's recording holds A's poses in their order throughout the flight,
//! and a Zenoh client of its own (Python's eclipse-zenoh) decodes the poses
//! from bridge A.
//!
//! What it asserts is what the bridge promises under any load: a state
//! stream's newest sample crosses, in its sender's order (sequence numbers
//! only grow), and keeps its sender's sequence number, so B still sees the
//! sender's rate. How many samples a loaded bridge or recorder keeps is the
//! machine's, not the design's: the bridge's benchmark measures the hop.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{mcap_topics, scratch, Bus, Running};
use ipc_types::{node_with_prefix, open_subscriber, FlightPhase, Pose, PositionCommand};

/// Seconds the vehicle flies.
const FLIGHT_S: u64 = 12;
/// The eclipse-zenoh release speaking the protocol of the workspace's zenoh crate.
const PYTHON_ZENOH: &str = "eclipse-zenoh==1.10.2";
/// The streams bus A exports and bus B imports.
const TO_GROUND: [&str; 6] =
    ["cf1/pose", "cf1/setpoint", "cf1/vehicle-telemetry", "cf1/controller-telemetry", "cf1/failsafe", "cf1/heartbeat"];

#[test]
fn a_mission_flown_from_another_bus_over_zenoh_is_recorded_there() {
    let python_path = python_zenoh_path();
    let (bus_a, bus_b) = (Bus::new("bridge_a"), Bus::new("bridge_b"));
    let dir = scratch("bridge");
    let record = dir.join("ground.mcap");
    let profile = launch::profile::Profile::load(&common::short_mission_profile(&dir)).unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", free_tcp_port());
    let route_args = |flag: &str, routes: &[&str]| -> Vec<String> {
        routes.iter().flat_map(|r| [flag.to_owned(), r.to_string()]).collect()
    };

    let mut bridge_a = Running::spawn(
        bus_a
            .command("bridge")
            .args(["--listen", &endpoint, "--no-multicast-scouting", "--import", "cf1/position-command"])
            .args(route_args("--export", &TO_GROUND)),
    );
    let mut bridge_b = Running::spawn(
        bus_b
            .command("bridge")
            .args(["--connect", &endpoint, "--no-multicast-scouting", "--export", "cf1/position-command"])
            .args(route_args("--import", &TO_GROUND)),
    );
    let mut recorder = Running::spawn(bus_b.command("recorder").arg("--out").arg(&record));
    // Launch's processes for the profile: the mission's on the ground station, the rest on the vehicle's bus.
    let mut flight = Vec::new();
    for (binary, instance) in launch::process_table::plan(&profile, None) {
        let bus = if binary == "waypointer" { &bus_b } else { &bus_a };
        flight.push(Running::spawn(bus.command(binary).args(&instance.args)));
    }
    let a_node = node_with_prefix("bridge-test", Some(&bus_a.prefix)).unwrap();
    let commands_on_a = open_subscriber::<PositionCommand>(&a_node, "cf1").unwrap();
    let poses_seen_on_a = open_subscriber::<Pose>(&a_node, "cf1").unwrap();
    let mut poses_on_a = std::collections::HashMap::new();

    let started = Instant::now();
    let mut python: Option<Running> = None;
    let (mut commands, mut phases) = (0, Vec::new());
    let (mut last_sequence, mut commands_out_of_order) = (None, 0);
    while started.elapsed() < Duration::from_secs(FLIGHT_S) {
        std::thread::sleep(Duration::from_millis(20));
        commands += commands_on_a
            .drain(|command| {
                if last_sequence.is_some_and(|last| command.header.sequence <= last) {
                    commands_out_of_order += 1;
                }
                last_sequence = Some(command.header.sequence);
                let phase = command.phase().unwrap();
                if !phases.contains(&phase) {
                    phases.push(phase);
                }
            })
            .unwrap();
        poses_seen_on_a
            .drain(|pose| {
                poses_on_a.insert(pose.header.sequence, pose.position_m);
            })
            .unwrap();
        if python.is_none() && started.elapsed() > Duration::from_secs(4) {
            python = Some(Running::spawn(
                Command::new("python3")
                    .env("PYTHONPATH", &python_path)
                    .arg(common::repo().join("tests/zenoh/subscribe_poses.py"))
                    .args(["--connect", &endpoint, "--count", "240"])
                    .stdout(Stdio::piped()),
            ));
        }
    }
    let mut python = python.expect("the Python subscriber started");
    let printed = python.stdout_within(Duration::from_secs(25)).expect("the Python subscriber finished");
    let status = python.wait_until(Instant::now() + Duration::from_secs(5), "subscribe_poses.py");
    assert!(status.success(), "subscribe_poses.py: {status}, printed {printed:?}");
    println!("Python: {printed}");
    assert!(printed.starts_with("240 poses from flightstack/cf1/pose"), "{printed}");

    for process in flight.iter().chain([&recorder]) {
        process.signal(libc::SIGTERM);
    }
    let deadline = Instant::now() + Duration::from_secs(10);
    for process in flight.iter_mut().chain([&mut recorder]) {
        assert!(process.wait_until(deadline, "a process of the flight").success());
    }
    for (bridge, name) in [(&mut bridge_a, "bridge A"), (&mut bridge_b, "bridge B")] {
        bridge.signal(libc::SIGINT);
        let status = bridge.wait_until(deadline, name);
        assert!(status.success(), "{name} ended with {status}");
    }
    drop((commands_on_a, poses_seen_on_a, a_node));
    for bus in [&bus_a, &bus_b] {
        let left: Vec<_> =
            bus.leftovers().into_iter().filter(|f| !f.to_string_lossy().ends_with("global_mgmt")).collect();
        assert!(left.is_empty(), "left on the bus: {left:?}");
    }

    // The commands from B reached A's bus, in order, and took the vehicle off.
    assert!(
        commands > 0 && commands_out_of_order == 0,
        "{commands} commands on A, {commands_out_of_order} out of order"
    );
    assert!(phases.contains(&FlightPhase::TakingOff), "phases on bus A: {phases:?}");
    let topics = mcap_topics(&record, false);
    let poses = topics["/cf1/pose"];
    println!("A's poses on B: {poses:?}");
    // Every pose B kept came in mocap's order, under A's sequence number
    // with A's position; and B saw the vehicle throughout the flight, never
    // a second without a pose.
    assert_eq!(poses.out_of_order, 0, "A's poses out of order on B: {poses:?}");
    assert!(poses.largest_gap_s < 1.0, "A's poses on B: {poses:?}");
    let on_b = pose_positions(&record);
    let both: Vec<u64> = on_b.keys().filter(|s| poses_on_a.contains_key(s)).copied().collect();
    // Equal to a nanometre: serde_json reads a float back within an ulp, not always exactly.
    let same = |a: &[f64; 3], b: &[f64; 3]| a.iter().zip(b).all(|(a, b)| (a - b).abs() <= 1e-9);
    let differ: Vec<u64> = both.iter().filter(|s| !same(&on_b[s], &poses_on_a[s])).copied().collect();
    println!(
        "{} poses seen on both buses under one sequence number; publisher rate on B {:.1} Hz",
        both.len(),
        poses.publisher_hz
    );
    assert!(both.len() > 100 && differ.is_empty(), "{} poses on both buses, these differ: {differ:?}", both.len());
    for topic in ["/cf1/setpoint", "/cf1/controller-telemetry", "/cf1/vehicle-telemetry", "/cf1/failsafe"] {
        let recorded = topics.get(topic).copied().unwrap_or_default();
        assert!(recorded.count > 10 && recorded.out_of_order == 0, "{topic} on B: {recorded:?}");
    }
    assert!(topics.get("/cf1/position-command").is_some_and(|t| t.count > 10), "position commands on B: {topics:?}");
    let heights = pose_heights(&record);
    let (first, highest) = (heights[0], heights.iter().copied().fold(f64::MIN, f64::max));
    println!("{commands} commands on A; {} of A's poses on B, from {first:.3} m up to {highest:.3} m", poses.count);
    assert!(highest - first > 0.02, "the vehicle on A rose from {first:.3} m to only {highest:.3} m");
}

/// Where Python finds eclipse-zenoh (`PYTHONPATH`): nowhere extra when
/// python3 already imports it, else `target/python-zenoh`, which this
/// installs from PyPI the first time (so the README's test command needs no
/// set-up of its own); fails naming the install that failed.
fn python_zenoh_path() -> String {
    // From a directory of no project's: in this package's own directory
    // `import zenoh` finds tests/zenoh/ (a namespace package) and succeeds
    // without eclipse-zenoh. And the real module has a `Config`.
    let imports = |path: &str| {
        Command::new("python3")
            .env("PYTHONPATH", path)
            .current_dir(std::env::temp_dir())
            .args(["-c", "import zenoh; zenoh.Config"])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if imports("") {
        return String::new();
    }
    let dir = common::repo().join("target/python-zenoh");
    let path = dir.display().to_string();
    if !imports(&path) {
        let install = Command::new("python3")
            .args(["-m", "pip", "install", "-q", "--target"])
            .arg(&dir)
            .arg(PYTHON_ZENOH)
            .output()
            .unwrap();
        assert!(
            install.status.success() && imports(&path),
            "python3 -m pip install --target {path} {PYTHON_ZENOH} failed: {}",
            String::from_utf8_lossy(&install.stderr).trim()
        );
    }
    path
}

/// A TCP port on loopback that was free a moment ago.
fn free_tcp_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// The height (m, world ENU z) of every pose in the recording, in order.
fn pose_heights(file: &Path) -> Vec<f64> {
    recorded_poses(file).map(|(_, position)| position[2]).collect()
}

/// The position (m, world ENU) of every pose in the recording, by sequence number.
fn pose_positions(file: &Path) -> std::collections::HashMap<u64, [f64; 3]> {
    recorded_poses(file).collect()
}

/// Each pose in the recording, in order: its sequence number and position (m, world ENU).
fn recorded_poses(file: &Path) -> impl Iterator<Item = (u64, [f64; 3])> {
    let bytes = std::fs::read(file).unwrap();
    let poses: Vec<(u64, [f64; 3])> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/cf1/pose")
        .map(|m| {
            let pose = serde_json::from_slice::<serde_json::Value>(&m.data).unwrap();
            let position = std::array::from_fn(|i| pose["position_m"][i].as_f64().unwrap());
            (pose["header"]["sequence"].as_u64().unwrap(), position)
        })
        .collect();
    poses.into_iter()
}
