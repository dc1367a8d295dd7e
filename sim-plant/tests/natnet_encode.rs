//! The simulator's NatNet frames decode with the mocap process's decoder to
//! the same pose in the bus frame, through Motive's Y-up frame.

use mocap::decode_frame;
use nalgebra::{UnitQuaternion, Vector3};
use sim_plant::natnet_encode::{encode_frame, FrameTiming, MotiveBody, NATNET_VERSION};

#[test]
fn encoded_frames_decode_to_the_same_enu_pose() {
    let version = natnet::Version::from_bytes(NATNET_VERSION);
    let position = Vector3::new(0.4, -1.2, 0.75);
    let attitude = UnitQuaternion::from_euler_angles(0.1, -0.2, 2.5);
    let bodies = [
        MotiveBody::from_enu(3, &position, &attitude, true),
        MotiveBody::from_enu(4, &Vector3::zeros(), &UnitQuaternion::identity(), false),
    ];
    assert_eq!(bodies[0].position_m[1], 0.75, "Motive's y is up");
    let timing = FrameTiming { timestamp_s: 12.5, mid_exposure_ticks: 1_000_000, transmit_ticks: 6_000_000 };
    let frame = decode_frame(&encode_frame(42, &timing, &bodies), version, 1e9).unwrap();
    assert_eq!(frame.frame_number, 42);
    assert!((frame.latency_s.unwrap() - 0.005).abs() < 1e-12);
    let body = frame.bodies[0];
    assert_eq!(body.id, 3);
    assert!(body.tracking_valid);
    for (got, want) in body.position_m.iter().zip(position.iter()) {
        assert!((got - want).abs() < 1e-6, "{:?}", body.position_m);
    }
    let got = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        body.orientation_wxyz[0],
        body.orientation_wxyz[1],
        body.orientation_wxyz[2],
        body.orientation_wxyz[3],
    ));
    assert!(got.angle_to(&attitude) < 1e-5, "{got:?} vs {attitude:?}");
    assert!(!frame.bodies[1].tracking_valid);
}
