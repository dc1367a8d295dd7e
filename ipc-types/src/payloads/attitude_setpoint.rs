//! Attitude and thrust setpoint from the position controller (stream `setpoint`).

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::impl_payload;
use crate::{SampleHeader, Stream};

/// Attitude and thrust the onboard attitude loop should hold.
///
/// Angles are ZYX Euler angles (yaw, then pitch, then roll) of body FLU
/// relative to world ENU; convert to the Crazyflie legacy setpoint at the radio.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::AttitudeSetpoint")]
pub struct AttitudeSetpoint {
    /// Timestamp (ns) and sequence number.
    pub header: SampleHeader,
    /// Capture time (ns, the pose's own header timestamp) of the pose this
    /// setpoint was computed from; 0 when none was. The radio's staleness
    /// check reads this, not `header`, so a setpoint computed from an old pose
    /// counts as old.
    pub pose_timestamp_ns: u64,
    /// Controller wake-up (`header.timestamp_ns`) to this setpoint computed, ns;
    /// it was published right after. 0 from a source that does not measure it.
    #[cfg_attr(feature = "serde", serde(default))]
    pub compute_ns: u64,
    /// Roll about body x (forward), rad, positive right side down.
    pub roll_rad: f32,
    /// Pitch about body y (left), rad, positive nose down.
    pub pitch_rad: f32,
    /// Yaw about world z (up), rad, positive counter-clockwise seen from above.
    pub yaw_rad: f32,
    /// Collective thrust in PWM counts per motor, 0..65535.
    pub thrust_pwm: f32,
}

impl_payload!(AttitudeSetpoint, Stream::Setpoint, [roll_rad, pitch_rad, yaw_rad, thrust_pwm]);
