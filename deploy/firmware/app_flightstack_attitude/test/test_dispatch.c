/*
 * Host test of the app's entry (controllerOutOfTree in
 * src/flightstack_controller.c) against the shared decision: linked with the
 * real Rust library (attitude-lqr-mcu built for the host, so the real
 * flightstack_setpoint_law and the real attitude law), the firmware's PID
 * replaced by a recording fake that writes what controllerPid writes on each
 * tick (the thrust every tick, roll, pitch and yaw at 500 Hz, legacy mode).
 *
 * - the radio's attitude setpoint flies the attitude law (controlModeForce),
 *   thrust 0 is motors off, the PID is never asked;
 * - the high-level commander's land (position mode, thrust 0) flies the
 *   firmware's PID: handed over on a 100 Hz tick after a null setpoint that
 *   resets it, every tick from then on;
 * - rate mode and the null setpoint go to the PID too.
 *
 * Run by build-check.sh; prints "N passed, N failed".
 */
/* The config first, as the firmware build has it: controller.h declares the hooks under it. */
#include "autoconf.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "controller.h"
#include "controller_pid.h"
#include "flightstack_attitude.h"
#include "harness.h"

/* ---- the fake PID --------------------------------------------------------- */

static int pidCalls;
static int pidInits;
static setpoint_t pidSetpoints[8];
#define PID_THRUST 41000.0f

void controllerPidInit(void) { pidInits++; }
bool controllerPidTest(void) { return pidInits > 0; }

void controllerPid(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors, const state_t *state,
                   const stabilizerStep_t stabilizerStep)
{
  (void)sensors, (void)state;
  if (pidCalls < 8) {
    pidSetpoints[pidCalls] = *setpoint;
  }
  pidCalls++;
  control->controlMode = controlModeLegacy;
  const bool nothing = setpoint->mode.x == modeDisable && setpoint->mode.z == modeDisable && setpoint->thrust == 0.0f;
  control->thrust = nothing ? 0.0f : PID_THRUST;
  if (RATE_DO_EXECUTE(ATTITUDE_RATE, stabilizerStep) || control->thrust == 0.0f) {
    control->roll = 0;
    control->pitch = 0;
    control->yaw = 0;
  }
}

static void reset(void)
{
  clearFixtures();
  pidCalls = 0;
  controllerOutOfTreeInit();
}

/* What the radio's legacy RPYT packet becomes: roll and pitch absolute, a yaw rate, the thrust. */
static void attitudeSetpoint(float thrust)
{
  memset(&setpoint, 0, sizeof(setpoint));
  setpoint.mode.roll = modeAbs;
  setpoint.mode.pitch = modeAbs;
  setpoint.mode.yaw = modeVelocity;
  setpoint.thrust = thrust;
}

/* What the high-level commander's land becomes: position and yaw absolute, thrust never written. */
static void highLevelLandSetpoint(void)
{
  memset(&setpoint, 0, sizeof(setpoint));
  setpoint.mode.x = modeAbs;
  setpoint.mode.y = modeAbs;
  setpoint.mode.z = modeAbs;
  setpoint.mode.yaw = modeAbs;
  setpoint.position.z = 0.3f;
}

static int allForces(float lo, float hi)
{
  int ok = control.controlMode == controlModeForce;
  for (int i = 0; i < 4; i++) {
    ok &= control.normalizedForces[i] >= lo && control.normalizedForces[i] <= hi;
  }
  return ok;
}

/* ---- tests -------------------------------------------------------------- */

static void test_the_self_test_checks_the_law_the_decision_and_the_pid(void)
{
  reset();
  check(pidInits > 0, "init initialises the firmware's PID");
  check(controllerOutOfTreeTest(), "the self test passes with the real law and decision");
}

static void test_an_attitude_setpoint_flies_the_attitude_law(void)
{
  reset();
  attitudeSetpoint(40000.0f);
  step(2);
  /* Level and still: the real law passes the thrust to every motor. */
  check(allForces(39990.0f / 65535.0f, 40010.0f / 65535.0f), "level hover: 40000 PWM on every motor, controlModeForce");
  check(pidCalls == 0, "the PID is not asked for an attitude setpoint");
}

static void test_thrust_zero_in_attitude_mode_is_motors_off(void)
{
  reset();
  attitudeSetpoint(40000.0f);
  step(2);
  attitudeSetpoint(0.0f);
  state.attitude.roll = 30.0f;
  step(4);
  check(allForces(0.0f, 0.0f), "thrust 0 in attitude mode: every motor off, whatever the attitude");
  check(pidCalls == 0, "nor does the PID fly it");
}

static void test_a_high_level_land_flies_the_firmware_pid(void)
{
  reset();
  attitudeSetpoint(40000.0f);
  step(2);
  control_t flying = control;
  /* The radio's onboard land arrives on an odd tick: the PID takes over on the next 100 Hz tick. */
  highLevelLandSetpoint();
  step(3);
  check(pidCalls == 0 && memcmp(&flying, &control, sizeof(control)) == 0, "until the hand-over the last output stays");
  for (stabilizerStep_t tick = 4; tick < 10; tick++) {
    step(tick);
  }
  check(pidCalls == 0, "no hand-over before a 100 Hz tick");
  step(10);
  check(pidCalls == 2, "on the 100 Hz tick: the PID twice");
  check(pidSetpoints[0].mode.z == modeDisable && pidSetpoints[0].thrust == 0.0f, "first the null setpoint (its reset)");
  check(pidSetpoints[1].mode.z == modeAbs && pidSetpoints[1].position.z == 0.3f, "then the land setpoint itself");
  check(control.controlMode == controlModeLegacy && control.thrust == PID_THRUST, "the PID's output is flown");
  step(11);
  check(pidCalls == 3, "the PID every tick after, odd ones too");
  check(control.roll == 0 && control.pitch == 0 && control.yaw == 0, "no attitude law force left in the control union");
  /* The ground station's setpoints come back: the attitude law again on the next 500 Hz tick. */
  attitudeSetpoint(40000.0f);
  step(12);
  check(pidCalls == 3 && allForces(39990.0f / 65535.0f, 40010.0f / 65535.0f), "back to the attitude law");
}

static void test_rate_mode_and_the_null_setpoint_go_to_the_pid(void)
{
  reset();
  memset(&setpoint, 0, sizeof(setpoint));
  setpoint.mode.roll = modeVelocity;
  setpoint.mode.pitch = modeVelocity;
  setpoint.thrust = 30000.0f;
  step(10);
  check(pidCalls == 2 && control.controlMode == controlModeLegacy, "rate mode: the firmware's rate controller");
  reset();
  memset(&setpoint, 0, sizeof(setpoint));
  step(10);
  check(pidCalls == 2 && control.thrust == 0.0f, "the null setpoint: the PID, motors off");
}

int main(void)
{
  test_the_self_test_checks_the_law_the_decision_and_the_pid();
  test_an_attitude_setpoint_flies_the_attitude_law();
  test_thrust_zero_in_attitude_mode_is_motors_off();
  test_a_high_level_land_flies_the_firmware_pid();
  test_rate_mode_and_the_null_setpoint_go_to_the_pid();
  return report();
}
