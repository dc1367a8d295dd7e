//! The mocap process publishes poses only from the configured server's
//! datagrams, survives garbage, and converts Motive's Y-up to ENU.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use common::{Bus, Running};
use ipc_types::{node_with_prefix, open_subscriber, Pose};
use nalgebra::{UnitQuaternion, Vector3};
use sim_plant::natnet_encode::{encode_frame, FrameTiming, MotiveBody};

#[test]
fn only_the_server_is_heard_and_garbage_does_no_harm() {
    let bus = Bus::new("mocapsrc");
    let port = common::free_udp_port();
    let mut mocap = Running::spawn(bus.command("mocap").args([
        "--listen",
        &format!("127.0.0.1:{port}"),
        "--server",
        "127.0.0.2",
        "--rigid-body-id",
        "7",
    ]));
    let node = node_with_prefix("mocap-test", Some(&bus.prefix)).unwrap();
    let poses = open_subscriber::<Pose>(&node, "cf1").unwrap();
    let timing = FrameTiming { timestamp_s: 1.0, mid_exposure_ticks: 0, transmit_ticks: 3_000_000 };
    let position = Vector3::new(0.5, -0.25, 1.0);
    let frame = encode_frame(1, &timing, &[MotiveBody::from_enu(7, &position, &UnitQuaternion::identity(), true)]);
    let target = format!("127.0.0.1:{port}");
    let stranger = UdpSocket::bind("127.0.0.1:0").unwrap();
    let server = UdpSocket::bind("127.0.0.2:0").unwrap();

    let deadline = Instant::now() + Duration::from_secs(5);
    let mut received = None;
    while received.is_none() && Instant::now() < deadline {
        stranger.send_to(&frame, &target).unwrap();
        server.send_to(b"\x07\x00\xff\xffgarbage", &target).unwrap();
        server.send_to(&[], &target).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        assert!(poses.latest().unwrap().is_none(), "a pose from a stranger's or a garbage datagram");
        assert!(mocap.0.try_wait().unwrap().is_none(), "mocap died on garbage");
        server.send_to(&frame, &target).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        received = poses.latest().unwrap();
    }
    let pose = received.expect("a pose from the server");
    assert!(pose.is_tracking_valid());
    assert_eq!(pose.rigid_body_id, 7);
    for (got, want) in pose.position_m.iter().zip(position.iter()) {
        assert!((got - want).abs() < 1e-6, "{:?}", pose.position_m);
    }
    assert!((pose.latency_s - 0.003).abs() < 1e-6, "{}", pose.latency_s);
    mocap.signal(libc::SIGTERM);
    let status = mocap.0.wait().unwrap();
    assert!(status.success(), "mocap exit: {status}");
}
