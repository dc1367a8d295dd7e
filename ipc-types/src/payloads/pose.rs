//! Motion-capture pose of one rigid body (stream `pose`).

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::impl_payload;
use crate::{SampleHeader, Stream};

/// Motion-capture pose of the vehicle's rigid body.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::Pose")]
pub struct Pose {
    /// Timestamp (ns) and sequence number.
    pub header: SampleHeader,
    /// Position of the body origin in world ENU, m.
    pub position_m: [f64; 3],
    /// Unit quaternion w, x, y, z rotating body FLU into world ENU.
    pub orientation_wxyz: [f64; 4],
    /// Age of the measurement when it was published (camera exposure to bus), s.
    pub latency_s: f32,
    /// Motion-capture rigid-body id.
    pub rigid_body_id: i32,
    /// 1 while the motion-capture system tracks the body, 0 when the pose is stale (bool as u8).
    pub tracking_valid: u8,
}

impl_payload!(Pose, Stream::Pose, [position_m, orientation_wxyz, latency_s]);

impl Pose {
    /// A pose from position (m, world ENU), orientation (w, x, y, z, body FLU to
    /// world ENU), rigid-body id, tracking flag and latency (s).
    pub fn new(
        header: SampleHeader,
        position_m: [f64; 3],
        orientation_wxyz: [f64; 4],
        rigid_body_id: i32,
        tracking_valid: bool,
        latency_s: f32,
    ) -> Self {
        Self {
            header,
            position_m,
            orientation_wxyz,
            latency_s,
            rigid_body_id,
            tracking_valid: u8::from(tracking_valid),
        }
    }

    /// True while the motion-capture system tracks the body.
    pub fn is_tracking_valid(&self) -> bool {
        self.tracking_valid != 0
    }

    /// Heading, rad: the ZYX yaw of the orientation (body FLU to world ENU).
    pub fn yaw_rad(&self) -> f64 {
        let [w, x, y, z] = self.orientation_wxyz;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

/// At the world origin, level (identity quaternion), not tracked.
impl Default for Pose {
    fn default() -> Self {
        Self::new(SampleHeader::default(), [0.0; 3], [1.0, 0.0, 0.0, 0.0], 0, false, 0.0)
    }
}
