/*
 * Host test of the C glue (src/flightstack_controller.c) against the stub
 * firmware headers in test/stubs/: unit and sign conversions, the 500 Hz gate,
 * the yaw command held by the app, zero thrust and the motor output mapping
 * of the attitude law's branch.
 *
 * The Rust side is replaced by recording fakes (flightstack_attitude_step,
 * and a flightstack_setpoint_law that always picks the attitude law), so this
 * tests the glue's conversions only; which law flies which setpoint is
 * test_dispatch.c's, against the real Rust library. Run by build-check.sh;
 * prints "N passed, N failed".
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

/* ---- the fake law ------------------------------------------------------ */

static int fakeCalls;
static FsAttitudeState fakeLastState;
static FsAttitudeCommand fakeLastCommand;
static int fakeUseFixedOutput;
static uint16_t fakeFixedOutput[4];

/* Like the real law where the glue can see it: no thrust below 1000 PWM,
 * otherwise the thrust on every motor (or a fixed output when asked). */
void flightstack_attitude_step(const FsAttitudeState *state, const FsAttitudeCommand *command, uint16_t pwm_out[4])
{
  fakeCalls++;
  fakeLastState = *state;
  fakeLastCommand = *command;
  for (int i = 0; i < 4; i++) {
    if (command->thrust_pwm < 1000.0f) {
      pwm_out[i] = 0;
    } else if (fakeUseFixedOutput) {
      pwm_out[i] = fakeFixedOutput[i];
    } else {
      pwm_out[i] = (uint16_t)command->thrust_pwm;
    }
  }
}

/* The attitude law's branch only: the decision is test_dispatch.c's. */
uint8_t flightstack_setpoint_law(int32_t x, int32_t y, int32_t z, int32_t roll, int32_t pitch, int32_t yaw,
                                 int32_t quat)
{
  (void)x, (void)y, (void)z, (void)roll, (void)pitch, (void)yaw, (void)quat;
  return FS_LAW_ATTITUDE;
}

/* The firmware's PID, never asked here. */
static int pidCalls;
void controllerPidInit(void) {}
bool controllerPidTest(void) { return true; }
void controllerPid(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors, const state_t *state,
                   const stabilizerStep_t stabilizerStep)
{
  (void)control, (void)setpoint, (void)sensors, (void)state, (void)stabilizerStep;
  pidCalls++;
}

static int near(float a, float b, float tol)
{
  return fabsf(a - b) <= tol;
}

static float rad(float deg)
{
  return deg * 3.14159265358979f / 180.0f;
}

#define TOL 1e-5f


static void reset(void)
{
  clearFixtures();
  fakeCalls = 0;
  fakeUseFixedOutput = 0;
  controllerOutOfTreeInit();
}

static void attitudeSetpoint(float rollDeg, float legacyPitchDeg, float thrust)
{
  setpoint.mode.roll = modeAbs;
  setpoint.mode.pitch = modeAbs;
  setpoint.attitude.roll = rollDeg;
  setpoint.attitude.pitch = legacyPitchDeg;
  setpoint.thrust = thrust;
}

/* ---- tests -------------------------------------------------------------- */

static void test_state_and_setpoint_become_the_bus_convention(void)
{
  reset();
  state.attitude.roll = 10.0f;   /* right side down */
  state.attitude.pitch = 20.0f;  /* legacy: nose UP 20 deg */
  state.attitude.yaw = 30.0f;
  sensors.gyro.x = 100.0f;
  sensors.gyro.y = 200.0f;       /* FLU: pitching nose down */
  sensors.gyro.z = -50.0f;
  attitudeSetpoint(5.0f, -8.0f, 30000.0f); /* legacy -8 = client +8 = nose DOWN */
  setpoint.mode.yaw = modeAbs;
  setpoint.attitude.yaw = 45.0f;

  step(2);
  check(fakeCalls == 1, "the law runs on an even tick");
  check(near(fakeLastState.rates_flu[0], rad(100.0f), TOL), "gyro x: deg/s -> rad/s");
  check(near(fakeLastState.rates_flu[1], rad(200.0f), TOL), "gyro y: deg/s -> rad/s, FLU sign kept");
  check(near(fakeLastState.rates_flu[2], rad(-50.0f), TOL), "gyro z: deg/s -> rad/s");
  check(near(fakeLastState.euler[0], rad(10.0f), TOL), "state roll: deg -> rad");
  check(near(fakeLastState.euler[1], rad(-20.0f), TOL), "state pitch: legacy nose-up 20 deg -> FLU -20 deg");
  check(near(fakeLastState.euler[2], rad(30.0f), TOL), "state yaw: deg -> rad");
  check(near(fakeLastCommand.euler[0], rad(5.0f), TOL), "setpoint roll: deg -> rad");
  check(near(fakeLastCommand.euler[1], rad(8.0f), TOL), "setpoint pitch: legacy -8 deg -> FLU +8 deg (nose down)");
  check(near(fakeLastCommand.euler[2], rad(45.0f), TOL), "absolute yaw setpoint: deg -> rad");
  check(fakeLastCommand.thrust_pwm == 30000.0f, "thrust passes through in PWM counts");
}

