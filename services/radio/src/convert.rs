//! The one place where bus conventions become the Crazyflie's, and back.
//!
//! Bus (ENU world, FLU body, radians, `AttitudeSetpoint`): roll positive right
//! side down, pitch positive nose down, yaw counter-clockwise from above,
//! thrust in PWM counts per motor.
//!
//! The way out (checked against crazyflie-lib 0.8.2 and the firmware app's
//! `flightstack_controller.c`):
//! - `Commander::setpoint_rpyt(roll, pitch, yaw, thrust)` puts
//!   `{f32 roll, f32 -pitch, f32 yaw, u16 thrust}` little-endian on CRTP port 3,
//!   channel 0: the lib negates pitch like cflib.
//! - The firmware copies the packet's pitch unchanged into the legacy
//!   (nose-up positive) setpoint pitch, and the app negates it back into the
//!   bus convention. So the lib's pitch argument is the bus pitch in degrees
//!   (nose down positive) and roll passes straight through.
//! - Yaw: the radio selects absolute-yaw mode (param `flightmode.stabModeYaw`
//!   = 1, [`ABSOLUTE_YAW_PARAM`]): the packet's third float is then the yaw
//!   angle in degrees, standard sign, which the app flies as it is. In the
//!   firmware's default rate mode the third float is a yaw rate that the
//!   firmware inverts (`attitudeRate.yaw = -yawrate`); [`yaw_rate_field`]
//!   and the simulated Crazyflie follow that rule.
//! - Thrust: the legacy decoder zeroes values below 1000 and caps at 60000,
//!   and keeps the motors locked until one packet with thrust 0 arrived (and
//!   again whenever the commander fell to priority DISABLE, e.g. after
//!   `notify_setpoint_stop`); the radio sends [`Rpyt::UNLOCK`] first and applies the same rule itself, so
//!   the bytes on the link are what the firmware will fly.
//!
//! External pose (`Localization::external_pose.send_external_pose(pos, quat)`):
//! CRTP port 6, channel 1, `{u8 8, f32 x y z, f32 qx qy qz qw}`; the
//! Crazyflie's world frame is the motion-capture frame with z up, so the bus
//! ENU pose goes as it is, only the quaternion reordered from w, x, y, z.
//!
//! The onboard land (`HighLevelCommander::land(height, None, duration, None)`):
//! CRTP port 8, channel 0, `{u8 8 (COMMAND_LAND_2), u8 group, f32 height,
//! f32 yaw, u8 useCurrentYaw, f32 duration}`; the height is a world z, m.
//! The take-off (COMMAND_TAKEOFF_2, 7) has the same layout.

use ipc_types::{AttitudeSetpoint, Pose};

/// Thrust values below this are zero in the firmware's legacy decoder.
pub const MIN_THRUST: u16 = 1000;
/// The firmware's legacy decoder caps the thrust here.
pub const MAX_THRUST: u16 = 60000;
/// CRTP port of the legacy RPYT setpoint.
pub const COMMANDER_PORT: u8 = 3;
/// CRTP channel of the legacy RPYT setpoint on [`COMMANDER_PORT`].
pub const RPYT_CHANNEL: u8 = 0;
/// CRTP port of the localization service (external pose, emergency stop).
pub const LOCALIZATION_PORT: u8 = 6;
/// Channel of the localization service's generic packets.
pub const LOCALIZATION_GENERIC_CHANNEL: u8 = 1;
/// Generic localization packet type of an external pose.
pub const EXT_POSE_TYPE: u8 = 8;
/// CRTP port of the high-level commander.
pub const HIGH_LEVEL_COMMANDER_PORT: u8 = 8;
/// The high-level commander's `land` command (COMMAND_LAND_2).
pub const COMMAND_LAND: u8 = 8;
/// The high-level commander's `takeoff` command (COMMAND_TAKEOFF_2), laid out as `land`.
pub const COMMAND_TAKEOFF: u8 = 7;
/// The high-level commander's `stop` command: the trajectory ends, motors off.
pub const COMMAND_STOP: u8 = 3;
/// Size of the `land` and `takeoff` payloads, bytes.
pub const LAND_LEN: usize = 15;
/// The firmware parameter that selects absolute yaw in the legacy setpoint (u8, 1 = angle).
pub const ABSOLUTE_YAW_PARAM: &str = "flightmode.stabModeYaw";

