//! Two machines on one: bus A flies the vehicle (sim-plant, mocap and
//! controller as launch's plan starts them), bus B is the ground station
//! (the waypointer flying the mission, the recorder); two `bridge`s carry
//! cf1's poses and telemetry from A to B and the position commands from B
//! to A over Zenoh on loopback. The mission flown from B lifts the vehicle
//! on A, B's recording holds A's poses at mocap's rate, and a Zenoh client
//! of its own (Python's eclipse-zenoh) decodes the poses from bridge A.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{mcap_rates, scratch, Bus, Running, POSE_HZ};
use ipc_types::{node_with_prefix, open_subscriber, FlightPhase, PositionCommand};

/// Seconds the vehicle flies.
const FLIGHT_S: u64 = 12;
/// The eclipse-zenoh release speaking the protocol of the workspace's zenoh crate.
const PYTHON_ZENOH: &str = "eclipse-zenoh==1.10.2";
/// The streams bus A exports and bus B imports.
const TO_GROUND: [&str; 6] =
    ["cf1/pose", "cf1/setpoint", "cf1/vehicle-telemetry", "cf1/controller-telemetry", "cf1/failsafe", "cf1/heartbeat"];

#[test]
fn a_mission_flown_from_another_bus_over_zenoh_is_recorded_there() {
    build_bridge();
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

    let started = Instant::now();
    let mut python: Option<Running> = None;
    let (mut commands, mut phases) = (0, Vec::new());
    while started.elapsed() < Duration::from_secs(FLIGHT_S) {
        std::thread::sleep(Duration::from_millis(20));
        commands += commands_on_a
            .drain(|command| {
                let phase = command.phase().unwrap();
                if !phases.contains(&phase) {
                    phases.push(phase);
                }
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
    drop((commands_on_a, a_node));
    for bus in [&bus_a, &bus_b] {
        let left: Vec<_> =
            bus.leftovers().into_iter().filter(|f| !f.to_string_lossy().ends_with("global_mgmt")).collect();
        assert!(left.is_empty(), "left on the bus: {left:?}");
    }

    // The commands from B reached A's bus, fresh, and took the vehicle off.
    let flown_s = FLIGHT_S as f64 - 4.0;
    assert!(commands as f64 > 50.0 * flown_s, "{commands} position commands on bus A");
    assert!(phases.contains(&FlightPhase::TakingOff), "phases on bus A: {phases:?}");
    let rates = mcap_rates(&record, false);
    let (poses, pose_hz) = rates["/cf1/pose"];
    assert!((pose_hz - POSE_HZ).abs() <= 3.0, "A's poses recorded on B at {pose_hz:.1} Hz");
    assert!(poses as f64 > POSE_HZ * flown_s, "{poses} of A's poses recorded on B");
    common::assert_setpoint_rate(rates["/cf1/setpoint"].1, 2.0, "A's setpoints recorded on B");
    for topic in ["/cf1/controller-telemetry", "/cf1/vehicle-telemetry", "/cf1/failsafe", "/cf1/position-command"] {
        assert!(rates.get(topic).is_some_and(|&(n, _)| n > 10), "{topic} on B: {rates:?}");
    }
    let heights = pose_heights(&record);
    let (first, highest) = (heights[0], heights.iter().copied().fold(f64::MIN, f64::max));
    println!("{commands} commands on A; {poses} of A's poses on B at {pose_hz:.1} Hz, from {first:.3} m up to {highest:.3} m");
    assert!(highest - first > 0.02, "the vehicle on A rose from {first:.3} m to only {highest:.3} m");
}

/// The bridge's binary beside the others: it is not in launch's process
/// table, so `common::binaries` does not build it.
fn build_bridge() {
    common::binaries();
    let status = Command::new(env!("CARGO")).args(["build", "--release", "-p", "bridge"]).status().unwrap();
    assert!(status.success(), "cargo build -p bridge failed");
}

/// Where Python finds eclipse-zenoh (`PYTHONPATH`): nowhere extra when
/// python3 already imports it, else `target/python-zenoh`, which this
/// installs from PyPI the first time (so the README's test command needs no
/// set-up of its own); fails naming the install that failed.
fn python_zenoh_path() -> String {
    let imports = |path: &str| {
        Command::new("python3")
            .env("PYTHONPATH", path)
            .args(["-c", "import zenoh"])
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
    let bytes = std::fs::read(file).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/cf1/pose")
        .map(|m| serde_json::from_slice::<serde_json::Value>(&m.data).unwrap()["position_m"][2].as_f64().unwrap())
        .collect()
}
