//! Motion capture as OptiTrack Motive serves it: NatNet 3.1 frame-of-data
//! datagrams (message id 7) holding rigid bodies in Motive's Y-up frame, so
//! the simulator's `mocap` consumer runs exactly as in the lab. Pure bytes,
//! no I/O; the `sim-plant` binary and the radio's simulated Crazyflie send
//! them over UDP.

use nalgebra::{UnitQuaternion, Vector3};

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

/// The datagram Motive would send for the simulator's motion-capture
/// `sample` of rigid body `rigid_body_id`: the simulation started at
/// `start_ns` and the frame leaves at `transmit_ns` (both ns on the clock the
/// consumer reads, CLOCK_MONOTONIC), so capture and transmit ticks carry the
/// modelled latency plus however late the frame goes out.
pub fn sample_datagram(
    frame_number: i32,
    rigid_body_id: i32,
    sample: &crate::sensors::MocapSample,
    start_ns: u64,
    transmit_ns: u64,
) -> Vec<u8> {
    let timing = FrameTiming {
        timestamp_s: sample.capture_time_s,
        mid_exposure_ticks: start_ns + (sample.capture_time_s * 1e9) as u64,
        transmit_ticks: transmit_ns,
    };
    let body = MotiveBody::from_enu(rigid_body_id, &sample.position, &sample.attitude, true);
    encode_frame(frame_number, &timing, &[body])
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