/// The arguments of `Commander::setpoint_rpyt`: what the radio asks the lib to send.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rpyt {
    /// Roll, degrees, positive right side down.
    pub roll_deg: f32,
    /// Pitch, degrees, positive nose down (the lib negates it on the wire).
    pub pitch_deg: f32,
    /// Yaw angle in absolute-yaw mode, degrees, counter-clockwise from above, in [-180, 180).
    pub yaw_deg: f32,
    /// Thrust, 0 or 1000..=60000.
    pub thrust: u16,
}

impl Rpyt {
    /// The all-zero setpoint: unlocks the thrust, and stops the motors.
    pub const UNLOCK: Rpyt = Rpyt { roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0, thrust: 0 };
}

/// The legacy thrust the firmware will fly for `pwm` counts: 0 below
/// [`MIN_THRUST`] (or when not finite), capped at [`MAX_THRUST`].
pub fn legacy_thrust(pwm: f32) -> u16 {
    if !pwm.is_finite() || pwm < f32::from(MIN_THRUST) {
        0
    } else {
        pwm.min(f32::from(MAX_THRUST)).round() as u16
    }
}

/// Wrap degrees into [-180, 180).
fn wrap_deg(angle: f32) -> f32 {
    (angle + 180.0).rem_euclid(360.0) - 180.0
}

/// A bus attitude setpoint as the arguments of `setpoint_rpyt` in absolute-yaw mode.
pub fn rpyt_from_setpoint(setpoint: &AttitudeSetpoint) -> Rpyt {
    Rpyt {
        roll_deg: setpoint.roll_rad.to_degrees(),
        pitch_deg: setpoint.pitch_rad.to_degrees(),
        yaw_deg: wrap_deg(setpoint.yaw_rad.to_degrees()),
        thrust: legacy_thrust(setpoint.thrust_pwm),
    }
}

/// The third float of the legacy packet for a counter-clockwise yaw rate
/// (rad/s) in the firmware's rate mode: deg/s, negated, since the firmware
/// inverts the legacy yaw rate.
pub fn yaw_rate_field(yaw_rate_radps: f32) -> f32 {
    -yaw_rate_radps.to_degrees()
}

/// The legacy setpoint as it travels: the CRTP payload's four fields.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LegacyPacket {
    /// Roll, degrees.
    pub roll: f32,
    /// Pitch, degrees, legacy convention (positive nose up).
    pub pitch: f32,
    /// Yaw (absolute-yaw mode, degrees) or yaw rate (rate mode, deg/s, inverted by the firmware).
    pub yaw: f32,
    /// Thrust, PWM counts.
    pub thrust: u16,
}

/// Size of the legacy setpoint payload, bytes.
pub const LEGACY_PACKET_LEN: usize = 14;

impl LegacyPacket {
    /// The packet crazyflie-lib's `setpoint_rpyt` builds from these arguments.
    pub fn from_rpyt(rpyt: &Rpyt) -> Self {
        Self { roll: rpyt.roll_deg, pitch: -rpyt.pitch_deg, yaw: rpyt.yaw_deg, thrust: rpyt.thrust }
    }

    /// The CRTP payload, `{f32 roll, f32 pitch, f32 yaw, u16 thrust}` little-endian.
    pub fn to_bytes(&self) -> [u8; LEGACY_PACKET_LEN] {
        let mut out = [0; LEGACY_PACKET_LEN];
        out[0..4].copy_from_slice(&self.roll.to_le_bytes());
        out[4..8].copy_from_slice(&self.pitch.to_le_bytes());
        out[8..12].copy_from_slice(&self.yaw.to_le_bytes());
        out[12..14].copy_from_slice(&self.thrust.to_le_bytes());
        out
    }

    /// Decode a CRTP payload; `None` unless it is exactly 14 bytes.
    pub fn decode(data: &[u8]) -> Option<Self> {
        if data.len() != LEGACY_PACKET_LEN {
            return None;
        }
        let f = |i: usize| f32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
        Some(Self { roll: f(0), pitch: f(4), yaw: f(8), thrust: u16::from_le_bytes([data[12], data[13]]) })
    }

    /// The bus attitude the firmware app flies for this packet in
    /// absolute-yaw mode: `[roll, pitch, yaw]` rad (FLU/ENU) and the thrust
    /// after the legacy decoder's rule.
    pub fn to_bus_absolute_yaw(&self) -> ([f32; 3], f32) {
        let euler = [self.roll.to_radians(), -self.pitch.to_radians(), self.yaw.to_radians()];
        (euler, f32::from(legacy_thrust(f32::from(self.thrust))))
    }
}

