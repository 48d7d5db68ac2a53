/* SPDX-License-Identifier: MIT */
/* The composition root: owns the core, reads the HAL once per cycle and
 * passes the values in (style.md §4). The only caller of the HAL. */
#ifndef SLAMBASE_APP_H
#define SLAMBASE_APP_H

#include "slambase/core.h"

#define APP_RX_CHUNK 64u          /* bytes drained from the UART per pass */
#define APP_WATCHDOG_MS 100u      /* MS-7 on an MCU */
#define APP_CHECKIN_MAX_MS 30u    /* MS-7: tasks must have run within 30 ms */

typedef struct {
    core_t core;
    uint8_t rx_pend[APP_RX_CHUNK];
    uint8_t pend_off;
    uint8_t pend_len;
    uint32_t next_tick_ms;
    uint32_t next_health_ms;
    uint32_t link_checkin_ms;
    uint32_t tick_checkin_ms;
    uint32_t tick_overruns;  /* control ticks that ran late by >= one period */
    uint32_t passes;
    core_inputs_t in;
    core_outputs_t out;
} app_t;

/* Starts the firmware: cfg NULL selects the built-in defaults. Starts the
 * hardware watchdog before the main loop (MS-7). */
void app_init(app_t *a, const settings_t *cfg, uint32_t watchdog_ms);

/* One pass of the cooperative main loop (architecture.md "Main loop"):
 * UART in, one request, UART out, the control tick when due, the health
 * evaluation when due, watchdog. Never blocks. */
void app_step(app_t *a);

#endif
