/*
 * What both host tests of the app share: a tiny test harness (check, the
 * "N passed, N failed" line) and the stabilizer's inputs and output that a
 * test hands the app's entry, controllerOutOfTree.
 */
#ifndef FS_TEST_HARNESS_H
#define FS_TEST_HARNESS_H

#include <stdio.h>
#include <string.h>

#include "controller.h"

static int passed;
static int failed;

static void check(int ok, const char *what)
{
  if (ok) {
    passed++;
  } else {
    failed++;
    printf("FAIL: %s\n", what);
  }
}

/* Prints the closing line build-check.sh reports; the test's exit status. */
static int report(void)
{
  printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}

static control_t control;
static setpoint_t setpoint;
static sensorData_t sensors;
static state_t state;

/* Every input and the output back to zero. */
static void clearFixtures(void)
{
  memset(&control, 0, sizeof(control));
  memset(&setpoint, 0, sizeof(setpoint));
  memset(&sensors, 0, sizeof(sensors));
  memset(&state, 0, sizeof(state));
}

/* One stabilizer tick (1 kHz) through the app's entry. */
static void step(stabilizerStep_t tick)
{
  controllerOutOfTree(&control, &setpoint, &sensors, &state, tick);
}

#endif /* FS_TEST_HARNESS_H */