static void test_odd_ticks_keep_the_previous_output(void)
{
  reset();
  attitudeSetpoint(0.0f, 0.0f, 30000.0f);
  step(2);
  control_t before = control;
  setpoint.thrust = 50000.0f;
  step(3);
  check(fakeCalls == 1, "the law does not run on an odd tick");
  check(memcmp(&before, &control, sizeof(control)) == 0, "an odd tick leaves control untouched");
  step(4);
  check(fakeCalls == 2, "the law runs again on the next even tick (500 Hz)");
}

static void test_outputs_are_normalized_forces_for_m1_to_m4(void)
{
  reset();
  attitudeSetpoint(0.0f, 0.0f, 30000.0f);
  fakeUseFixedOutput = 1;
  const uint16_t pwm[4] = {1000, 20000, 40000, 65535};
  memcpy(fakeFixedOutput, pwm, sizeof(pwm));
  step(2);
  check(control.controlMode == controlModeForce, "output through controlModeForce");
  int mapped = 1;
  int roundTrip = 1;
  for (int i = 0; i < 4; i++) {
    mapped &= near(control.normalizedForces[i], (float)pwm[i] / 65535.0f, 1e-7f);
    /* What powerDistributionForce does with it: clip to [0, 1], times UINT16_MAX. */
    float f = fminf(fmaxf(control.normalizedForces[i], 0.0f), 1.0f);
    int32_t back = (int32_t)(f * 65535.0f);
    roundTrip &= (back >= (int32_t)pwm[i] - 1 && back <= (int32_t)pwm[i]);
  }
  check(mapped, "normalizedForces[i] = pwm[i] / 65535 for M1..M4");
  check(roundTrip, "power distribution gets back each PWM within one count");
}

static void test_zero_thrust_stops_the_motors(void)
{
  reset();
  attitudeSetpoint(20.0f, 20.0f, 30000.0f);
  step(2);
  check(control.normalizedForces[0] > 0.0f, "motors run with thrust");
  int callsBefore = fakeCalls;
  setpoint.thrust = 0.0f;
  state.attitude.roll = 40.0f;
  step(4);
  check(fakeCalls == callsBefore, "the law is not asked with zero thrust");
  int allZero = 1;
  for (int i = 0; i < 4; i++) {
    allZero &= (control.normalizedForces[i] == 0.0f);
  }
  check(allZero && control.controlMode == controlModeForce, "zero thrust gives zero force on all motors");
  setpoint.thrust = NAN;
  step(6);
  check(fakeCalls == callsBefore && control.normalizedForces[2] == 0.0f, "a NaN thrust gives zero force");
}

static void test_yaw_rate_is_integrated_from_the_measured_heading(void)
{
  reset();
  state.attitude.yaw = 10.0f;
  attitudeSetpoint(0.0f, 0.0f, 30000.0f);
  setpoint.mode.yaw = modeVelocity;
  setpoint.attitudeRate.yaw = 90.0f; /* deg/s, counter-clockwise (firmware already inverted the legacy packet) */
  const int steps = 250;             /* 0.5 s at 500 Hz */
  for (int n = 1; n <= steps; n++) {
    step((stabilizerStep_t)(2 * n));
  }
  /* The held command starts at the measured heading; each step adds
   * 90 deg/s * 2 ms. */
  check(near(fakeLastCommand.euler[2], rad(10.0f + 90.0f * 0.002f * (float)steps), 1e-4f),
        "yaw rate integrates at 500 Hz from the measured heading");
  /* Odd ticks must not integrate. */
  float held = fakeLastCommand.euler[2];
  step(2 * steps + 1);
  step(2 * steps + 2);
  check(near(fakeLastCommand.euler[2], held + rad(90.0f * 0.002f), 1e-5f), "odd ticks do not integrate the yaw rate");
}

static void test_yaw_command_wraps_and_follows_heading_on_the_ground(void)
{
  reset();
  attitudeSetpoint(0.0f, 0.0f, 30000.0f);
  setpoint.mode.yaw = modeAbs;
  setpoint.attitude.yaw = 190.0f;
  step(2);
  check(near(fakeLastCommand.euler[2], rad(-170.0f), 1e-5f), "absolute yaw 190 deg wraps to -170 deg");

  setpoint.mode.yaw = modeVelocity;
  setpoint.attitude.yaw = 0.0f;
  setpoint.attitudeRate.yaw = -20000.0f; /* -40 deg per step */
  step(6);
  check(near(fakeLastCommand.euler[2], rad(150.0f), 1e-4f), "integrated yaw wraps across +-180 deg");

  setpoint.mode.yaw = modeDisable;
  step(8);
  check(near(fakeLastCommand.euler[2], rad(150.0f), 1e-4f), "a disabled yaw axis holds the yaw command");

  setpoint.thrust = 0.0f;
  state.attitude.yaw = 100.0f;
  step(10);
  setpoint.thrust = 30000.0f;
  setpoint.mode.yaw = modeVelocity;
  setpoint.attitudeRate.yaw = 0.0f;
  step(12);
  check(near(fakeLastCommand.euler[2], rad(100.0f), 1e-5f), "with no thrust the yaw command follows the heading");
}

int main(void)
{
  test_state_and_setpoint_become_the_bus_convention();
  test_odd_ticks_keep_the_previous_output();
  test_outputs_are_normalized_forces_for_m1_to_m4();
  test_zero_thrust_stops_the_motors();
  test_yaw_rate_is_integrated_from_the_measured_heading();
  test_yaw_command_wraps_and_follows_heading_on_the_ground();
  check(pidCalls == 0, "the attitude branch never calls the PID");
  return report();
}
