/*
 * flightstack_controller.c - Crazyflie out-of-tree controller running the
 * flightstack attitude law (LQR + feedforward, thesis chapter 4.1, written in
 * Rust: libs/attitude-lqr) at 500 Hz, and the firmware's own PID for every
 * other setpoint.
 *
 * Which law flies a setpoint is the shared decision flightstack_setpoint_law
 * (attitude-lqr's dispatch module, which sim-plant's simulated firmware and
 * sim-crazyflie call too):
 *
 * - an attitude setpoint (the radio's legacy RPYT packet: roll and pitch
 *   absolute, a yaw rate, nothing of the position): the flightstack law,
 *   output through controlModeForce; thrust 0 is motors off;
 * - everything else (the high-level commander's take-off and land, which are
 *   position mode with thrust 0, the generic commander's position and
 *   velocity modes, the null setpoint): controllerPid, the firmware's PID,
 *   flying position and velocity on the onboard estimator (fed by the
 *   external poses the radio keeps sending) and stopping the motors on the
 *   null setpoint. So the onboard land the radio sends when the ground
 *   station's setpoints stop lands the vehicle.
 */

/* autoconf.h first: controller.h declares the out-of-tree hooks only under
 * CONFIG_CONTROLLER_OOT and does not include the config itself. */
#include "autoconf.h"

#include <math.h>
#include <stdbool.h>
#include <stdint.h>

#include "app.h"
#include "controller.h"
#include "controller_pid.h"
#include "log.h"
#include "stabilizer_types.h"

#define DEBUG_MODULE "FSATT"
#include "debug.h"

#include "flightstack_attitude.h"

#ifndef CONFIG_CONTROLLER_OOT
#error "CONFIG_CONTROLLER_OOT is not set: build through this folder's Makefile so that app-config is merged into the firmware config"
#endif

/* The Rust side is #[repr(C)] { [f32; 3], [f32; 3] } and { [f32; 3], f32 }. */
_Static_assert(sizeof(FsAttitudeState) == 6 * sizeof(float), "FsAttitudeState must match attitude-lqr's #[repr(C)] layout");
_Static_assert(sizeof(FsAttitudeCommand) == 4 * sizeof(float), "FsAttitudeCommand must match attitude-lqr's #[repr(C)] layout");

#define FS_PI 3.14159265358979f
#define FS_DEG_TO_RAD (FS_PI / 180.0f)
/* The law's period: it runs at ATTITUDE_RATE (500 Hz) inside the 1 kHz loop. */
#define FS_ATTITUDE_DT_S (1.0f / (float)ATTITUDE_RATE)
/* normalizedForces 1.0 is PWM ratio 65535 (power_distribution_quadrotor.c). */
#define FS_PWM_FULL_SCALE 65535.0f

/* Yaw command held by the app (rad, ENU), integrated in yaw-rate mode. */
static float yawCommandRad;
/* False until the first step after init: then the held yaw starts at the
 * measured heading, also when the controller is switched in mid-flight. */
static bool yawCommandValid;
/* The law's last output, M1..M4, PWM counts before battery compensation. */
static uint16_t motorPwm[4];
/* The law that flew the last tick (FS_LAW_ATTITUDE or FS_LAW_FIRMWARE_PID). */
static uint8_t activeLaw;
/* Every mode disabled, thrust 0: what resets the PID when it takes over. */
static const setpoint_t nullSetpoint;

/* Wraps a finite angle into (-pi, pi]; a non-finite one is returned as is. */
static float wrapPi(float angle)
{
  if (!isfinite(angle)) {
    return angle;
  }
  while (angle > FS_PI) {
    angle -= 2.0f * FS_PI;
  }
  while (angle <= -FS_PI) {
    angle += 2.0f * FS_PI;
  }
  return angle;
}

