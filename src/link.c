/* SPDX-License-Identifier: MIT */
/* One UART link: the deframer, its UART and the in-place handshake
 * between them (slambase/link.h). */
#include "slambase/link.h"

void link_open(link_t *l, hal_uart_id_t uart, frame_rx_t *rx)
{
    SB_ASSERT(l != NULL && rx != NULL);
    l->rx = rx;
    l->uart = uart;
    l->stalls = 0;
    hal_uart_rx_attach(uart, rx->buf, rx->cap);
}

size_t link_in(link_t *l, uint32_t now_ms, uint32_t prev_pass_ms)
{
    frame_rx_t *rx = l->rx;
    /* The driver appends behind the last byte it was given, so the
     * storage moves only here, between two claims, and the deframer's
     * views follow it. */
    if (rx->end != 0u) { /* (an empty storage never moves: skipped) */
        size_t from = frame_rx_compactable(rx);
        if (from != 0u) {
            hal_uart_rx_compact(l->uart, from);
            frame_rx_shifted(rx, from);
        }
    }
    size_t n = hal_uart_rx_claim(l->uart);
    if (n == 0u) {
        frame_rx_poll(rx, now_ms); /* an idle link costs next to nothing */
        return 0;
    }
    if (sb_elapsed(now_ms, prev_pass_ms, rx->byte_timeout_ms / 2u)) {
        /* The loop itself stalled: the bytes just read may have arrived
         * during the stall, which is no line gap (R4). */
        frame_rx_resume(rx, now_ms);
        l->stalls++;
    }
    frame_rx_commit(rx, n, now_ms);
    return n;
}
