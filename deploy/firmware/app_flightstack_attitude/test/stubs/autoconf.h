/*
 * Host stub of the firmware build's generated autoconf.h (Kconfig): the one
 * option the app's app-config sets that the glue reads. The real build
 * merges app-config into the firmware config (tools/make/oot.mk). Used by
 * build-check.sh.
 */
#ifndef __AUTOCONF_H__
#define __AUTOCONF_H__

#define CONFIG_CONTROLLER_OOT 1

#endif /* __AUTOCONF_H__ */
