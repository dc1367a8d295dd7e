/*
 * Host stub of crazyflie-firmware's src/utils/interface/debug.h: DEBUG_PRINT
 * goes to stderr, prefixed with DEBUG_MODULE as on the console. Used by
 * build-check.sh.
 */
#ifndef DEBUG_H_
#define DEBUG_H_

#include <stdio.h>

/* The real debug.h brings in the config (config.h, then autoconf.h). */
#include "autoconf.h"

#ifndef DEBUG_MODULE
#define DEBUG_MODULE "NULL"
#endif

#define DEBUG_PRINT(fmt, ...) fprintf(stderr, DEBUG_MODULE ": " fmt, ##__VA_ARGS__)

#endif /* DEBUG_H_ */
