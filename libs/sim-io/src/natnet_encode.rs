//! Motion capture as OptiTrack Motive 3.x serves it: NatNet frame-of-data
//! datagrams in the version and camera clock of [`crate::motive`] (4.1,
//! 10 MHz), holding rigid bodies in Motive's Y-up frame, built by the
//! `natnet` crate's encoder (its `SyntheticServer`), so the simulator's
//! `mocap` consumer runs exactly as in the lab. This module converts the
//! simulated pose to Motive's frame, stamps the camera ticks and applies the
//! scheduled faults. Pure bytes, no I/O; the `sim-plant` binary and the
//! simulated Crazyflie (`sim-crazyflie`) send them over UDP.

use nalgebra::{UnitQuaternion, Vector3};
use natnet::{PlannedBody, SyntheticServer};

use crate::mocap_fault::{MocapFault, MocapFaultKind, JUMP_UP_M, TWIST_DEG};
use crate::motive::{CLOCK_HZ, STREAM_VERSION};
use sim_plant::sensors::MocapSample;

/// The body at `position` (m, world ENU) with `attitude` (body FLU to world
/// ENU) as Motive streams it, in its Y-up frame: x_motive = x_enu,
/// y_motive = z_enu (up), z_motive = -y_enu; `tracked` is the frame's
/// tracking-valid bit.
pub fn motive_body(id: i32, position: &Vector3<f64>, attitude: &UnitQuaternion<f64>, tracked: bool) -> PlannedBody {
    let q = attitude.quaternion();
    PlannedBody {
        id,
        position: [position.x as f32, position.z as f32, -position.y as f32],
        orientation: [q.i as f32, q.k as f32, -q.j as f32, q.w as f32],
        mean_marker_error: 0.0,
        tracking_valid: tracked,
    }
}

/// Camera-clock ticks of `ns` nanoseconds at [`CLOCK_HZ`].
fn ticks(ns: u64) -> u64 {
    (u128::from(ns) * u128::from(CLOCK_HZ) / 1_000_000_000) as u64
}

/// One rigid body's part of the frames: its id, its scheduled fault and
/// the last tracked body (what an untracked fault repeats).
#[derive(Debug, Clone)]
struct BodyEncoder {
    rigid_body_id: i32,
    fault: Option<MocapFault>,
    last_tracked: Option<PlannedBody>,
}

impl BodyEncoder {
    /// The body Motive would stream for `sample`, with the fault acting at
    /// its capture time; `None` while a freeze holds it back.
    fn body(&mut self, sample: &MocapSample) -> Option<PlannedBody> {
        let id = self.rigid_body_id;
        let body = motive_body(id, &sample.position, &sample.attitude, sample.tracked);
        Some(match self.fault.and_then(|f| f.active_at(sample.capture_time_s)) {
            None => {
                if sample.tracked {
                    self.last_tracked = Some(body);
                }
                body
            }
            Some(MocapFaultKind::Untracked) => {
                PlannedBody { tracking_valid: false, ..self.last_tracked.unwrap_or(body) }
            }
            Some(MocapFaultKind::Nan) => PlannedBody { position: [f32::NAN; 3], ..body },
            Some(MocapFaultKind::Jump) => {
                let up = sample.position + Vector3::new(0.0, 0.0, JUMP_UP_M);
                motive_body(id, &up, &sample.attitude, sample.tracked)
            }
            Some(MocapFaultKind::Freeze) => return None,
            Some(MocapFaultKind::Twisted) => {
                let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), TWIST_DEG.to_radians());
                motive_body(id, &sample.position, &(turn * sample.attitude), sample.tracked)
            }
        })
    }
}

/// NatNet datagrams, numbered, each holding the rigid bodies captured
/// together, with any scheduled [`MocapFault`] applied per body. The one
/// frame builder of the `sim-plant` process and the simulated Crazyflie
/// (`sim-crazyflie`).
#[derive(Debug, Clone)]
pub struct NatNetEncoder {
    bodies: Vec<BodyEncoder>,
    start_ns: u64,
    frame_number: i32,
}

impl NatNetEncoder {
    /// Frames of rigid body `rigid_body_id` from a simulation that started at
    /// `start_ns` (ns, the clock the consumer reads, CLOCK_MONOTONIC), with `fault`.
    pub fn new(rigid_body_id: i32, start_ns: u64, fault: Option<MocapFault>) -> Self {
        Self::with_bodies(&[(rigid_body_id, fault)], start_ns)
    }

    /// Frames of several rigid bodies, each (id, its fault), as one Motive
    /// streams a fleet, from a simulation that started at `start_ns` (ns,
    /// CLOCK_MONOTONIC).
    pub fn with_bodies(bodies: &[(i32, Option<MocapFault>)], start_ns: u64) -> Self {
        let bodies = bodies
            .iter()
            .map(|&(rigid_body_id, fault)| BodyEncoder { rigid_body_id, fault, last_tracked: None })
            .collect();
        Self { bodies, start_ns, frame_number: 0 }
    }

    /// The datagram Motive would send for the one body's motion-capture
    /// `sample` leaving at `transmit_ns`: [`Self::frame`] of one sample.
    pub fn datagram(&mut self, sample: &MocapSample, transmit_ns: u64) -> Option<Vec<u8>> {
        self.frame(&[Some(*sample)], transmit_ns)
    }

    /// The datagram Motive would send for the bodies' motion-capture
    /// `samples` (in body order; `None` for a body not captured in this
    /// frame) leaving at `transmit_ns` (ns, same clock), so capture and
    /// transmit ticks carry the modelled latency plus however late the frame
    /// goes out; an occluded (untracked) sample goes out with its tracking
    /// bit cleared; a body a freeze holds back is left out, and `None` when
    /// no body is left. Every call takes a frame number, sent or not, as
    /// Motive's cameras keep counting.
    pub fn frame(&mut self, samples: &[Option<MocapSample>], transmit_ns: u64) -> Option<Vec<u8>> {
        let frame_number = self.frame_number;
        self.frame_number = self.frame_number.wrapping_add(1);
        let captured = self.bodies.iter_mut().zip(samples).filter_map(|(b, s)| s.as_ref().map(|s| (b, s)));
        let (bodies, captures): (Vec<PlannedBody>, Vec<f64>) =
            captured.filter_map(|(b, s)| Some((b.body(s)?, s.capture_time_s))).unzip();
        let capture_time_s = captures.into_iter().reduce(f64::min)?;
        let mut frame = SyntheticServer::new(STREAM_VERSION, CLOCK_HZ).frame(frame_number, capture_time_s, &bodies);
        let exposure = ticks(self.start_ns + (capture_time_s * 1e9) as u64);
        frame.timing.camera_mid_exposure = exposure;
        frame.timing.camera_data_received = exposure;
        frame.timing.transmit = ticks(transmit_ns);
        // Rigid bodies and no other sections always fit the 4.1 layout; a NaN pose stays representable.
        Some(frame.to_datagram(STREAM_VERSION).expect("a rigid-body NatNet 4.1 frame encodes"))
    }
}
