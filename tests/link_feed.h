/* SPDX-License-Identifier: MIT */
/* A deframer under test, fed by the one input path the firmware has: the
 * bytes are received by the stub HAL's Core UART driver (its ring), and
 * the link module takes them into the deframer's own storage, attached to
 * the driver (compaction, claim, commit: link_in), as app_step does every
 * pass. Used by the deframer's unit tests and fuzz targets, which then
 * test the receive code the firmware ships. */
#ifndef TESTS_LINK_FEED_H
#define TESTS_LINK_FEED_H

#include "hal_stub/hal_stub.h"
#include "proto/frame.h"
#include "slambase/link.h"

typedef struct {
    frame_rx_t rx;
    link_t link;
} lf_t;

/* Resets the stub HAL and opens a link on the Core UART with the
 * deframer on buf[0, cap) and T_byte = byte_timeout_ms. */
static inline void lf_open(lf_t *t, uint8_t *buf, size_t cap, uint32_t byte_timeout_ms)
{
    hal_stub_reset();
    frame_rx_init(&t->rx, buf, cap, byte_timeout_ms);
    link_open(&t->link, HAL_UART_CORE, &t->rx);
}

/* One loop pass at now_ms, the loop running steadily (no stall): the bytes
 * the driver holds go into the storage as far as it has room. Returns the
 * bytes taken in. */
static inline size_t lf_pass(lf_t *t, uint32_t now_ms)
{
    return link_in(&t->link, now_ms, now_ms);
}

/* n bytes arrive on the line before the pass at now_ms, which then runs.
 * Returns how many the driver received (fewer than n when its ring is
 * full: the rest never arrived). Of those, the storage takes what it has
 * room for; the others wait in the driver (lf_waiting) for later passes. */
static inline size_t lf_send(lf_t *t, const uint8_t *p, size_t n, uint32_t now_ms)
{
    size_t k = n != 0u ? hal_stub_rx_inject(p, n) : 0u;
    (void)lf_pass(t, now_ms);
    return k;
}

/* Bytes received and not yet in the deframer's storage. */
static inline size_t lf_waiting(void)
{
    return hal_stub_rx_pending();
}

#endif
