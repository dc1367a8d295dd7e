//! Which law flies a firmware setpoint: the one decision the Crazyflie app
//! (through [`crate::ffi::flightstack_setpoint_law`]), sim-plant's simulated
//! firmware and sim-crazyflie all make, so the simulators cannot fly a
//! setpoint the shipped app would fly otherwise.
//!
//! The modes are the firmware's `setpoint_t.mode` (`setpoint_mode_t` in
//! `stabilizer_types.h`, crazyflie-firmware 2026.08, checked at commit
//! 2a18fc29): each of x, y, z, roll, pitch, yaw and quat is `modeDisable`
//! (0), `modeAbs` (1) or `modeVelocity` (2). What sets them there:
//!
//! - the legacy RPYT packet the radio sends (`crtp_commander_rpyt.c`, default
//!   flight modes): roll and pitch absolute, yaw a rate, x, y, z and the
//!   quaternion disabled, the thrust given;
//! - the high-level commander's take-off and land (`crtp_commander_high_level.c`):
//!   x, y, z and yaw absolute, roll, pitch and the quaternion disabled, thrust
//!   never written (0);
//! - the generic commander's position, velocity, z-distance and hover
//!   packets: some of x, y, z given (z-distance and alt-hold also set roll and
//!   pitch absolute, with thrust 0);
//! - the supervisor's level-out after 500 ms without setpoints: roll and pitch
//!   absolute, x and y disabled, z as it was;
//! - the null setpoint (nothing flies, every mode disabled, thrust 0).
//!
//! The flightstack attitude law flies only what it was designed for: an
//! attitude and a thrust, nothing of the position. Everything else goes to
//! the firmware's own controller (its PID, which an out-of-tree controller
//! may call), which flies position and velocity modes on the onboard
//! estimator and turns a null setpoint into motors off. So the onboard land
//! lands on a real Crazyflie flown with the app.

/// One axis's mode, the firmware's `stab_mode_t`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisMode {
    /// `modeDisable` (0): the axis is not commanded.
    Disable,
    /// `modeAbs` (1): an absolute value (angle, position).
    Abs,
    /// `modeVelocity` (2): a rate or a velocity.
    Velocity,
}

impl AxisMode {
    /// The mode of the firmware's value `value`; `None` for a value the
    /// firmware does not define.
    pub fn from_firmware(value: i32) -> Option<Self> {
        match value {
            0 => Some(Self::Disable),
            1 => Some(Self::Abs),
            2 => Some(Self::Velocity),
            _ => None,
        }
    }
}

/// A setpoint's modes, the firmware's `setpoint_mode_t`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SetpointModes {
    /// Position x (world).
    pub x: AxisMode,
    /// Position y (world).
    pub y: AxisMode,
    /// Position z (world).
    pub z: AxisMode,
    /// Roll.
    pub roll: AxisMode,
    /// Pitch.
    pub pitch: AxisMode,
    /// Yaw.
    pub yaw: AxisMode,
    /// The attitude quaternion.
    pub quat: AxisMode,
}

impl SetpointModes {
    /// What the radio's legacy RPYT setpoint sets: roll and pitch absolute,
    /// a yaw rate, nothing of the position.
    pub const LEGACY_ATTITUDE: Self = Self {
        x: AxisMode::Disable,
        y: AxisMode::Disable,
        z: AxisMode::Disable,
        roll: AxisMode::Abs,
        pitch: AxisMode::Abs,
        yaw: AxisMode::Velocity,
        quat: AxisMode::Disable,
    };

    /// What the high-level commander sets while its take-off or land
    /// trajectory flies: position and yaw absolute, thrust 0.
    pub const HIGH_LEVEL: Self = Self {
        x: AxisMode::Abs,
        y: AxisMode::Abs,
        z: AxisMode::Abs,
        roll: AxisMode::Disable,
        pitch: AxisMode::Disable,
        yaw: AxisMode::Abs,
        quat: AxisMode::Disable,
    };
}

/// Which law flies a setpoint; the values are the C interface's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum SetpointLaw {
    /// The flightstack attitude law (LQR and feedforward); thrust 0 is motors off.
    Attitude = 0,
    /// The firmware's own controller (its PID): position, velocity and every other mode.
    FirmwarePid = 1,
}

/// The law that flies a setpoint of `modes`: the attitude law when the
/// setpoint commands an attitude (roll and pitch absolute; yaw absolute, a
/// rate, or disabled, which holds the heading) and nothing of the position
/// or the quaternion; the firmware's PID for everything else.
pub fn setpoint_law(modes: &SetpointModes) -> SetpointLaw {
    use AxisMode::{Abs, Disable};
    let position_free = [modes.x, modes.y, modes.z, modes.quat].iter().all(|&m| m == Disable);
    let attitude = modes.roll == Abs && modes.pitch == Abs;
    if position_free && attitude {
        SetpointLaw::Attitude
    } else {
        SetpointLaw::FirmwarePid
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use AxisMode::{Abs, Disable, Velocity};

    #[test]
    fn the_radio_setpoint_flies_the_attitude_law_and_the_high_level_commander_the_pid() {
        assert_eq!(setpoint_law(&SetpointModes::LEGACY_ATTITUDE), SetpointLaw::Attitude);
        for yaw in [Abs, Disable] {
            assert_eq!(setpoint_law(&SetpointModes { yaw, ..SetpointModes::LEGACY_ATTITUDE }), SetpointLaw::Attitude);
        }
        assert_eq!(setpoint_law(&SetpointModes::HIGH_LEVEL), SetpointLaw::FirmwarePid);
    }

    #[test]
    fn a_setpoint_with_any_position_mode_or_no_attitude_goes_to_the_pid() {
        // The supervisor's level-out of a high-level setpoint: roll and pitch absolute, z kept.
        let level_out =
            SetpointModes { x: Disable, y: Disable, roll: Abs, pitch: Abs, yaw: Velocity, ..SetpointModes::HIGH_LEVEL };
        assert_eq!(setpoint_law(&level_out), SetpointLaw::FirmwarePid);
        // z-distance and alt-hold: roll and pitch absolute, z commanded, thrust 0.
        let z_distance = SetpointModes { z: Velocity, ..SetpointModes::LEGACY_ATTITUDE };
        assert_eq!(setpoint_law(&z_distance), SetpointLaw::FirmwarePid);
        let all_off = SetpointModes { roll: Disable, pitch: Disable, yaw: Disable, ..SetpointModes::LEGACY_ATTITUDE };
        assert_eq!(setpoint_law(&all_off), SetpointLaw::FirmwarePid, "the null setpoint: the PID stops the motors");
        let rates = SetpointModes { roll: Velocity, pitch: Velocity, ..SetpointModes::LEGACY_ATTITUDE };
        assert_eq!(setpoint_law(&rates), SetpointLaw::FirmwarePid, "rate mode: the firmware's rate controller");
        let quaternion = SetpointModes { quat: Abs, ..SetpointModes::LEGACY_ATTITUDE };
        assert_eq!(setpoint_law(&quaternion), SetpointLaw::FirmwarePid);
    }

    #[test]
    fn only_the_firmware_s_three_mode_values_are_modes() {
        assert_eq!([0, 1, 2].map(AxisMode::from_firmware), [Some(Disable), Some(Abs), Some(Velocity)]);
        assert_eq!(AxisMode::from_firmware(3), None);
        assert_eq!(AxisMode::from_firmware(-1), None);
    }
}
