//! The simulator's NatNet frames decode with the mocap process's decoder to
//! the same pose in the bus frame, through Motive's Y-up frame, and its
//! injected faults reach that decoder as a faulty Motive would send them.

use mocap::decode_frame;
use nalgebra::{UnitQuaternion, Vector3};
use sim_io::mocap_fault::{MocapFault, MocapFaultKind};
use sim_io::motive::{CLOCK_HZ, STREAM_VERSION};
use sim_io::natnet_encode::{motive_body, NatNetEncoder};
use sim_plant::sensors::MocapSample;

/// The mocap decoder at the version and clock the simulated Motive announces.
fn decode(datagram: &[u8]) -> mocap::FrameObservation {
    decode_frame(datagram, STREAM_VERSION, CLOCK_HZ as f64).unwrap()
}

#[test]
fn encoded_frames_decode_to_the_same_enu_pose_and_latency() {
    let position = Vector3::new(0.4, -1.2, 0.75);
    let attitude = UnitQuaternion::from_euler_angles(0.1, -0.2, 2.5);
    assert_eq!(motive_body(3, &position, &attitude, true).position[1], 0.75, "Motive's y is up");
    let mut encoder = NatNetEncoder::new(3, 1_000_000_000, None);
    let sample = MocapSample { capture_time_s: 12.5, delivery_time_s: 12.505, position, attitude, tracked: true };
    let frame = decode(&encoder.datagram(&sample, 1_000_000_000 + 12_505_000_000).unwrap());
    assert_eq!(frame.frame_number, 0);
    assert!((frame.latency_s.unwrap() - 0.005).abs() < 1e-6, "{:?}", frame.latency_s);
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
    let occluded = decode(&encoder.datagram(&MocapSample { tracked: false, ..sample }, 13_600_000_000).unwrap());
    assert!(!occluded.bodies[0].tracking_valid);
}

/// The frames of a vehicle climbing at 0.1 m/s, captured at 100 Hz for 3 s,
/// through an encoder with `fault` from 1 s for 1 s, as the mocap process
/// decodes them: (capture time, decoded body) of every frame sent.
fn decoded_through(kind: MocapFaultKind) -> Vec<(f64, mocap::BodyObservation)> {
    let fault = MocapFault { kind, start_s: 1.0, duration_s: 1.0 };
    let mut encoder = NatNetEncoder::new(7, 1_000_000_000, Some(fault));
    (0..300)
        .filter_map(|i| {
            let t = f64::from(i) * 0.01;
            let sample = MocapSample {
                capture_time_s: t,
                delivery_time_s: t + 0.005,
                position: Vector3::new(0.2, -0.3, 0.5 + 0.1 * t),
                attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3),
                tracked: true,
            };
            let datagram = encoder.datagram(&sample, 1_000_000_000 + ((t + 0.005) * 1e9) as u64)?;
            let frame = decode(&datagram);
            assert_eq!(frame.frame_number, i, "every capture takes a frame number");
            Some((t, frame.bodies[0]))
        })
        .collect()
}

fn z_at(frames: &[(f64, mocap::BodyObservation)], t: f64) -> (f64, bool) {
    let (_, body) = frames.iter().find(|(at, _)| (at - t).abs() < 1e-9).unwrap();
    (body.position_m[2], body.tracking_valid)
}

