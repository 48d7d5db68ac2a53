/* SPDX-License-Identifier: MIT */
#include "slambase/bqueue.h"

#include <string.h>

void bq_init(bq_t *q, uint32_t expiry_ms)
{
    memset(q, 0, sizeof(*q));
    q->expiry_ms = expiry_ms;
}

static void remove_at(bq_t *q, uint8_t i)
{
    q->n--;
    memmove(&q->e[i], &q->e[i + 1u], (size_t)(q->n - i) * sizeof(q->e[0]));
}

static bool is_polled(const bq_t *q, uint8_t i)
{
    return q->polled_valid && i == 0u && q->e[0].code == q->polled_code &&
           q->e[0].posted_ms == q->polled_posted_ms;
}

/* Commands that CANCEL_ACTION withdraws (BQ-5). */
static bool cancellable(uint8_t code)
{
    return (code >= (uint8_t)MSG_BASECMD_MOVE_FORWARD && code <= (uint8_t)MSG_BASECMD_GO_HOME) ||
           code == (uint8_t)MSG_BASECMD_START_SWEEP || code == (uint8_t)MSG_BASECMD_SPOT_SWEEP;
}

sb_err_t bq_post(bq_t *q, uint8_t code, const uint8_t *data, size_t n, uint32_t now_ms)
{
    if (!msg_basecmd_known(code)) { /* MSG_BASECMD_RESERVED is not listed */
        return SB_ERR_RANGE;
    }
    if (code == (uint8_t)MSG_BASECMD_GET_AUXILIARY_ANCHOR) {
        /* (a valid report is never NULL and always fits q->anchor) */
        if (!msg_anchor_report_valid(data, n)) {
            return SB_ERR_LENGTH;
        }
        memcpy(q->anchor, data, n);
        q->anchor_len = (uint8_t)n; /* the newest report wins (BQ-3) */
    }
    bq_expire(q, now_ms);
    /* One pass over the queued, not yet polled entries, newest first:
     * BQ-5, CANCEL_ACTION withdraws every move/sweep; BQ-3, the oldest
     * entry with the same code is refreshed instead of a new one queued
     * (hit, q->n for none, follows it down as withdrawn entries go). */
    bool cancel = code == (uint8_t)MSG_BASECMD_CANCEL_ACTION;
    uint8_t hit = q->n;
    for (uint8_t i = q->n; i > 0u; i--) {
        uint8_t k = (uint8_t)(i - 1u);
        if (is_polled(q, k)) {
            continue;
        }
        if (cancel && cancellable(q->e[k].code)) {
            remove_at(q, k);
            hit--; /* every index above k moved down */
        } else if (q->e[k].code == code) {
            hit = k;
        }
    }
    if (hit < q->n) {
        q->e[hit].posted_ms = now_ms;
        return SB_OK;
    }
    if (q->n >= SB_BQ_SLOTS) {
        if (code != (uint8_t)MSG_BASECMD_CANCEL_ACTION) {
            q->dropped_full++;
            return SB_ERR_FULL;
        }
        q->n--; /* CANCEL_ACTION replaces the newest entry (BQ-5) */
    }
    q->e[q->n].code = code;
    q->e[q->n].posted_ms = now_ms;
    q->n++;
    return SB_OK;
}

void bq_expire(bq_t *q, uint32_t now_ms)
{
    for (uint8_t i = q->n; i > 0u; i--) {
        const bq_entry_t *e = &q->e[i - 1u];
        uint32_t limit = (e->code == (uint8_t)MSG_BASECMD_GET_AUXILIARY_ANCHOR) ? BQ_ANCHOR_EXPIRY_MS
                                                                                 : q->expiry_ms;
        if (sb_elapsed(now_ms, e->posted_ms, limit)) {
            remove_at(q, (uint8_t)(i - 1u));
            q->expired++;
        }
    }
}

bool bq_poll_view(bq_t *q, uint32_t now_ms, uint8_t *code, const uint8_t **data, size_t *len)
{
    static const uint8_t k_filler = 0x00u; /* BQ-10 */
    bq_expire(q, now_ms);
    if (q->n == 0u) {
        q->polled_valid = false;
        return false;
    }
    *code = q->e[0].code;
    if (*code == (uint8_t)MSG_BASECMD_GET_AUXILIARY_ANCHOR) {
        *data = q->anchor;
        *len = q->anchor_len;
    } else {
        *data = &k_filler;
        *len = 1u;
    }
    q->polled_valid = true;
    q->polled_code = q->e[0].code;
    q->polled_posted_ms = q->e[0].posted_ms;
    return true;
}

void bq_poll(bq_t *q, uint32_t now_ms, msg_poll_ans_t *out)
{
    uint8_t code = 0;
    const uint8_t *data = NULL;
    size_t len = 0;
    memset(out, 0, sizeof(*out));
    if (bq_poll_view(q, now_ms, &code, &data, &len)) {
        out->present = true;
        out->code = code;
        memcpy(out->data, data, len);
        out->data_len = (uint8_t)len;
    }
}

void bq_ack(bq_t *q, uint32_t now_ms)
{
    if (!q->polled_valid) {
        return; /* nothing polled since the last acknowledgement */
    }
    /* The polled entry was the head; entries only move towards the head,
     * and only an ack or an expiry removes a polled head (BQ-5 withdraws
     * none, a CANCEL_ACTION on a full queue replaces the newest entry),
     * an entry with the same code and time expiring with it: if the polled
     * entry is still queued, it is the head. */
    if (q->n != 0u && is_polled(q, 0u)) {
        remove_at(q, 0u);
    }
    q->polled_valid = false;
    q->release_active = true;
    q->release_until_ms = now_ms + BQ_NCMD_PULSE_MS;
}

bool bq_ncmd_low(const bq_t *q, uint32_t now_ms)
{
    if (q->n == 0u) {
        return false;
    }
    if (q->release_active && (int32_t)(q->release_until_ms - now_ms) > 0) {
        return false;
    }
    return true;
}
