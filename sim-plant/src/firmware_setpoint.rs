//! The setpoint the simulated firmware's commander holds, and what its
//! attitude loop flies for it: decided by the shipped app's own rule,
//! [`attitude_lqr::dispatch::setpoint_law`], so both simulated Crazyflies
//! (the `sim-plant` process and `sim-crazyflie`) fly each setpoint with the
//! law the app on a real Crazyflie would.
//!
//! - The ground station's attitude setpoint (the radio's legacy RPYT
//!   packet): the flightstack attitude law; thrust 0 is motors off.
//! - The high-level commander's take-off and land (position mode, thrust 0):
//!   the firmware's PID. Here its position and velocity loops with the
//!   firmware's gains ([`crate::onboard_land`]), whose attitude and thrust the
//!   simulated attitude loop flies. On a real Crazyflie the PID's own
//!   attitude and rate loops (500 Hz, `pid_attitude` 6/3/0, `pid_rate`
//!   250/500/2.5 in roll and pitch) fly them instead of the LQR: the one part
//!   the simulators stand in for.
//! - The null setpoint (every mode disabled): the PID stops the motors.

use attitude_lqr::dispatch::{setpoint_law, AxisMode, SetpointLaw, SetpointModes};
use attitude_lqr::AttitudeCommand;

use crate::commander_watchdog::MOTORS_OFF;
use crate::onboard_land::OnboardLand;

/// What the firmware's commander holds now: the modes its decoders set and
/// the attitude and thrust of an attitude setpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirmwareSetpoint {
    /// The modes (`setpoint_t.mode`).
    pub modes: SetpointModes,
    /// Roll, pitch, yaw (rad, bus convention) and thrust (PWM counts) of an
    /// attitude setpoint; motors off for the others, which carry no thrust.
    pub attitude: AttitudeCommand,
}

impl FirmwareSetpoint {
    /// The high-level commander's take-off or land trajectory.
    pub const HIGH_LEVEL: Self = Self { modes: SetpointModes::HIGH_LEVEL, attitude: MOTORS_OFF };

    /// The null setpoint: nothing commanded.
    pub const NULL: Self = Self {
        modes: SetpointModes {
            x: AxisMode::Disable,
            y: AxisMode::Disable,
            z: AxisMode::Disable,
            roll: AxisMode::Disable,
            pitch: AxisMode::Disable,
            yaw: AxisMode::Disable,
            quat: AxisMode::Disable,
        },
        attitude: MOTORS_OFF,
    };

    /// The radio's legacy RPYT setpoint commanding `attitude`.
    pub fn attitude(attitude: AttitudeCommand) -> Self {
        Self { modes: SetpointModes::LEGACY_ATTITUDE, attitude }
    }

    /// What the attitude loop flies for this setpoint at `time_s` (s of
    /// simulated time), by the law [`setpoint_law`] picks: the setpoint's
    /// attitude, the PID's trajectory from `lander` for a position setpoint,
    /// or motors off.
    pub fn flown(&self, lander: &mut OnboardLand, time_s: f64) -> AttitudeCommand {
        match setpoint_law(&self.modes) {
            SetpointLaw::Attitude if self.attitude.thrust_pwm > 0.0 => self.attitude,
            SetpointLaw::Attitude => MOTORS_OFF,
            SetpointLaw::FirmwarePid if self.modes.z == AxisMode::Abs => lander.command(time_s),
            SetpointLaw::FirmwarePid => MOTORS_OFF,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::MocapSample;
    use nalgebra::{UnitQuaternion, Vector3};

    fn hovering_lander() -> OnboardLand {
        let mut lander = OnboardLand::new(40000.0, 0.0);
        let frame = |t: f64| MocapSample {
            capture_time_s: t,
            delivery_time_s: t,
            position: Vector3::new(0.0, 0.0, 0.5),
            attitude: UnitQuaternion::identity(),
            tracked: true,
        };
        lander.observe(&frame(0.99));
        lander.observe(&frame(1.0));
        lander.engage(1.0);
        lander
    }

    #[test]
    fn an_attitude_setpoint_flies_its_attitude_and_thrust_zero_stops_the_motors() {
        let mut lander = hovering_lander();
        let command = AttitudeCommand { euler: [0.1, 0.0, 0.2], thrust_pwm: 42000.0 };
        assert_eq!(FirmwareSetpoint::attitude(command).flown(&mut lander, 1.1), command);
        let idle = AttitudeCommand { thrust_pwm: 0.0, ..command };
        assert_eq!(FirmwareSetpoint::attitude(idle).flown(&mut lander, 1.1), MOTORS_OFF);
    }

    #[test]
    fn the_high_level_land_flies_the_pid_and_the_null_setpoint_stops_the_motors() {
        let mut lander = hovering_lander();
        let landing = FirmwareSetpoint::HIGH_LEVEL.flown(&mut lander, 1.1);
        assert!(landing.thrust_pwm >= 20000.0, "the PID holds the vehicle up as it lands: {landing:?}");
        assert_eq!(FirmwareSetpoint::NULL.flown(&mut lander, 1.1), MOTORS_OFF);
    }
}
