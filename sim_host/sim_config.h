/* SPDX-License-Identifier: MIT */
/* slambase-sim configuration: a human-editable INI file (inih) with the
 * keys and units of the configuration record (docs/configuration.md),
 * written into the NVM slots as a provisioned record before the firmware
 * boots. */
#ifndef SIM_CONFIG_H
#define SIM_CONFIG_H

#include <stdbool.h>

/* Provisions the NVM: with path, the file's settings (on top of the
 * defaults); without path, the built-in defaults unless unconfigured.
 * Returns 0, or prints a clear message to stderr and returns 1. */
int sim_config_provision(const char *path, bool unconfigured);

#endif
