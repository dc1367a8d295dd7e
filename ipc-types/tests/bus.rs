//! Every payload through real iceoryx2 shared memory. Each test runs on its
//! own iceoryx2 prefix, so the tests run in parallel without seeing each other.

mod common;

use std::f64::consts::FRAC_1_SQRT_2;
use std::time::Duration;

use common::{isolated_node, IsolatedNode};
use iceoryx2::prelude::*;
use ipc_types::*;

const VEHICLE: &str = "cf-test";
const WAIT: Duration = Duration::from_secs(2);

fn header(sequence: u64) -> SampleHeader {
    SampleHeader::new(1_000_000_000 + sequence, sequence)
}

/// Publishes `sample`, checks the listener fires and the same value comes out.
fn assert_round_trip<T: Payload>(node: &IsolatedNode, sample: T) {
    let subscriber = open_subscriber::<T>(node, VEHICLE).unwrap();
    let listener = open_listener::<T>(node, VEHICLE).unwrap();
    let publisher = open_publisher::<T>(node, VEHICLE).unwrap();
    assert_eq!(publisher.service_name(), subscriber.service_name());
    assert_eq!(publisher.service_name(), T::STREAM.service_name(VEHICLE).unwrap());

    publisher.publish(sample).unwrap();

    let mut notifications = 0;
    listener.timed_wait(|_| notifications += 1, WAIT).unwrap();
    assert!(notifications > 0, "{}: listener not notified", publisher.service_name());
    assert_eq!(subscriber.latest().unwrap(), Some(sample));
    assert_eq!(subscriber.latest().unwrap(), None);
}

#[test]
fn every_payload_round_trips_and_notifies() {
    let node = isolated_node("round_trip");

    assert_round_trip(
        &node,
        Pose::new(header(1), [1.0, -2.0, 0.5], [FRAC_1_SQRT_2, 0.0, 0.0, FRAC_1_SQRT_2], 3, true, 0.004),
    );
    assert_round_trip(
        &node,
        PositionCommand::new(header(2), [0.0, 0.0, 1.0], 1.5, [0.1, 0.2, 0.3], 7, FlightPhase::TakingOff),
    );
    assert_round_trip(
        &node,
        AttitudeSetpoint {
            header: header(3),
            pose_timestamp_ns: 17,
            compute_ns: 4_200,
            roll_rad: 0.01,
            pitch_rad: -0.02,
            yaw_rad: 0.3,
            thrust_pwm: 38_000.0,
        },
    );
    assert_round_trip(
        &node,
        VehicleTelemetry {
            header: header(4),
            roll_rad: 0.1,
            pitch_rad: 0.2,
            yaw_rad: 0.3,
            body_rates_radps: [1.0, 2.0, 3.0],
            battery_v: 3.9,
            link_quality: 0.95,
            link_latency_ms: 2.5,
            motor_pwm: [10_000, 20_000, 30_000, 65_535],
        },
    );
    let mut telemetry = ControllerTelemetry::new(header(5), ControllerKind::MracLinear);
    telemetry.pid_proportional = [0.1, 0.2, 4_000.0];
    telemetry.reference_model = [0.5, 0.1];
    telemetry.tracking_error_m = [0.01, -0.02, 0.03];
    telemetry.adaptive_output_pwm = -120.0;
    telemetry.deadline_misses = 2;
    telemetry.set_adaptive_weights(&[0.5, -0.25]).unwrap();
    assert_round_trip(&node, telemetry);
    assert_round_trip(&node, FlightEvent::new(header(6), FlightEventKind::EmergencyStop, 4242));
    assert_round_trip(&node, Heartbeat::new(header(7), "controller", ProcessState::Running, 12.5));
}

#[test]
fn events_queue_loses_nothing() {
    let node = isolated_node("events_lossless");
    let subscriber = open_subscriber::<FlightEvent>(&node, VEHICLE).unwrap();
    let publisher = open_publisher::<FlightEvent>(&node, VEHICLE).unwrap();

    let kinds =
        [FlightEventKind::Arm, FlightEventKind::LandNow, FlightEventKind::EmergencyStop, FlightEventKind::Disarm];
    let sent: Vec<FlightEvent> =
        (0..20).map(|i| FlightEvent::new(header(i), kinds[i as usize % kinds.len()], 1)).collect();
    for event in &sent {
        publisher.publish(*event).unwrap();
    }

    let mut received = Vec::new();
    assert_eq!(subscriber.drain(|e| received.push(e)).unwrap(), 20);
    assert_eq!(received, sent);
}