/// Arguments of `send_external_pose(pos, quat)` for a bus pose: position
/// (m, ENU) and quaternion x, y, z, w.
pub fn external_pose_args(pose: &Pose) -> ([f32; 3], [f32; 4]) {
    let [x, y, z] = pose.position_m.map(|v| v as f32);
    let [qw, qx, qy, qz] = pose.orientation_wxyz.map(|v| v as f32);
    ([x, y, z], [qx, qy, qz, qw])
}

/// Size of the external-pose payload, bytes.
pub const EXTERNAL_POSE_LEN: usize = 29;

/// The CRTP payload crazyflie-lib builds for `send_external_pose(pos, quat)`.
pub fn external_pose_bytes(pos: [f32; 3], quat: [f32; 4]) -> [u8; EXTERNAL_POSE_LEN] {
    let mut out = [0; EXTERNAL_POSE_LEN];
    out[0] = EXT_POSE_TYPE;
    for (i, v) in pos.iter().chain(quat.iter()).enumerate() {
        out[1 + 4 * i..5 + 4 * i].copy_from_slice(&v.to_le_bytes());
    }
    out
}

/// Decode an external-pose payload into position and quaternion x, y, z, w;
/// `None` unless it is one.
pub fn decode_external_pose(data: &[u8]) -> Option<([f32; 3], [f32; 4])> {
    if data.len() != EXTERNAL_POSE_LEN || data[0] != EXT_POSE_TYPE {
        return None;
    }
    let f = |i: usize| f32::from_le_bytes([data[1 + 4 * i], data[2 + 4 * i], data[3 + 4 * i], data[4 + 4 * i]]);
    Some(([f(0), f(1), f(2)], [f(3), f(4), f(5), f(6)]))
}

/// Decode a high-level commander `land` or `takeoff` payload into its
/// command ([`COMMAND_LAND`] or [`COMMAND_TAKEOFF`]), target height (m, world
/// z) and duration (s); `None` unless it is one.
pub fn decode_height_move(data: &[u8]) -> Option<(u8, f32, f32)> {
    if data.len() != LAND_LEN || ![COMMAND_LAND, COMMAND_TAKEOFF].contains(&data[0]) {
        return None;
    }
    let f = |at: usize| f32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]]);
    Some((data[0], f(2), f(11)))
}

