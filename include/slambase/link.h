/* SPDX-License-Identifier: MIT */
/* Transmit queue (TM-5) and link counters (LK-1). */
#ifndef SLAMBASE_LINK_H
#define SLAMBASE_LINK_H

#include "proto/frame.h"
#include "slambase/sb_config.h"

/* Linear byte queue holding whole frames; compacted when space runs out, so
 * that every frame is contiguous. */
typedef struct {
    uint8_t buf[SB_TXQ_SIZE];
    uint16_t head; /* first byte not yet handed to the driver */
    uint16_t tail; /* one past the last queued byte */
} txq_t;

void txq_init(txq_t *q);
/* Contiguous room for n bytes at the tail, or NULL. */
uint8_t *txq_reserve(txq_t *q, size_t n);
/* Appends n bytes written into the reserved room. */
void txq_commit(txq_t *q, size_t n);
/* Bytes waiting; *p points at the first one. */
size_t txq_peek(const txq_t *q, const uint8_t **p);
void txq_consume(txq_t *q, size_t n);
size_t txq_pending(const txq_t *q);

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
