/* SPDX-License-Identifier: MIT */
/* Link counters (LK-1). The TM-5 transmit queue is the UART driver's own
 * (hal_uart_tx_reserve/commit): answers are framed in place there. */
#ifndef SLAMBASE_LINK_STATS_H
#define SLAMBASE_LINK_STATS_H

#include "proto/frame.h"
#include "slambase/sb_config.h"

/* LK-1 counters kept by the core next to the deframer's own. */
typedef struct {
    uint32_t answers_sent;      /* ANS + ANS_RXERR + echoes queued */
    uint32_t error_frames_sent; /* link error frames (§4.4) */
    uint32_t app_errors_sent;   /* NOT_SUPPORT / BAD_CMD / OPERATION_FAIL */
    uint32_t looped_back;       /* CMD 0x02/0x03 received and discarded */
    uint32_t rx_overruns;       /* driver ring overruns (from the HAL) */
    uint32_t max_latency_ms;    /* request CHK byte taken in to its answer queued */
    uint32_t session_resets;    /* OD-8 new sessions */
} link_stats_t;

#endif
