/* SPDX-License-Identifier: MIT */
/* Base-command queue for POLL_BASE_CMD (behaviour.md §8, BQ-1..BQ-10). */
#ifndef SLAMBASE_BQUEUE_H
#define SLAMBASE_BQUEUE_H

#include "proto/msg.h"
#include "slambase/sb_config.h"

#define BQ_ANCHOR_EXPIRY_MS 1000u /* BQ-4 for 0xB0 */
#define BQ_NCMD_PULSE_MS 5u       /* BQ-7 */

typedef struct {
    uint8_t code;
    uint32_t posted_ms;
} bq_entry_t;

typedef struct {
    bq_entry_t e[SB_BQ_SLOTS]; /* e[0] is the oldest */
    uint8_t n;
    bool polled_valid;        /* BQ-8: head remembered as polled */
    uint8_t polled_code;
    uint32_t polled_posted_ms;
    uint8_t anchor[MSG_BASECMD_DATA_MAX]; /* newest 0xB0 data (BQ-3) */
    uint8_t anchor_len;
    uint32_t expiry_ms;
    uint32_t release_until_ms; /* nCMD released until then after an ack */
    bool release_active;
    uint32_t dropped_full;     /* BQ-6 */
    uint32_t expired;
} bq_t;

void bq_init(bq_t *q, uint32_t expiry_ms);

/* Posts a base command (BQ-2..BQ-6). data is used for 0xB0 only (Flag +
 * AnchorInfo[n]). SB_ERR_RANGE for 0xFF or unknown codes, SB_ERR_LENGTH for
 * a bad 0xB0 payload, SB_ERR_FULL when dropped on a full queue. */
SB_NODISCARD sb_err_t bq_post(bq_t *q, uint8_t code, const uint8_t *data, size_t n,
                              uint32_t now_ms);

/* Drops entries past their expiry (BQ-4). */
void bq_expire(bq_t *q, uint32_t now_ms);

/* POLL_BASE_CMD: fills out with the head (present=false when empty) and
 * remembers it as polled (BQ-8). */
void bq_poll(bq_t *q, uint32_t now_ms, msg_poll_ans_t *out);
/* The same without a copy: false when the queue is empty, else the head's
 * code and its data (*len bytes at *data, held by q until the next post or
 * poll), and the head is remembered as polled (BQ-8). */
bool bq_poll_view(bq_t *q, uint32_t now_ms, uint8_t *code, const uint8_t **data, size_t *len);

/* POLL_BASE_ANS_CMD: removes the polled entry if still queued (BQ-8) and
 * starts the nCMD release pulse (BQ-7). */
void bq_ack(bq_t *q, uint32_t now_ms);

/* BQ-7: true when nCMD must be driven low. */
bool bq_ncmd_low(const bq_t *q, uint32_t now_ms);

static inline uint8_t bq_count(const bq_t *q)
{
    return q->n;
}

#endif