/// Log values the other way: the firmware's `stabilizer.roll/pitch/yaw` (deg,
/// pitch legacy-inverted) as bus ZYX Euler angles, rad.
pub fn bus_euler_from_stabilizer(roll_deg: f32, pitch_deg: f32, yaw_deg: f32) -> [f32; 3] {
    [roll_deg.to_radians(), -pitch_deg.to_radians(), yaw_deg.to_radians()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::SampleHeader;

    fn setpoint(roll: f32, pitch: f32, yaw: f32, thrust: f32) -> AttitudeSetpoint {
        AttitudeSetpoint {
            header: SampleHeader::now(0),
            pose_timestamp_ns: 0,
            compute_ns: 0,
            roll_rad: roll,
            pitch_rad: pitch,
            yaw_rad: yaw,
            thrust_pwm: thrust,
        }
    }

    #[test]
    fn thrust_follows_the_legacy_decoder() {
        assert_eq!(legacy_thrust(0.0), 0);
        assert_eq!(legacy_thrust(999.4), 0);
        assert_eq!(legacy_thrust(-5.0), 0);
        assert_eq!(legacy_thrust(f32::NAN), 0);
        assert_eq!(legacy_thrust(1000.0), 1000);
        assert_eq!(legacy_thrust(40000.4), 40000);
        assert_eq!(legacy_thrust(65535.0), 60000);
        assert_eq!(legacy_thrust(f32::INFINITY), 0);
    }

    #[test]
    fn nose_down_right_down_and_counter_clockwise_reach_the_wire_with_the_libs_signs() {
        let rpyt = rpyt_from_setpoint(&setpoint(0.1, 0.05, 0.5, 40000.0));
        assert!((rpyt.roll_deg - 5.729578).abs() < 1e-4);
        assert!((rpyt.pitch_deg - 2.864789).abs() < 1e-4);
        assert!((rpyt.yaw_deg - 28.64789).abs() < 1e-3);
        assert_eq!(rpyt.thrust, 40000);
        let wire = LegacyPacket::from_rpyt(&rpyt);
        // The lib negates pitch: nose down travels as negative (legacy, nose up positive).
        assert!(wire.pitch < 0.0 && wire.roll > 0.0 && wire.yaw > 0.0);
    }

    #[test]
    fn the_packet_bytes_decode_back_to_the_bus_setpoint() {
        let sp = setpoint(-0.2, 0.15, -2.5, 37000.0);
        let bytes = LegacyPacket::from_rpyt(&rpyt_from_setpoint(&sp)).to_bytes();
        assert_eq!(bytes.len(), 14);
        assert_eq!(&bytes[12..14], &37000u16.to_le_bytes());
        assert_eq!(&bytes[4..8], &(-0.15f32.to_degrees()).to_le_bytes(), "pitch negated on the wire");
        let (euler, thrust) = LegacyPacket::decode(&bytes).unwrap().to_bus_absolute_yaw();
        for (got, want) in euler.iter().zip([sp.roll_rad, sp.pitch_rad, sp.yaw_rad]) {
            assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        }
        assert_eq!(thrust, 37000.0);
        assert_eq!(LegacyPacket::decode(&bytes[..13]), None);
    }

    #[test]
    fn yaw_wraps_and_the_unlock_packet_is_all_zero() {
        assert!(
            (rpyt_from_setpoint(&setpoint(0.0, 0.0, 3.5, 0.0)).yaw_deg - (3.5f32.to_degrees() - 360.0)).abs() < 1e-3
        );
        assert!(
            (rpyt_from_setpoint(&setpoint(0.0, 0.0, -3.5, 0.0)).yaw_deg - (360.0 - 3.5f32.to_degrees())).abs() < 1e-3
        );
        // The lib negates pitch, so the unlock packet carries -0.0 there: zero all the same.
        let unlock = LegacyPacket::decode(&LegacyPacket::from_rpyt(&Rpyt::UNLOCK).to_bytes()).unwrap();
        assert_eq!((unlock.roll, unlock.pitch, unlock.yaw, unlock.thrust), (0.0, 0.0, 0.0, 0));
    }

    #[test]
    fn rate_mode_yaw_is_inverted_for_the_firmware() {
        assert!((yaw_rate_field(1.0) + 57.29578).abs() < 1e-3);
    }

    #[test]
    fn external_pose_reorders_the_quaternion_only() {
        let pose = Pose::new(SampleHeader::now(3), [1.0, -2.0, 0.5], [0.9, 0.1, -0.2, 0.3], 1, true, 0.004);
        let (pos, quat) = external_pose_args(&pose);
        assert_eq!(pos, [1.0, -2.0, 0.5]);
        assert_eq!(quat, [0.1, -0.2, 0.3, 0.9]);
        let bytes = external_pose_bytes(pos, quat);
        assert_eq!(bytes[0], 8);
        assert_eq!(&bytes[1..5], &1.0f32.to_le_bytes());
        assert_eq!(&bytes[25..29], &0.9f32.to_le_bytes());
        assert_eq!(decode_external_pose(&bytes), Some((pos, quat)));
        assert_eq!(decode_external_pose(&bytes[..28]), None);
    }

    #[test]
    fn the_land_and_takeoff_payloads_give_their_height_and_duration() {
        let mut bytes = vec![8, 0];
        bytes.extend_from_slice(&0.25f32.to_le_bytes());
        bytes.extend_from_slice(&1.5f32.to_le_bytes());
        bytes.push(1);
        bytes.extend_from_slice(&2.5f32.to_le_bytes());
        assert_eq!(decode_height_move(&bytes), Some((COMMAND_LAND, 0.25, 2.5)));
        assert_eq!(decode_height_move(&bytes[..14]), None);
        bytes[0] = 7;
        assert_eq!(decode_height_move(&bytes), Some((COMMAND_TAKEOFF, 0.25, 2.5)));
        bytes[0] = 4;
        assert_eq!(decode_height_move(&bytes), None, "a go-to");
    }

    #[test]
    fn stabilizer_log_angles_come_back_in_the_bus_convention() {
        let euler = bus_euler_from_stabilizer(10.0, 5.0, -90.0);
        assert!((euler[0] - 10f32.to_radians()).abs() < 1e-6);
        assert!((euler[1] + 5f32.to_radians()).abs() < 1e-6, "legacy pitch is inverted");
        assert!((euler[2] + std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    }
}