#[test]
fn faults_reach_the_mocap_decoder_as_motive_would_send_them() {
    let close = |a: f64, b: f64| (a - b).abs() < 1e-5;
    // Untracked: the last tracked position (frame at 0.99 s, z = 0.599), tracking bit cleared.
    let untracked = decoded_through(MocapFaultKind::Untracked);
    let (z, tracked) = z_at(&untracked, 1.5);
    assert!(close(z, 0.599) && !tracked, "{z} {tracked}");
    let (z, tracked) = z_at(&untracked, 2.0);
    assert!(close(z, 0.7) && tracked, "tracked again after the window: {z} {tracked}");
    // NaN: the decoder refuses it as untracked and hands on no NaN.
    let nan = decoded_through(MocapFaultKind::Nan);
    let (_, body) = nan.iter().find(|(t, _)| (t - 1.5).abs() < 1e-9).unwrap();
    assert!(!body.tracking_valid && body.position_m.iter().all(|v| v.is_finite()), "{body:?}");
    // Jump: 1 m up, still tracked.
    let jump = decoded_through(MocapFaultKind::Jump);
    let (z, tracked) = z_at(&jump, 1.5);
    assert!(close(z, 1.65) && tracked, "{z} {tracked}");
    assert!(close(z_at(&jump, 0.5).0, 0.55));
    // Freeze: no frames captured in [1, 2) s are sent.
    let frozen = decoded_through(MocapFaultKind::Freeze);
    assert_eq!(frozen.len(), 200);
    assert!(frozen.iter().all(|(t, _)| !(1.0..2.0).contains(t)));
    // Twisted: the yaw 20 degrees more (0.3 rad flown), position and tracking untouched.
    let twisted = decoded_through(MocapFaultKind::Twisted);
    let yaw_at = |t: f64| {
        let (_, body) = twisted.iter().find(|(at, _)| (at - t).abs() < 1e-9).unwrap();
        ipc_types::Pose::new(ipc_types::SampleHeader::new(0, 0), body.position_m, body.orientation_wxyz, 7, true, 0.0)
            .yaw_rad()
    };
    assert!((yaw_at(1.5) - (0.3 + 20f64.to_radians())).abs() < 1e-5, "{}", yaw_at(1.5));
    assert!((yaw_at(0.5) - 0.3).abs() < 1e-5 && close(z_at(&twisted, 1.5).0, 0.65) && z_at(&twisted, 1.5).1);
}

#[test]
fn occluded_frames_reach_the_mocap_decoder_untracked() {
    let mut encoder = NatNetEncoder::new(7, 1_000_000_000, None);
    let sample = |t: f64, tracked| MocapSample {
        capture_time_s: t,
        delivery_time_s: t + 0.005,
        position: Vector3::new(0.2, -0.3, 0.5),
        attitude: UnitQuaternion::identity(),
        tracked,
    };
    let mut decode = |s: MocapSample| {
        let datagram = encoder.datagram(&s, 1_000_000_000 + ((s.delivery_time_s) * 1e9) as u64).unwrap();
        decode(&datagram).bodies[0]
    };
    assert!(decode(sample(0.0, true)).tracking_valid);
    let occluded = decode(sample(0.01, false));
    assert!(!occluded.tracking_valid && (occluded.position_m[2] - 0.5).abs() < 1e-6, "{occluded:?}");
    assert!(decode(sample(0.02, true)).tracking_valid);
}

#[test]
fn a_fleet_frame_holds_every_body_captured_together_and_a_frozen_one_drops_out() {
    let freeze = MocapFault { kind: MocapFaultKind::Freeze, start_s: 1.0, duration_s: 1.0 };
    let mut encoder = NatNetEncoder::with_bodies(&[(1, None), (2, Some(freeze)), (3, None)], 0);
    let at = |x: f64, t: f64| MocapSample {
        capture_time_s: t,
        delivery_time_s: t + 0.005,
        position: Vector3::new(x, 0.0, 0.5),
        attitude: UnitQuaternion::identity(),
        tracked: true,
    };
    let frame = decode(&encoder.frame(&[Some(at(0.1, 0.5)), Some(at(0.2, 0.5)), None], 505_000_000).unwrap());
    let bodies: Vec<(i32, f64)> = frame.bodies.iter().map(|b| (b.id, b.position_m[0])).collect();
    assert_eq!(bodies.iter().map(|b| b.0).collect::<Vec<_>>(), vec![1, 2], "body 3 was not captured in this frame");
    assert!((bodies[1].1 - 0.2).abs() < 1e-6, "{bodies:?}");
    let frozen =
        decode(&encoder.frame(&[Some(at(0.1, 1.5)), Some(at(0.2, 1.5)), Some(at(0.3, 1.5))], 1_505_000_000).unwrap());
    assert_eq!(frozen.bodies.iter().map(|b| b.id).collect::<Vec<_>>(), vec![1, 3], "body 2 is frozen");
    assert_eq!(frozen.frame_number, 1);
    assert!(encoder.frame(&[None, None, None], 1_600_000_000).is_none(), "nothing captured, nothing sent");
}
