//! `flightstack launch` flies the simulator with every process its own OS
//! process: the summary's rates, the MCAP recording, `tail` while it runs,
//! the tracking indices against lockstep, and nothing left on the bus; and
//! on a plant with a real lab's ordinary trouble, no false alarm.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{assert_setpoint_rate, mcap_topics, repo, scratch, summary_missed_per_s, Bus, Running};

/// Seconds the test flight lasts.
const FLIGHT_S: u64 = 12;

/// The flights share two cores: one at a time.
static ONE_FLIGHT_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn launch_flies_records_and_tails_every_stream() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::new("launch");
    let dir = scratch("launch");
    let profile = common::short_mission_profile(&dir);
    let (record, summary_file) = (dir.join("out.mcap"), dir.join("summary.json"));
    let mut launch = Running::spawn(bus.command("flightstack").args([
        "launch".as_ref(),
        profile.as_os_str(),
        "--duration".as_ref(),
        FLIGHT_S.to_string().as_ref(),
        "--record".as_ref(),
        record.as_os_str(),
        "--json".as_ref(),
        summary_file.as_os_str(),
    ]));
    let started = Instant::now();

    // While it flies: tail 20 setpoints as JSON.
    std::thread::sleep(Duration::from_secs(4));
    let tail = bus
        .command("flightstack")
        .args(["tail", "cf1/setpoint", "--count", "20", "--json"])
        .stdout(Stdio::piped())
        .output()
        .unwrap();
    assert!(tail.status.success(), "tail: {}", String::from_utf8_lossy(&tail.stderr));
    let lines: Vec<serde_json::Value> =
        String::from_utf8(tail.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 20);
    assert!(lines.iter().all(|l| l["stream"] == "cf1/setpoint" && l["thrust_pwm"].is_number()));
    // With no stream, tail lists the live ones.
    let list = bus.command("flightstack").arg("tail").output().unwrap();
    let listed = String::from_utf8(list.stdout).unwrap();
    for stream in ["cf1/pose", "cf1/setpoint", "cf1/position-command", "cf1/vehicle-telemetry"] {
        assert!(listed.lines().any(|l| l == stream), "{stream} not in {listed}");
    }

    let status = launch.wait_until(started + Duration::from_secs(FLIGHT_S + 60), "launch");
    assert!(status.success(), "launch failed: {status}");

    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(&summary_file).unwrap()).unwrap();
    let rate = |stream: &str| summary["streams"][format!("cf1/{stream}")]["rate_hz"].as_f64().unwrap();
    let missed_per_s = summary_missed_per_s(&summary, "cf1");
    assert_setpoint_rate(rate("setpoint"), missed_per_s, 2.0, "cf1/setpoint");
    // The deadlines at 200 Hz, and the poses acted on as they arrive: half a
    // millisecond at the median, where polling on the deadlines waits 2.5 ms
    // on average (the p99 is the machine's: `flightstack bench` reports it).
    let timing = &summary["vehicles"]["cf1"]["timing"];
    let period_ms = timing["deadline_period"]["median_ms"].as_f64().unwrap();
    assert!((period_ms - 5.0).abs() < 0.05, "deadline period {period_ms} ms: {timing:#}");
    let to_setpoint_ms = timing["pose_to_setpoint"]["median_ms"].as_f64().unwrap();
    assert!(to_setpoint_ms <= 0.5, "pose to setpoint median {to_setpoint_ms} ms: {timing:#}");
    println!("pose to setpoint: {}", timing["pose_to_setpoint"]);
    assert!((rate("position-command") - 50.0).abs() <= 1.0, "position-command {}", rate("position-command"));
    assert!((rate("pose") - 120.0).abs() <= 3.0, "pose {}", rate("pose"));
    assert!(summary["processes"].as_array().unwrap().iter().all(|p| p["ok"] == true), "{summary:#}");
    assert_eq!(summary["processes"].as_array().unwrap().len(), 5);
    // mocap ran the NatNet handshake with the simulated Motive, and the summary says what it negotiated.
    let mocap = summary["processes"].as_array().unwrap().iter().find(|p| p["name"] == "cf1/mocap").unwrap();
    let negotiated = mocap["notes"][0].as_str().unwrap_or_default();
    assert!(negotiated.starts_with("NatNet 4.1") && negotiated.contains("camera clock 10000000 Hz"), "{mocap:#}");

    // The take-off's rise time against lockstep's for the same span.
    let vehicle = &summary["vehicles"]["cf1"];
    let rise = |flight: &str| vehicle[flight]["takeoff"]["rise_s"]["mean"].as_f64().expect("a rise time");
    let (flown, lockstep) = (rise("tracking"), rise("lockstep"));
    assert!((flown - lockstep).abs() <= 0.2 * lockstep, "rise time {flown} s against lockstep {lockstep} s");

    // The recording: every stream, each in its publisher's order and
    // numbering (how many samples a loaded recorder keeps is the machine's).
    let topics = mcap_topics(&record, false);
    for (topic, hz, tolerance) in [("/cf1/position-command", 50.0, 1.0), ("/cf1/pose", 120.0, 3.0)] {
        let recorded = topics[topic];
        assert!((recorded.publisher_hz - hz).abs() <= tolerance && recorded.out_of_order == 0, "{topic}: {recorded:?}");
    }
    let setpoints = topics["/cf1/setpoint"];
    println!("recorded setpoints: {setpoints:?}");
    assert_eq!(setpoints.out_of_order, 0, "/cf1/setpoint recorded: {setpoints:?}");
    let missed_per_s = topics["/cf1/controller-telemetry"].missed_per_s;
    assert_setpoint_rate(setpoints.publisher_hz, missed_per_s, 2.0, "/cf1/setpoint recorded");
    assert_eq!(topics["/cf1/pose/foxglove"].count, topics["/cf1/pose"].count);
    assert!(topics.contains_key("/cf1/controller-telemetry") && topics.contains_key("/cf1/vehicle-telemetry"));

    drop(launch);
    let left: Vec<_> = bus.leftovers().into_iter().filter(|f| !f.to_string_lossy().ends_with("global_mgmt")).collect();
    assert!(left.is_empty(), "left on the bus: {left:?}");
}