/*
 * The one place where the firmware's conventions become the flightstack bus
 * convention (body FLU, world ENU, ZYX Euler angles in radians, positive pitch
 * nose down, positive yaw counter-clockwise seen from above). Checked against
 * the crazyflie-firmware sources of release 2026.04, and again at 2026.08
 * (commit 2a18fc29):
 *
 * - state->attitude is in degrees, "legacy CF2 body coordinate system, where
 *   pitch is inverted" (stabilizer_types.h): roll and yaw are the standard
 *   angles, pitch is the negated one (positive = nose up). -> radians, and
 *   pitch negated.
 * - sensors->gyro is deg/s about the body FLU axes, no sign flips: the
 *   firmware's own controller_pid.c negates gyro.y only to match the legacy
 *   pitch. -> radians per second, unchanged axes.
 * - setpoint->attitude.roll/.pitch (modeAbs) are degrees in the SAME legacy
 *   convention as state->attitude: crtp_commander_rpyt.c copies the legacy
 *   packet's pitch unchanged into setpoint->attitude.pitch, and
 *   controller_pid.c compares it directly with the inverted
 *   state->attitude.pitch. (cflib and crazyflie-lib negate the pitch before
 *   sending, so a client's "+5 deg, nose down" arrives here as -5.) -> radians,
 *   pitch negated, exactly as for the state. Roll or pitch in another mode
 *   (rate mode) is flown level: the law takes angles only.
 * - Yaw: setpoint->attitudeRate.yaw (modeVelocity) is deg/s counter-clockwise
 *   positive: crtp_commander_rpyt.c has already inverted the legacy packet's
 *   yaw rate ("legacy rate input is inverted"). It is integrated at the law's
 *   500 Hz into a yaw command held here, as controller_pid.c does.
 *   setpoint->attitude.yaw (modeAbs) is degrees, standard sign; it replaces the
 *   held command. With yaw disabled (modeDisable) the held command stays. With
 *   no thrust the held command follows the measured heading, so a take-off
 *   holds the heading it starts from.
 * - setpoint->thrust is on the motor PWM ratio scale 0..65535 (legacy packet:
 *   below 1000 -> 0, capped at 60000): it is the law's per-motor collective
 *   thrust in PWM counts as it is.
 */
static void firmwareToBusConvention(const setpoint_t *setpoint,
                                    const sensorData_t *sensors,
                                    const state_t *state,
                                    FsAttitudeState *busState,
                                    FsAttitudeCommand *busCommand)
{
  busState->rates_flu[0] = sensors->gyro.x * FS_DEG_TO_RAD;
  busState->rates_flu[1] = sensors->gyro.y * FS_DEG_TO_RAD;
  busState->rates_flu[2] = sensors->gyro.z * FS_DEG_TO_RAD;

  busState->euler[0] = state->attitude.roll * FS_DEG_TO_RAD;
  busState->euler[1] = -state->attitude.pitch * FS_DEG_TO_RAD;
  busState->euler[2] = state->attitude.yaw * FS_DEG_TO_RAD;

  busCommand->euler[0] = (setpoint->mode.roll == modeAbs) ? setpoint->attitude.roll * FS_DEG_TO_RAD : 0.0f;
  busCommand->euler[1] = (setpoint->mode.pitch == modeAbs) ? -setpoint->attitude.pitch * FS_DEG_TO_RAD : 0.0f;

  const float measuredYawRad = busState->euler[2];
  const bool thrustOn = setpoint->thrust > 0.0f;
  if (!yawCommandValid || !thrustOn) {
    yawCommandRad = measuredYawRad;
    yawCommandValid = true;
  }
  if (thrustOn && setpoint->mode.yaw == modeVelocity) {
    yawCommandRad = wrapPi(yawCommandRad + setpoint->attitudeRate.yaw * FS_DEG_TO_RAD * FS_ATTITUDE_DT_S);
  } else if (thrustOn && setpoint->mode.yaw == modeAbs) {
    yawCommandRad = wrapPi(setpoint->attitude.yaw * FS_DEG_TO_RAD);
  }
  if (!isfinite(yawCommandRad)) {
    /* A broken yaw setpoint must not stick; a broken heading stops the law. */
    yawCommandRad = measuredYawRad;
  }
  busCommand->euler[2] = yawCommandRad;

  busCommand->thrust_pwm = setpoint->thrust;
}

void controllerOutOfTreeInit(void)
{
  /* The firmware initialises only the selected controller: the out-of-tree
   * one. The PID it delegates to needs its own init (as the firmware's
   * app_out_of_tree_controller example does). */
  controllerPidInit();
  activeLaw = FS_LAW_ATTITUDE;
  yawCommandValid = false;
  yawCommandRad = 0.0f;
  for (int i = 0; i < 4; i++) {
    motorPwm[i] = 0;
  }
}

/*
 * Boot-time check that the Rust library is linked and speaks this header's
 * ABI: level and still at 40000 PWM the law passes the thrust to every motor
 * (attitude-lqr's test level_hover_passes_thrust_through_to_every_motor), and
 * with no thrust every motor is off.
 */
