/* SPDX-License-Identifier: MIT */
/* One UART link of the firmware (the Core link, the service link): its
 * deframer, the UART it is bound to, and the in-place receive handshake
 * between the two. Part of the composition root (sb_app, next to app.c):
 * the only code besides app.c that calls the HAL, and the only code that
 * calls the UART's receive functions.
 *
 * The driver appends received bytes straight to the deframer's storage
 * (hal_uart_rx_attach): one buffer is the receive ring and the frame
 * buffers (TM-4, protocol §4.1), and frames are parsed where they land.
 * Each pass, link_in moves what the deframer no longer needs out of the
 * storage (frame_rx_compactable -> hal_uart_rx_compact -> frame_rx_shifted),
 * claims the bytes appended since the last pass and hands them to the
 * deframer. Calling context: the main loop only. */
#ifndef SLAMBASE_LINK_H
#define SLAMBASE_LINK_H

#include "hal/hal.h"
#include "proto/frame.h"

typedef struct {
    /* The link's deframer. Its state lives where its frames are read (the
     * Core link's in core_t, which core_service, the LK-2 evaluation and
     * the DIAG counters read; the service link's in app_t); the link is
     * the only code that feeds it. */
    frame_rx_t *rx;
    hal_uart_id_t uart;
    uint32_t stalls; /* passes whose bytes came >= T_byte/2 after the
                        previous pass (a stalled host loop, see link_in) */
} link_t;

/* Binds the initialised deframer rx (frame_rx_init, on its storage) to
 * the UART uart: from now on the driver appends received bytes to rx's
 * storage. rx must outlive the link; opening again restarts the storage
 * at its front (after frame_rx_init, as at a service restart). */
void link_open(link_t *l, hal_uart_id_t uart, frame_rx_t *rx);

/* One pass of input at now_ms: compacts the storage when the deframer
 * says so, claims the bytes the driver appended and gives them to the
 * deframer, or else advances its inter-byte timeout and any pending
 * re-examination (frame_rx_poll). prev_pass_ms is the time of the
 * previous loop pass: bytes read T_byte/2 or more after it may have
 * arrived at any time during the stall (a busy Linux host), which is no
 * line gap (R4): the inter-byte timer restarts (frame_rx_resume) and the
 * pass is counted in stalls. Returns the bytes taken in. Never blocks;
 * bounded by FRAME_RX_BUDGET bytes examined plus the bytes claimed. */
size_t link_in(link_t *l, uint32_t now_ms, uint32_t prev_pass_ms);

/* True when no received byte waits to be examined (the loop may sleep
 * until the next interrupt). */
static inline bool link_drained(const link_t *l)
{
    return !l->rx->rescan_pending;
}

/* The link's transmit queue (hal_uart_tx_reserve/commit): contiguous room
 * for n bytes, or NULL when the queue has not that much free now; then
 * queues n (<= the reserved n) bytes written there. */
static inline uint8_t *link_tx_reserve(const link_t *l, size_t n)
{
    return hal_uart_tx_reserve(l->uart, n);
}
static inline void link_tx_commit(const link_t *l, size_t n)
{
    hal_uart_tx_commit(l->uart, n);
}

/* Bytes the driver lost because the storage was full. */
static inline uint32_t link_rx_overruns(const link_t *l)
{
    return hal_uart_rx_overruns(l->uart);
}

#endif
