/* SPDX-License-Identifier: MIT */
/* Soak (docs/simulator.md "Soak"): HOURS of robot time in simulated time,
 * a Core-like request mix through the in-process UART (uart_pipe) into the
 * real firmware, random link faults and plant events, and at the end the
 * invariant checks with a summary. Host code. */
#ifndef SIM_SOAK_H
#define SIM_SOAK_H

#include <stdint.h>

#include "plant.h"
#include "slambase/app.h"

/* Runs the soak (app_init is called inside, on the plant). Prints the
 * summary, one line per invariant check, and last "N passed, M failed".
 * Returns 0 when every check passed, 1 otherwise. */
int soak_run(app_t *app, plant_t *plant, double hours, uint64_t seed);

#endif