bool controllerOutOfTreeTest(void)
{
  const FsAttitudeState level = {{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};
  const FsAttitudeCommand hover = {{0.0f, 0.0f, 0.0f}, 40000.0f};
  const FsAttitudeCommand idle = {{0.0f, 0.0f, 0.0f}, 0.0f};
  uint16_t pwm[4] = {1, 1, 1, 1};
  bool pass = true;

  flightstack_attitude_step(&level, &hover, pwm);
  for (int i = 0; i < 4; i++) {
    pass &= (pwm[i] >= 39999u && pwm[i] <= 40001u);
  }
  flightstack_attitude_step(&level, &idle, pwm);
  for (int i = 0; i < 4; i++) {
    pass &= (pwm[i] == 0u);
  }
  if (!pass) {
    DEBUG_PRINT("attitude law self test failed\n");
  }
  pass &= flightstack_setpoint_law(modeDisable, modeDisable, modeDisable, modeAbs, modeAbs, modeVelocity, modeDisable) ==
          FS_LAW_ATTITUDE;
  pass &= flightstack_setpoint_law(modeAbs, modeAbs, modeAbs, modeDisable, modeDisable, modeAbs, modeDisable) ==
          FS_LAW_FIRMWARE_PID;
  return pass && controllerPidTest();
}

void controllerOutOfTree(control_t *control, const setpoint_t *setpoint,
                         const sensorData_t *sensors, const state_t *state,
                         const stabilizerStep_t stabilizerStep)
{
  /* setpoint->mode's fields, not its type: setpoint_mode_t is named only since release 2026.08. */
  if (flightstack_setpoint_law(setpoint->mode.x, setpoint->mode.y, setpoint->mode.z, setpoint->mode.roll,
                               setpoint->mode.pitch, setpoint->mode.yaw, setpoint->mode.quat) == FS_LAW_FIRMWARE_PID) {
    if (activeLaw != FS_LAW_FIRMWARE_PID) {
      /* Hand over on a tick where every loop of the PID runs (its position
       * loop at 100 Hz, attitude and rates at 500 Hz): on the others it
       * writes only the thrust, leaving this law's forces in the control
       * union. Until then the stabilizer applies the last output again.
       * The null setpoint first: the PID resets every loop on a thrust of 0,
       * so nothing it learned before this law flew is used. */
      if (!RATE_DO_EXECUTE(POSITION_RATE, stabilizerStep)) {
        return;
      }
      controllerPid(control, &nullSetpoint, sensors, state, stabilizerStep);
      activeLaw = FS_LAW_FIRMWARE_PID;
    }
    /* Every tick, as the stabilizer calls a built-in controller. */
    controllerPid(control, setpoint, sensors, state, stabilizerStep);
    return;
  }

  /* Called at 1 kHz (RATE_MAIN_LOOP); the law runs at 500 Hz. On the other
   * ticks *control is left as it is: the stabilizer keeps its control_t
   * between calls, so the previous output is applied again. */
  if (!RATE_DO_EXECUTE(ATTITUDE_RATE, stabilizerStep)) {
    return;
  }
  activeLaw = FS_LAW_ATTITUDE;

  FsAttitudeState busState;
  FsAttitudeCommand busCommand;
  firmwareToBusConvention(setpoint, sensors, state, &busState, &busCommand);

  if (setpoint->thrust > 0.0f) {
    flightstack_attitude_step(&busState, &busCommand, motorPwm);
  } else {
    /* No thrust (or a NaN one): motors off, whatever the attitude error. */
    for (int i = 0; i < 4; i++) {
      motorPwm[i] = 0;
    }
  }

  /* power_distribution_quadrotor.c (powerDistributionForce) turns
   * normalizedForces[i], clipped to [0, 1], into motorThrustUncapped.list[i] =
   * f * UINT16_MAX; list[i] is motors.m(i+1) (a union in stabilizer_types.h)
   * and stabilizer.c's setMotorRatios() sends motors.m1..m4 to MOTOR_M1..M4,
   * after battery compensation and capping. So index 0..3 is M1..M4, the
   * order of the law's output. The float round trip may truncate a PWM value
   * by one count. */
  control->controlMode = controlModeForce;
  for (int i = 0; i < 4; i++) {
    control->normalizedForces[i] = (float)motorPwm[i] / FS_PWM_FULL_SCALE;
  }
}

/* The app layer (CONFIG_APP_ENABLE) needs an appMain; this app has no task of
 * its own, and app_handler.c parks the app task when appMain returns. */
void appMain(void)
{
  DEBUG_PRINT("flightstack attitude law linked (stabilizer.controller: OutOfTree)\n");
}

/**
 * The law's motor commands M1..M4 in PWM counts (0..65535), as computed at
 * 500 Hz, before the firmware's battery compensation.
 */
LOG_GROUP_START(fsAtt)
LOG_ADD(LOG_UINT16, m1, &motorPwm[0])
LOG_ADD(LOG_UINT16, m2, &motorPwm[1])
LOG_ADD(LOG_UINT16, m3, &motorPwm[2])
LOG_ADD(LOG_UINT16, m4, &motorPwm[3])
LOG_GROUP_STOP(fsAtt)
