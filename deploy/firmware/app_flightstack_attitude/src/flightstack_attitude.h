/*
 * flightstack_attitude.h - C interface of the flightstack attitude law.
 *
 * The law is the Rust crate deploy/firmware/attitude-lqr (src/ffi.rs), linked
 * into the firmware as the static library of deploy/firmware/attitude-lqr-mcu.
 * These declarations must match its #[repr(C)] structs field for field:
 * FsAttitudeState { [f32; 3], [f32; 3] } and FsAttitudeCommand { [f32; 3], f32 }.
 *
 * Conventions (the flightstack bus convention, not the firmware's):
 *   - body frame FLU (x forward, y left, z up), world frame ENU;
 *   - Euler angles are ZYX (yaw, then pitch, then roll) of body FLU to world
 *     ENU, in radians: positive pitch is nose DOWN, positive yaw is
 *     counter-clockwise seen from above;
 *   - thrust and outputs are per-motor PWM counts, 0..65535.
 */
#ifndef FLIGHTSTACK_ATTITUDE_H
#define FLIGHTSTACK_ATTITUDE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** The measured attitude. */
typedef struct {
  float rates_flu[3]; /**< body rates p, q, r, rad/s, body FLU */
  float euler[3];     /**< roll, pitch, yaw, rad, ZYX body FLU -> world ENU */
} FsAttitudeState;

/** The commanded attitude and collective thrust. */
typedef struct {
  float euler[3];   /**< roll, pitch, yaw, rad, same convention as the state */
  float thrust_pwm; /**< per-motor collective thrust, PWM counts 0..65535 */
} FsAttitudeCommand;

/**
 * One step of the LQR + feedforward law (500 Hz), writing the motor commands
 * M1..M4 (PWM counts) into pwm_out. Below 1000 PWM of commanded thrust, or with
 * any non-finite input, all four outputs are 0. A null pointer leaves pwm_out
 * untouched.
 */
void flightstack_attitude_step(const FsAttitudeState *state,
                               const FsAttitudeCommand *command,
                               uint16_t pwm_out[4]);

/** flightstack_setpoint_law: the flightstack attitude law flies the setpoint. */
#define FS_LAW_ATTITUDE 0
/** flightstack_setpoint_law: the firmware's PID controller flies the setpoint. */
#define FS_LAW_FIRMWARE_PID 1

/**
 * Which law flies a setpoint of these modes, each the firmware's stab_mode_t
 * value (0 modeDisable, 1 modeAbs, 2 modeVelocity) of setpoint_t.mode:
 * FS_LAW_ATTITUDE for an attitude and a thrust (roll and pitch absolute, yaw
 * absolute, a rate or held, nothing of the position or the quaternion: the
 * radio's legacy RPYT setpoint), FS_LAW_FIRMWARE_PID for everything else (the
 * high-level commander's take-off and land, position and velocity modes, the
 * null setpoint). The one decision the app and both flightstack simulators
 * make (attitude-lqr's dispatch module).
 */
uint8_t flightstack_setpoint_law(int32_t x, int32_t y, int32_t z, int32_t roll, int32_t pitch, int32_t yaw,
                                 int32_t quat);

#ifdef __cplusplus
}
#endif

#endif /* FLIGHTSTACK_ATTITUDE_H */
