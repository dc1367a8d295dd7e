/*
 * Host stub of crazyflie-firmware's src/modules/interface/controller/controller.h:
 * the out-of-tree controller hooks only. Used by build-check.sh.
 */
#ifndef __CONTROLLER_H__
#define __CONTROLLER_H__

#include "stabilizer_types.h"

#ifdef CONFIG_CONTROLLER_OOT
void controllerOutOfTreeInit(void);
bool controllerOutOfTreeTest(void);
void controllerOutOfTree(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors, const state_t *state, const stabilizerStep_t stabilizerStep);
#endif

#endif /* __CONTROLLER_H__ */
