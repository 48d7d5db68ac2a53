/* SPDX-License-Identifier: MIT */
/* Drives the whole firmware (app + stub HAL) from tests. */
#ifndef TESTS_FW_UTIL_H
#define TESTS_FW_UTIL_H

#include "hal_stub/hal_stub.h"
#include "proto/frame.h"
#include "slambase/app.h"

#include <string.h>

static app_t g_fw;

/* Boots with a copy of cfg, or with the built-in defaults as a provisioned
 * configuration when cfg is NULL (the NVM path has its own tests). */
static settings_t g_fw_cfg; /* the app reads its settings in place */

static inline void fw_boot(const settings_t *cfg)
{
    settings_defaults(&g_fw_cfg);
    if (cfg != NULL) {
        memcpy(&g_fw_cfg, cfg, sizeof(g_fw_cfg));
        settings_rebase_blob(&g_fw_cfg, cfg, &g_fw_cfg); /* the copy keeps cfg's blob */
    }
    hal_stub_reset();
    hal_stub_time_set(5000u);
    app_init(&g_fw, &g_fw_cfg, 100u);
}

/* Runs the main loop for ms milliseconds, 4 passes per ms. */
static inline void fw_run(uint32_t ms)
{
    for (uint32_t t = 0; t < ms; t++) {
        hal_stub_time_advance(1u);
        for (int k = 0; k < 4; k++) {
            app_step(&g_fw);
        }
    }
}

/* Injects bytes and lets the loop run a few passes without advancing time. */
static inline void fw_send(const uint8_t *b, size_t n)
{
    size_t off = 0;
    while (off < n) {
        off += hal_stub_rx_inject(&b[off], n - off);
        for (int k = 0; k < 16; k++) {
            app_step(&g_fw);
        }
    }
    for (int k = 0; k < 16; k++) {
        app_step(&g_fw);
    }
}

static inline size_t fw_recv(uint8_t *out, size_t cap)
{
    return hal_stub_tx_drain(out, cap);
}

/* Sends a request, runs 30 ms, returns the bytes transmitted. */
static inline size_t fw_xfer(const uint8_t *b, size_t n, uint8_t *out, size_t cap)
{
    fw_send(b, n);
    fw_run(30u);
    return fw_recv(out, cap);
}

/* A service request (long frame) through HAL_UART_SERVICE; runs 5 ms and
 * returns the service answer bytes. */
static inline size_t fw_svc(uint8_t cmd, const void *payload, size_t n, uint8_t *ans, size_t cap)
{
    uint8_t req[600];
    size_t len = frame_encode(req, sizeof(req), true, cmd, payload, n);
    if (len == 0u) {
        return 0; /* the caller's assertion on the answer fails */
    }
    hal_stub_svc_inject(req, len);
    fw_run(5u);
    return hal_stub_svc_drain(ans, cap);
}

#define FW_HEX(...) ((const uint8_t[]){__VA_ARGS__}), sizeof((const uint8_t[]){__VA_ARGS__})

#endif
