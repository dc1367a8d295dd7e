/*
 * A stand-in for the firmware around the app, for build-check.sh's trial link
 * on Cortex-M4F (arm-none-eabi-gcc, newlib-nano): it calls the hooks the
 * firmware calls, so the link must resolve the glue, the Rust law and the
 * runtime libraries the way the real firmware link does. Never run.
 */
/* The config first, as the firmware build has it: controller.h declares the hooks under it. */
#include "autoconf.h"

#include <string.h>

#include "app.h"
#include "controller.h"
#include "controller_pid.h"

/* The firmware's PID, which the real link takes from the firmware. */
void controllerPidInit(void) {}
bool controllerPidTest(void) { return true; }
void controllerPid(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors, const state_t *state,
                   const stabilizerStep_t stabilizerStep)
{
  (void)setpoint, (void)sensors, (void)state, (void)stabilizerStep;
  control->controlMode = controlModeLegacy;
}

static control_t control;
static setpoint_t setpoint;
static sensorData_t sensors;
static state_t state;

int main(void)
{
  controllerOutOfTreeInit();
  int ok = controllerOutOfTreeTest();
  setpoint.mode.roll = modeAbs;
  setpoint.mode.pitch = modeAbs;
  setpoint.mode.yaw = modeVelocity;
  setpoint.thrust = 30000.0f;
  for (stabilizerStep_t tick = 1; tick < 10; tick++) {
    controllerOutOfTree(&control, &setpoint, &sensors, &state, tick);
  }
  appMain();
  return ok && control.controlMode == controlModeForce ? 0 : 1;
}
