//! The waypointer process starts its mission from the resting vehicle's averaged poses and
//! obeys land-now (sent with `flightstack event`) and emergency-stop events.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::time::{Duration, Instant};

use common::{repo, Bus, Running};
use ipc_types::{
    node_with_prefix, open_publisher, open_subscriber, FlightEvent, FlightEventKind, FlightPhase, Pose,
    PositionCommand, SampleHeader,
};

/// Waits up to 5 s for a command that `accept`s.
fn wait_for(
    commands: &ipc_types::StreamSubscriber<PositionCommand>,
    accept: impl Fn(&PositionCommand) -> bool,
) -> PositionCommand {
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline {
        if let Some(command) = commands.latest().unwrap().filter(|c| accept(c)) {
            return command;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("no such position command within 5 s");
}

#[test]
fn the_waypointer_lands_now_and_stops_on_events() {
    let bus = Bus::new("wpevents");
    let mission = repo().join("deploy/missions/box.toml");
    let _waypointer = Running::spawn(bus.command("waypointer").arg("--mission").arg(&mission));
    let node = node_with_prefix("waypointer-test", Some(&bus.prefix)).unwrap();
    let poses = open_publisher::<Pose>(&node, "cf1").unwrap();
    let events = open_publisher::<FlightEvent>(&node, "cf1").unwrap();
    let commands = open_subscriber::<PositionCommand>(&node, "cf1").unwrap();

    // No command before the resting vehicle's poses were averaged; then the
    // mission from their mean (here ±0.5 mm of noise on the height).
    std::thread::sleep(Duration::from_millis(300));
    assert!(commands.latest().unwrap().is_none());
    let start = [0.5, -0.5, 0.02];
    for i in 0..(waypointer::START_POSES as u32 + 20) {
        let noisy = [start[0], start[1], start[2] + if i % 2 == 0 { 0.0005 } else { -0.0005 }];
        poses.publish(Pose::new(SampleHeader::now(i.into()), noisy, [1.0, 0.0, 0.0, 0.0], 1, true, 0.0)).unwrap();
        std::thread::sleep(Duration::from_millis(8));
    }
    let first = wait_for(&commands, |_| true);
    assert!(first.phase().is_ok());

    std::thread::sleep(Duration::from_millis(500));
    // Land now as a user sends it.
    let sent = bus.command("flightstack").args(["event", "land-now"]).output().unwrap();
    assert!(sent.status.success(), "{}", String::from_utf8_lossy(&sent.stderr));
    let landing = wait_for(&commands, |c| c.segment_id == waypointer::LAND_NOW_SEGMENT_ID);
    assert_eq!(landing.phase(), Ok(FlightPhase::Landing));
    assert!((landing.position_m[2] - start[2]).abs() < 1e-4, "lands on the mean start height: {landing:?}");

    events.publish(FlightEvent::new(SampleHeader::now(1), FlightEventKind::EmergencyStop, std::process::id())).unwrap();
    let stopped = wait_for(&commands, |c| c.segment_id == waypointer::EMERGENCY_STOP_SEGMENT_ID);
    assert_eq!(stopped.phase(), Ok(FlightPhase::Idle));
}
