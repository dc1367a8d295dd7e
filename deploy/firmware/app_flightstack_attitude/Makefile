# Out-of-tree build of the Crazyflie firmware with the flightstack attitude
# controller (see README.md). Usage:
#
#   make                                  # build build/cf2.bin
#   make CRAZYFLIE_BASE=/path/to/crazyflie-firmware
#   make cload CLOAD_CMDS="-w radio://0/80/2M/E7E7E7E7E7"
#   make clean
#
# The firmware's tools/make/oot.mk does the work: it configures the firmware
# with app-config merged in and builds it with KBUILD_OUTPUT=build/, which
# makes Kbuild descend into this folder (Kbuild, then src/Kbuild).

# Paths are resolved from this file, not from the caller's working directory,
# so `make -C deploy/firmware/app_flightstack_attitude` works too.
APP_DIR := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))

# The firmware checkout: a sibling of the flightstack repository by default,
# or the CRAZYFLIE_BASE environment/command-line variable.
CRAZYFLIE_BASE ?= $(APP_DIR)/../../../../crazyflie-firmware
override CRAZYFLIE_BASE := $(abspath $(CRAZYFLIE_BASE))

OOT := $(APP_DIR)
OOT_CONFIG := $(APP_DIR)/app-config

ifeq ($(wildcard $(CRAZYFLIE_BASE)/tools/make/oot.mk),)
$(error No crazyflie-firmware checkout at $(CRAZYFLIE_BASE) (tools/make/oot.mk missing). Clone bitcraze/crazyflie-firmware (release 2026.04 or newer, with submodules) there, or run make CRAZYFLIE_BASE=/path/to/crazyflie-firmware)
endif

include $(CRAZYFLIE_BASE)/tools/make/oot.mk