#[test]
fn full_events_queue_is_an_error_not_a_silent_drop() {
    let node = isolated_node("events_full");
    // Publisher first: opening the subscriber connects it at once.
    let publisher = open_publisher::<FlightEvent>(&node, VEHICLE).unwrap();
    let subscriber = open_subscriber::<FlightEvent>(&node, VEHICLE).unwrap();

    let event = |i| FlightEvent::new(header(i), FlightEventKind::LandNow, 1);
    let mut sequence = 0;
    while publisher.publish(event(sequence)).is_ok() {
        sequence += 1;
        assert!(sequence <= 1_000, "a full events queue never refused a sample");
    }
    assert_eq!(sequence, 64);
    match publisher.publish(event(sequence)) {
        Err(BusError::Ipc { action, .. }) => assert_eq!(action, "send sample"),
        other => panic!("expected a send error, got {other:?}"),
    }

    // Nothing that `publish` accepted was lost.
    let mut received = Vec::new();
    subscriber.drain(|e| received.push(e.header.sequence)).unwrap();
    assert_eq!(received, (0..sequence).collect::<Vec<_>>());
    publisher.publish(event(sequence)).unwrap();
}

#[test]
fn state_stream_returns_only_the_newest_value() {
    let node = isolated_node("state_latest");
    let subscriber = open_subscriber::<Pose>(&node, VEHICLE).unwrap();
    let publisher = open_publisher::<Pose>(&node, VEHICLE).unwrap();

    for i in 0..10 {
        let pose = Pose { header: header(i), position_m: [i as f64, 0.0, 1.0], ..Pose::default() };
        publisher.publish(pose).unwrap();
    }

    let newest = subscriber.latest().unwrap().expect("a pose");
    assert_eq!(newest.header.sequence, 9);
    assert_eq!(newest.position_m, [9.0, 0.0, 1.0]);
    assert_eq!(subscriber.latest().unwrap(), None);
}

#[test]
fn late_subscriber_gets_the_last_state() {
    let node = isolated_node("state_history");
    let publisher = open_publisher::<AttitudeSetpoint>(&node, VEHICLE).unwrap();
    let mut setpoint = AttitudeSetpoint { thrust_pwm: 1.0, ..AttitudeSetpoint::default() };
    publisher.publish(setpoint).unwrap();

    let subscriber = open_subscriber::<AttitudeSetpoint>(&node, VEHICLE).unwrap();
    setpoint.thrust_pwm = 2.0;
    publisher.publish(setpoint).unwrap();

    let mut thrusts = Vec::new();
    subscriber.drain(|s| thrusts.push(s.thrust_pwm)).unwrap();
    assert_eq!(thrusts, [1.0, 2.0]);
}

#[test]
fn non_finite_samples_are_refused() {
    let node = isolated_node("non_finite");
    let subscriber = open_subscriber::<AttitudeSetpoint>(&node, VEHICLE).unwrap();
    let publisher = open_publisher::<AttitudeSetpoint>(&node, VEHICLE).unwrap();

    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let setpoint = AttitudeSetpoint { pitch_rad: bad, ..AttitudeSetpoint::default() };
        assert!(!setpoint.is_finite());
        assert!(matches!(publisher.publish(setpoint), Err(BusError::NonFinite { .. })));
    }
    let mut pose = Pose::default();
    pose.orientation_wxyz[2] = f64::NAN;
    let pose_publisher = open_publisher::<Pose>(&node, VEHICLE).unwrap();
    assert!(matches!(pose_publisher.publish(pose), Err(BusError::NonFinite { .. })));

    assert_eq!(subscriber.latest().unwrap(), None);
}

#[test]
fn waitset_wakes_on_a_published_sample() {
    let node = isolated_node("waitset");
    let subscriber = open_subscriber::<Heartbeat>(&node, VEHICLE).unwrap();
    let listener = open_listener::<Heartbeat>(&node, VEHICLE).unwrap();
    let publisher = open_publisher::<Heartbeat>(&node, VEHICLE).unwrap();
    let waitset = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
    let guard = waitset.attach_notification(&listener).unwrap();

    let heartbeat = Heartbeat::new(header(1), "recorder", ProcessState::Starting, 0.1);
    publisher.publish(heartbeat).unwrap();

    let mut received = None;
    waitset
        .wait_and_process_once_with_timeout(
            |id| {
                if id.has_event_from(&guard) {
                    received = subscriber.latest().unwrap();
                }
                CallbackProgression::Stop
            },
            WAIT,
        )
        .unwrap();
    assert_eq!(received, Some(heartbeat));
}

#[test]
fn bad_vehicle_name_is_refused_when_opening() {
    let node = isolated_node("bad_vehicle");
    assert!(matches!(open_publisher::<Pose>(&node, "Bad Name"), Err(BusError::InvalidVehicleName { .. })));
    assert!(matches!(open_subscriber::<Pose>(&node, ""), Err(BusError::InvalidVehicleName { .. })));
}

#[test]
fn bad_prefix_is_refused() {
    assert!(matches!(node_with_prefix("bad_prefix", Some("no/slashes")), Err(BusError::InvalidPrefix { .. })));
}
