//! Two machines on one: bus A flies the vehicle (sim-plant, mocap and
//! controller as launch's plan starts them), bus B is the ground station
//! (the waypointer flying the mission, the recorder); two `bridge`s carry
//! cf1's poses and telemetry from A to B and the position commands from B
//! to A over Zenoh on loopback. The mission flown from B lifts the vehicle
//! on A, B's recording holds A's poses in their order throughout the flight,
//! and a Zenoh client of its own (Python's eclipse-zenoh) decodes the poses
//! from bridge A.
//!
//! And who may use a bridge: a Zenoh peer of its own (eclipse-zenoh)
//! without credentials neither sees a vehicle's streams nor commands it
//! through a bridge that asks for user-password authentication, and with
//! them does, old and out-of-order commands dropped; a bridge refuses to
//! import commands without authentication, and a link's stream onto a bus
//! where a link flies.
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
use ipc_types::{node_with_prefix, open_publisher, open_subscriber, FlightPhase, Pose, PositionCommand, SampleHeader};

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
            .args(["--listen", &endpoint, "--import", "cf1/position-command"])
            .args(["--allow-command-import", "--insecure-loopback-commands"])
            .args(route_args("--export", &TO_GROUND)),
    );
    let mut bridge_b = Running::spawn(
        bus_b
            .command("bridge")
            .args(["--connect", &endpoint, "--export", "cf1/position-command"])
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

#[test]
fn a_peer_without_credentials_neither_sees_nor_commands_a_vehicle_and_one_with_them_does() {
    let python_path = python_zenoh_path();
    let (bus, dir) = (Bus::new("bridge_auth"), scratch("bridge-auth"));
    let users = dir.join("users.txt");
    std::fs::write(&users, "ground:ground-secret\n").unwrap();
    let config = dir.join("lab-pc.json5");
    let usrpwd =
        format!(r#"user: "lab-pc", password: "lab-secret", dictionary_file: {:?}"#, users.display().to_string());
    std::fs::write(&config, format!("{{ transport: {{ auth: {{ usrpwd: {{ {usrpwd} }} }} }} }}")).unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", free_tcp_port());
    let mut bridge = Running::spawn(
        bus.command("bridge")
            .arg("--zenoh-config")
            .arg(&config)
            .args(["--listen", &endpoint, "--export", "cf1/pose"])
            .args(["--import", "cf1/position-command", "--allow-command-import"]),
    );
    // The bridge listens before any peer tries: a refusal must be its authentication's, not a closed port.
    let address = endpoint.trim_start_matches("tcp/").to_owned();
    let deadline = Instant::now() + Duration::from_secs(20);
    while std::net::TcpStream::connect(&address).is_err() {
        assert!(Instant::now() < deadline, "the bridge never listened on {address}");
        std::thread::sleep(Duration::from_millis(50));
    }
    let node = node_with_prefix("bridge-auth-test", Some(&bus.prefix)).unwrap();
    let poses = open_publisher::<Pose>(&node, "cf1").unwrap();
    let commands = open_subscriber::<PositionCommand>(&node, "cf1").unwrap();
    let peer = |credentials: &[&str]| -> (serde_json::Value, Vec<PositionCommand>) {
        let mut python = Running::spawn(
            Command::new("python3")
                .env("PYTHONPATH", &python_path)
                .arg(common::repo().join("tests/zenoh/command_peer.py"))
                .args(["--connect", &endpoint])
                .args(credentials)
                .stdout(Stdio::piped()),
        );
        let (mut received, mut sequence, started) = (Vec::new(), 0, Instant::now());
        while started.elapsed() < Duration::from_secs(8) && python.0.try_wait().unwrap().is_none() {
            poses
                .publish(Pose::new(SampleHeader::now(sequence), [0.0, 0.0, 0.5], [1.0, 0.0, 0.0, 0.0], 1, true, 0.005))
                .unwrap();
            sequence += 1;
            commands.drain(|c| received.push(c)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        let printed = python.stdout_within(Duration::from_secs(5)).expect("command_peer.py finished");
        commands.drain(|c| received.push(c)).unwrap();
        (serde_json::from_str(printed.trim()).unwrap_or_else(|e| panic!("{e}: {printed:?}")), received)
    };

    let (stranger, injected) = peer(&[]);
    println!("without credentials: {stranger}, {} commands on the bus", injected.len());
    assert_eq!(stranger["session"], false, "a peer without credentials opened a session: {stranger}");
    assert_eq!(stranger["poses"], 0, "a peer without credentials saw poses: {stranger}");
    assert!(injected.is_empty(), "a peer without credentials put {} commands on the bus", injected.len());

    let (operator, imported) = peer(&["--user", "ground", "--password", "ground-secret"]);
    let sequences: Vec<u64> = imported.iter().map(|c| c.header.sequence).collect();
    println!("with credentials: {operator}, commands on the bus numbered {sequences:?}");
    assert!(operator["poses"].as_u64().is_some_and(|n| n > 10), "the operator saw no poses: {operator}");
    let fresh = operator["fresh_sent"].as_u64().unwrap();
    assert!(sequences.len() as u64 >= fresh / 2, "{} of {fresh} fresh commands crossed", sequences.len());
    assert!(sequences.windows(2).all(|w| w[0] < w[1]), "out of order on the bus: {sequences:?}");
    // Neither the 2 s old command (1000), the repeat of the last one, nor the unstamped one (2000).
    assert!(sequences.iter().all(|&s| s <= fresh), "an old or unstamped command crossed: {sequences:?}");
    assert_eq!(sequences.iter().filter(|&&s| s == fresh).count(), 1, "the repeat crossed: {sequences:?}");
    let now = ipc_types::monotonic_now_ns();
    assert!(imported.iter().all(|c| c.position_m == [0.0, 0.0, 1.0] && now - c.header.timestamp_ns < 20_000_000_000));
    bridge.signal(libc::SIGINT);
    assert!(bridge.wait_until(Instant::now() + Duration::from_secs(10), "the bridge").success());
}

#[test]
fn imports_that_could_fly_a_vehicle_unasked_are_refused_at_start() {
    let bus = Bus::new("bridge_refuse");
    let endpoint = format!("tcp/127.0.0.1:{}", free_tcp_port());
    let refused = |args: &[&str]| -> String {
        let out = bus.command("bridge").args(["--connect", &endpoint]).args(args).output().unwrap();
        assert!(!out.status.success(), "{args:?} started");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let unasked = refused(&["--import", "cf1/position-command"]);
    assert!(unasked.contains("add --allow-command-import"), "{unasked}");
    let no_auth = refused(&["--import", "cf1/events", "--allow-command-import"]);
    assert!(no_auth.contains("user-password authentication or mutual TLS"), "{no_auth}");
    let off_loopback = bus
        .command("bridge")
        .args(["--listen", "tcp/0.0.0.0:0", "--import", "cf1/events", "--allow-command-import"])
        .arg("--insecure-loopback-commands")
        .output()
        .unwrap();
    assert!(!off_loopback.status.success(), "--insecure-loopback-commands accepted on 0.0.0.0");
    let said = String::from_utf8_lossy(&off_loopback.stderr);
    assert!(said.contains("user-password authentication or mutual TLS"), "{said}");
    // A link flies on the bus: the real sim-plant, with its NatNet going nowhere.
    let natnet = format!("127.0.0.1:{}", common::free_udp_port());
    let plant = common::repo().join("deploy/plants/thesis-ground-effect.toml");
    let command_port = format!("127.0.0.1:{}", common::free_udp_port());
    let mut sim = Running::spawn(bus.command("sim-plant").arg("--plant").arg(&plant).args([
        "--natnet-target",
        &natnet,
        "--natnet-command",
        &command_port,
    ]));
    let node = node_with_prefix("bridge-refuse-test", Some(&bus.prefix)).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while !ipc_types::live_node_names(&node).unwrap().iter().any(|n| n == "sim-plant") {
        assert!(Instant::now() < deadline, "sim-plant never came up");
        std::thread::sleep(Duration::from_millis(50));
    }
    let onto_flight = refused(&["--import", "cf1/setpoint"]);
    println!("a setpoint import onto a flying bus: {}", onto_flight.trim());
    assert!(onto_flight.contains("a link process flies on this bus"), "{onto_flight}");
    sim.signal(libc::SIGINT);
    sim.wait_until(Instant::now() + Duration::from_secs(10), "sim-plant");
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
