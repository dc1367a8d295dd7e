//! One `radio` process serves several Crazyflies (`--fleet`), each its own
//! crazyflie-lib session, as it serves every Crazyflie of one Crazyradio:
//! here two `sim-crazyflie` processes over cflib's UDP protocol, whose log
//! blocks come back as each vehicle's own telemetry.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::time::Duration;

use common::{mcap_topics, scratch, Bus, Running};

#[test]
fn one_radio_process_carries_two_crazyflies() {
    let bus = Bus::new("radio-fleet");
    let dir = scratch("radio-fleet");
    let recording = dir.join("two.mcap");
    let mut processes = vec![Running::spawn(bus.command("recorder").arg("--out").arg(&recording).args([
        "--vehicle",
        "cf1",
        "--vehicle",
        "cf2",
    ]))];
    let ports = [common::free_udp_port(), common::free_udp_port()];
    for port in ports {
        processes.push(Running::spawn(bus.command("sim-crazyflie").args(["--listen", &format!("127.0.0.1:{port}")])));
        common::wait_for_udp_listener(&format!("127.0.0.1:{port}"));
    }
    let fleet = format!(
        r#"[{{"vehicle": "cf1", "uri": "udp://127.0.0.1:{}", "rigid_body_id": 1}},
            {{"vehicle": "cf2", "uri": "udp://127.0.0.1:{}", "rigid_body_id": 2}}]"#,
        ports[0], ports[1]
    );
    let mut radio = Running::spawn(bus.command("radio").args(["--fleet", &fleet]));
    std::thread::sleep(Duration::from_secs(6));
    assert!(radio.0.try_wait().unwrap().is_none(), "the radio ended early");
    radio.signal(libc::SIGINT);
    let status = radio.wait_until(std::time::Instant::now() + Duration::from_secs(10), "radio");
    assert!(status.success(), "radio: {status}");
    for process in processes.iter_mut().rev() {
        process.signal(libc::SIGINT);
        process.wait_until(std::time::Instant::now() + Duration::from_secs(10), "a process");
    }
    let topics = mcap_topics(&recording, false);
    for v in ["cf1", "cf2"] {
        let telemetry = topics.get(&format!("/{v}/vehicle-telemetry")).copied().unwrap_or_default();
        println!("{v}/vehicle-telemetry: {telemetry:?}");
        // Each session's log blocks, in order, over the whole flight.
        assert!(telemetry.span_s > 3.0 && telemetry.out_of_order == 0, "{v}: {telemetry:?} ({topics:?})");
        assert!(topics.contains_key(&format!("/{v}/heartbeat")), "{v}: no radio heartbeat");
    }
}
