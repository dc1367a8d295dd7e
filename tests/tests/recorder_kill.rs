//! A recorder killed without warning (SIGKILL) leaves an MCAP file whose
//! flushed chunks read back, and `flightstack replay` puts them back on the bus.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::process::Stdio;
use std::time::Duration;

use common::{mcap_topics, scratch, Bus, Running};

#[test]
fn a_killed_recorder_leaves_a_readable_file_that_replays() {
    let bus = Bus::new("reckill");
    let dir = scratch("reckill");
    let out = dir.join("killed.mcap");
    let port = common::free_udp_port().to_string();
    // The plant alone publishes vehicle telemetry at 100 Hz.
    let plant = Running::spawn(bus.command("sim-plant").args(["--natnet-target", &format!("127.0.0.1:{port}")]));
    let recorder = Running::spawn(bus.command("recorder").arg("--out").arg(&out));
    std::thread::sleep(Duration::from_millis(3500));
    recorder.signal(libc::SIGKILL);
    drop(recorder);
    // What was written before the kill reads back: the plant's telemetry in
    // its order and numbering (100 Hz, every sample numbered), over at least
    // 1.5 of the 3.5 s (the chunk being written when it died is lost).
    let telemetry = mcap_topics(&out, true)["/cf1/vehicle-telemetry"];
    println!("recorded up to the kill: {telemetry:?}");
    assert!(telemetry.span_s >= 1.5 && telemetry.out_of_order == 0, "{telemetry:?}");
    assert!((telemetry.publisher_hz - 100.0).abs() < 2.0, "{telemetry:?}");

    // While the plant runs, a replay onto its bus is refused, naming it; by
    // default a replay goes to a bus of its own, which the plant's never sees.
    let onto_live = bus.command("flightstack").arg("replay").arg(&out).arg("--onto-bus").output().unwrap();
    let said = String::from_utf8_lossy(&onto_live.stderr);
    assert!(!onto_live.status.success() && said.contains("sim-plant"), "replay beside a flight process: {said}");
    let own = bus.command("flightstack").arg("replay").arg(&out).args(["--speed", "8"]).output().unwrap();
    let said = String::from_utf8_lossy(&own.stderr);
    assert!(own.status.success() && said.contains("FLIGHTSTACK_IOX_PREFIX=replay_"), "replay on its own bus: {said}");

    // With the plant gone, the only vehicle telemetry is the replay's.
    drop(plant);
    let mut tail = Running::spawn(
        bus.command("flightstack")
            .args(["tail", "cf1/vehicle-telemetry", "--count", "10", "--json"])
            .stdout(Stdio::piped()),
    );
    std::thread::sleep(Duration::from_millis(300));
    let replay =
        bus.command("flightstack").arg("replay").arg(&out).args(["--speed", "4", "--onto-bus"]).output().unwrap();
    assert!(replay.status.success(), "replay: {}", String::from_utf8_lossy(&replay.stderr));
    let lines = tail.stdout_within(Duration::from_secs(10)).expect("tail printed its 10 samples and ended");
    assert_eq!(lines.lines().count(), 10, "{lines}");
    for line in lines.lines() {
        let sample: serde_json::Value = serde_json::from_str(line).unwrap();
        assert!(sample["battery_v"].as_f64().is_some_and(|v| v > 3.0), "{sample}");
    }
}
