//! The C interface the Crazyflie out-of-tree controller app calls
//! (`deploy/firmware/app_flightstack_attitude/src/flightstack_controller.c`).
//!
//! The C glue converts the firmware's `state_t` (degrees, legacy pitch sign)
//! and `setpoint_t` into the bus convention before calling in.

use crate::dispatch::{setpoint_law, AxisMode, SetpointLaw, SetpointModes};
use crate::{AttitudeCommand, AttitudeController, AttitudeState};

/// The measured attitude as C passes it: body rates rad/s (FLU) and ZYX Euler
/// angles rad (body FLU to world ENU).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct FsAttitudeState {
    /// Body rates p, q, r, rad/s, FLU.
    pub rates_flu: [f32; 3],
    /// Roll, pitch, yaw, rad.
    pub euler: [f32; 3],
}

/// The command as C passes it: Euler angles rad and thrust per motor, PWM.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct FsAttitudeCommand {
    /// Roll, pitch, yaw, rad.
    pub euler: [f32; 3],
    /// Collective thrust per motor, PWM counts.
    pub thrust_pwm: f32,
}

/// Runs one step of the law with the committed gains and writes M1..M4 PWMs
/// into `pwm_out`. Null pointers leave `pwm_out` untouched (or do nothing).
///
/// # Safety
/// Each non-null pointer must point to a valid value of its type
/// (`pwm_out` to four writable `u16`).
#[no_mangle]
pub unsafe extern "C" fn flightstack_attitude_step(
    state: *const FsAttitudeState,
    command: *const FsAttitudeCommand,
    pwm_out: *mut u16,
) {
    // SAFETY: the caller guarantees validity of non-null pointers.
    let (Some(state), Some(command)) = (unsafe { state.as_ref() }, unsafe { command.as_ref() }) else {
        return;
    };
    if pwm_out.is_null() {
        return;
    }
    let state = AttitudeState { rates_flu: state.rates_flu, euler: state.euler };
    let command = AttitudeCommand { euler: command.euler, thrust_pwm: command.thrust_pwm };
    let pwm = AttitudeController::default().step(&state, &command);
    // SAFETY: non-null and, by contract, four writable u16.
    unsafe { core::ptr::copy_nonoverlapping(pwm.as_ptr(), pwm_out, 4) };
}

/// Which law flies a firmware setpoint of these modes (each the value of
/// the firmware's `stab_mode_t`: 0 disable, 1 absolute, 2 velocity): 0, the
/// flightstack attitude law; 1, the firmware's PID
/// ([`crate::dispatch::setpoint_law`]). A value the firmware does not
/// define goes to the PID.
#[no_mangle]
pub extern "C" fn flightstack_setpoint_law(x: i32, y: i32, z: i32, roll: i32, pitch: i32, yaw: i32, quat: i32) -> u8 {
    let mode = AxisMode::from_firmware;
    let modes = match (mode(x), mode(y), mode(z), mode(roll), mode(pitch), mode(yaw), mode(quat)) {
        (Some(x), Some(y), Some(z), Some(roll), Some(pitch), Some(yaw), Some(quat)) => {
            SetpointModes { x, y, z, roll, pitch, yaw, quat }
        }
        _ => return SetpointLaw::FirmwarePid as u8,
    };
    setpoint_law(&modes) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_c_decision_is_the_rust_one() {
        // (x, y, z, roll, pitch, yaw, quat) as the firmware's stab_mode_t values.
        assert_eq!(flightstack_setpoint_law(0, 0, 0, 1, 1, 2, 0), SetpointLaw::Attitude as u8, "legacy RPYT");
        assert_eq!(flightstack_setpoint_law(1, 1, 1, 0, 0, 1, 0), SetpointLaw::FirmwarePid as u8, "high-level land");
        assert_eq!(flightstack_setpoint_law(0, 0, 0, 0, 0, 0, 0), SetpointLaw::FirmwarePid as u8, "null setpoint");
        assert_eq!(flightstack_setpoint_law(0, 0, 0, 1, 1, 7, 0), SetpointLaw::FirmwarePid as u8, "undefined mode");
    }

    #[test]
    fn c_entry_point_matches_the_rust_law() {
        let state = FsAttitudeState { rates_flu: [0.1, -0.2, 0.05], euler: [0.05, 0.02, 0.3] };
        let command = FsAttitudeCommand { euler: [0.0, 0.0, 0.2], thrust_pwm: 40000.0 };
        let mut out = [0u16; 4];
        unsafe { flightstack_attitude_step(&state, &command, out.as_mut_ptr()) };
        let expected = AttitudeController::default().step(
            &AttitudeState { rates_flu: state.rates_flu, euler: state.euler },
            &AttitudeCommand { euler: command.euler, thrust_pwm: command.thrust_pwm },
        );
        assert_eq!(out, expected);
        unsafe { flightstack_attitude_step(core::ptr::null(), &command, out.as_mut_ptr()) };
        assert_eq!(out, expected, "a null state must leave the output untouched");
    }
}
