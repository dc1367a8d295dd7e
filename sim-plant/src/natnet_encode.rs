//! Motion capture as OptiTrack Motive serves it: NatNet 3.1 frame-of-data
//! datagrams (message id 7) holding rigid bodies in Motive's Y-up frame, so
//! the simulator's `mocap` consumer runs exactly as in the lab. Pure bytes,
//! no I/O; the `sim-plant` binary and the radio's simulated Crazyflie send
//! them over UDP.

use nalgebra::{UnitQuaternion, Vector3};

use crate::mocap_fault::{MocapFault, MocapFaultKind, JUMP_UP_M};

/// NatNet message id of a frame of data.
pub const FRAME_OF_DATA_ID: u16 = 7;

/// The NatNet protocol version whose layout [`encode_frame`] writes.
pub const NATNET_VERSION: [u8; 4] = [3, 1, 0, 0];

/// One rigid body of a frame, in Motive's frame (Y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotiveBody {
    /// Streaming id of the rigid body.
    pub id: i32,
    /// Position, m, Motive frame (x, y up, z).
    pub position_m: [f32; 3],
    /// Orientation quaternion x, y, z, w, body to Motive frame.
    pub orientation_xyzw: [f32; 4],
    /// Mean marker error, m.
    pub mean_marker_error_m: f32,
    /// Whether Motive tracked the body in this frame (params bit 0).
    pub tracking_valid: bool,
}

/// Frame timing: Motive's software timestamp and camera-clock ticks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTiming {
    /// Software timestamp, s since the server started.
    pub timestamp_s: f64,
    /// Camera mid-exposure time, clock ticks.
    pub mid_exposure_ticks: u64,
    /// Transmit time, clock ticks (same clock).
    pub transmit_ticks: u64,
}

impl MotiveBody {
    /// The body at `position` (m, world ENU) with `attitude` (body FLU to
    /// world ENU), expressed in Motive's Y-up frame: x_motive = x_enu,
    /// y_motive = z_enu (up), z_motive = -y_enu.
    pub fn from_enu(id: i32, position: &Vector3<f64>, attitude: &UnitQuaternion<f64>, tracking_valid: bool) -> Self {
        let q = attitude.quaternion();
        Self {
            id,
            position_m: [position.x as f32, position.z as f32, -position.y as f32],
            orientation_xyzw: [q.i as f32, q.k as f32, -q.j as f32, q.w as f32],
            mean_marker_error_m: 0.0,
            tracking_valid,
        }
    }
}

/// The simulator's motion capture as Motive streams it: one rigid body's
/// NatNet datagrams, numbered, with any scheduled [`MocapFault`] applied. The
/// one frame builder of the `sim-plant` process and the radio's simulated
/// Crazyflie.
#[derive(Debug, Clone)]
pub struct NatNetEncoder {
    rigid_body_id: i32,
    start_ns: u64,
    fault: Option<MocapFault>,
    frame_number: i32,
    last_tracked: Option<MotiveBody>,
}

impl NatNetEncoder {
    /// Frames of rigid body `rigid_body_id` from a simulation that started at
    /// `start_ns` (ns, the clock the consumer reads, CLOCK_MONOTONIC), with `fault`.
    pub fn new(rigid_body_id: i32, start_ns: u64, fault: Option<MocapFault>) -> Self {
        Self { rigid_body_id, start_ns, fault, frame_number: 0, last_tracked: None }
    }

    /// The datagram Motive would send for the motion-capture `sample` leaving
    /// at `transmit_ns` (ns, same clock), so capture and transmit ticks carry
    /// the modelled latency plus however late the frame goes out; an occluded
    /// (untracked) sample goes out with its tracking bit cleared; `None` while
    /// a freeze holds the frame back. Every sample takes a frame number, sent
    /// or not, as Motive's cameras keep counting.
    pub fn datagram(&mut self, sample: &crate::sensors::MocapSample, transmit_ns: u64) -> Option<Vec<u8>> {
        let frame_number = self.frame_number;
        self.frame_number = self.frame_number.wrapping_add(1);
        let body = MotiveBody::from_enu(self.rigid_body_id, &sample.position, &sample.attitude, sample.tracked);
        let body = match self.fault.and_then(|f| f.active_at(sample.capture_time_s)) {
            None => {
                if sample.tracked {
                    self.last_tracked = Some(body);
                }
                body
            }
            Some(MocapFaultKind::Untracked) => {
                MotiveBody { tracking_valid: false, ..self.last_tracked.unwrap_or(body) }
            }
            Some(MocapFaultKind::Nan) => MotiveBody { position_m: [f32::NAN; 3], ..body },
            Some(MocapFaultKind::Jump) => {
                let up = sample.position + Vector3::new(0.0, 0.0, JUMP_UP_M);
                MotiveBody::from_enu(self.rigid_body_id, &up, &sample.attitude, sample.tracked)
            }
            Some(MocapFaultKind::Freeze) => return None,
        };
        let timing = FrameTiming {
            timestamp_s: sample.capture_time_s,
            mid_exposure_ticks: self.start_ns + (sample.capture_time_s * 1e9) as u64,
            transmit_ticks: transmit_ns,
        };
        Some(encode_frame(frame_number, &timing, &[body]))
    }
}

/// Encodes one NatNet 3.1 frame-of-data datagram (header included) with
/// `bodies` and no markers, skeletons, force plates or devices.
///
/// # Panics
/// If the datagram would exceed the 16-bit NatNet length field (more than
/// about 1700 rigid bodies).
pub fn encode_frame(frame_number: i32, timing: &FrameTiming, bodies: &[MotiveBody]) -> Vec<u8> {
    let mut payload = Vec::with_capacity(80 + bodies.len() * 38);
    let mut put = |bytes: &[u8]| payload.extend_from_slice(bytes);
    put(&frame_number.to_le_bytes());
    put(&0i32.to_le_bytes()); // marker sets
    put(&0i32.to_le_bytes()); // unlabelled markers
    put(&(bodies.len() as i32).to_le_bytes());
    for body in bodies {
        put(&body.id.to_le_bytes());
        for v in body.position_m.iter().chain(&body.orientation_xyzw).chain([&body.mean_marker_error_m]) {
            put(&v.to_le_bytes());
        }
        put(&u16::from(body.tracking_valid).to_le_bytes());
    }
    for _ in ["skeletons", "labelled markers", "force plates", "devices"] {
        put(&0i32.to_le_bytes());
    }
    put(&0u32.to_le_bytes()); // timecode
    put(&0u32.to_le_bytes()); // timecode sub-frame
    put(&timing.timestamp_s.to_le_bytes());
    put(&timing.mid_exposure_ticks.to_le_bytes());
    put(&timing.mid_exposure_ticks.to_le_bytes()); // data received by the camera
    put(&timing.transmit_ticks.to_le_bytes());
    put(&0u16.to_le_bytes()); // frame params
    put(&0i32.to_le_bytes()); // end of data
    let length = u16::try_from(payload.len()).expect("a NatNet datagram fits 64 KiB");
    let mut datagram = Vec::with_capacity(4 + payload.len());
    datagram.extend_from_slice(&FRAME_OF_DATA_ID.to_le_bytes());
    datagram.extend_from_slice(&length.to_le_bytes());
    datagram.extend_from_slice(&payload);
    datagram
}
