/*
 * Host stub of crazyflie-firmware's
 * src/modules/interface/controller/controller_pid.h (release 2026.08, commit
 * 2a18fc29): the firmware's PID controller, which the app delegates every
 * non-attitude setpoint to. The host tests define these functions as
 * recording fakes. Used by build-check.sh.
 */
#ifndef __CONTROLLER_PID_H__
#define __CONTROLLER_PID_H__

#include "stabilizer_types.h"

void controllerPidInit(void);
bool controllerPidTest(void);
void controllerPid(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors, const state_t *state,
                   const stabilizerStep_t stabilizerStep);

#endif /* __CONTROLLER_PID_H__ */