#[test]
fn the_lab_profile_without_a_crazyradio_fails_within_5_s_naming_the_udev_rule() {
    let bus = Bus::new("labnodongle");
    let dir = scratch("labnodongle");
    let deploy = repo().join("deploy").canonicalize().unwrap();
    // deploy/lab.toml as shipped, with its relative paths made absolute and
    // dongle 7 for dongle 0, so a lab PC with a Crazyradio behaves the same.
    let lab = std::fs::read_to_string(deploy.join("lab.toml")).unwrap();
    let profile = dir.join("lab.toml");
    let text = lab
        .replace("radio://0/", "radio://7/")
        .replace("= \"controllers/", &format!("= \"{}/controllers/", deploy.display()))
        .replace("= \"missions/", &format!("= \"{}/missions/", deploy.display()))
        .replace("= \"plants/", &format!("= \"{}/plants/", deploy.display()))
        .replace("= \"vehicles/", &format!("= \"{}/vehicles/", deploy.display()));
    assert_ne!(text, lab);
    std::fs::write(&profile, text).unwrap();
    let mut launch = bus.command("flightstack");
    launch.arg("launch").arg(&profile).env("RUST_BACKTRACE", "0");
    let started = Instant::now();
    let out = launch.output().unwrap();
    let elapsed = started.elapsed();
    let said = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{said}");
    assert!(elapsed < Duration::from_secs(5), "took {elapsed:?}");
    assert!(said.contains("no Crazyradio found") && said.contains("99-crazyflie.rules"), "{said}");
    assert!(!said.contains("panicked"), "{said}");
}

/// Issue 10's "no false alarm", in real time: one take-off and landing of
/// the short mission on `deploy/plants/realistic-trouble.toml`
/// (Cheeseman-Bennett ground effect, battery sag, 30 ms motor lag, 4 ms
/// motion-capture jitter, 1 % occluded frames), every process its own, raises
/// no failsafe action, and MRAC-RBF's take-off neither overshoots by 10 % nor
/// ends more than 0.21 cm off (issue 16's bounds).
#[test]
fn realistic_trouble_in_real_time_raises_no_false_alarm() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::new("trouble");
    let dir = scratch("trouble");
    let profile = common::short_mission_profile_on(&dir, "realistic-trouble");
    let summary_file = dir.join("summary.json");
    // The mission: 2 s idle, a 15 s take-off to 3 cm, a 15 s landing, then
    // the next take-off, which the flight ends before (the summary scores a
    // section the flight ended in as far as it was flown).
    let out = bus
        .command("flightstack")
        .arg("launch")
        .arg(&profile)
        .args(["--duration", "31", "--json"])
        .arg(&summary_file)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{said}");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(&summary_file).unwrap()).unwrap();
    let vehicle = &summary["vehicles"]["cf1"];
    assert_eq!(vehicle["failsafe"].as_array().map(Vec::len), Some(0), "{:#}", vehicle["failsafe"]);
    let takeoff = &vehicle["tracking"]["takeoff"];
    let (overshoot, sse) =
        (takeoff["overshoot_pct"]["mean"].as_f64().unwrap(), takeoff["sse_cm"]["mean"].as_f64().unwrap());
    println!(
        "realistic trouble in real time: take-off overshoot {overshoot:.1} %, SSE {sse:.3} cm, no failsafe action"
    );
    assert!(overshoot < 10.0 && sse < 0.21, "take-off overshoot {overshoot} %, SSE {sse} cm");
}
