//! A recorder killed without warning (SIGKILL) leaves an MCAP file whose
//! flushed chunks read back.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::time::Duration;

use common::{mcap_rates, scratch, Bus, Running};

#[test]
fn a_killed_recorder_leaves_a_readable_file() {
    let bus = Bus::new("reckill");
    let dir = scratch("reckill");
    let out = dir.join("killed.mcap");
    let port = common::free_udp_port().to_string();
    // The plant alone publishes vehicle telemetry at 100 Hz.
    let _plant = Running::spawn(bus.command("sim-plant").args(["--natnet-target", &format!("127.0.0.1:{port}")]));
    let recorder = Running::spawn(bus.command("recorder").arg("--out").arg(&out));
    std::thread::sleep(Duration::from_millis(3500));
    recorder.signal(libc::SIGKILL);
    drop(recorder);
    let rates = mcap_rates(&out, true);
    let (count, rate) = rates["/cf1/vehicle-telemetry"];
    assert!(count >= 150, "only {count} samples survived");
    assert!((rate - 100.0).abs() < 2.0, "{rate} Hz");
}
