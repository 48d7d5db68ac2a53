/* SPDX-License-Identifier: MIT */
#include "slambase/link.h"

#include <string.h>

void txq_init(txq_t *q)
{
    memset(q, 0, sizeof(*q));
}

uint8_t *txq_reserve(txq_t *q, size_t n)
{
    if (q->head != q->tail && sizeof(q->buf) - q->tail >= n) {
        return &q->buf[q->tail]; /* the usual case */
    }
    if (q->head == q->tail) {
        q->head = 0;
        q->tail = 0;
    }
    if (sizeof(q->buf) - q->tail < n && q->head > 0u) {
        size_t keep = (size_t)(q->tail - q->head);
        memmove(q->buf, &q->buf[q->head], keep);
        q->head = 0;
        q->tail = (uint16_t)keep;
    }
    if (sizeof(q->buf) - q->tail < n) {
        return NULL;
    }
    return &q->buf[q->tail];
}

void txq_commit(txq_t *q, size_t n)
{
    SB_ASSERT(n <= sizeof(q->buf) - q->tail);
    q->tail = (uint16_t)(q->tail + n);
}

size_t txq_peek(const txq_t *q, const uint8_t **p)
{
    *p = &q->buf[q->head];
    return (size_t)(q->tail - q->head);
}

void txq_consume(txq_t *q, size_t n)
{
    size_t avail = (size_t)(q->tail - q->head);
    q->head = (uint16_t)(q->head + SB_MIN(n, avail));
    if (q->head == q->tail) {
        q->head = 0;
        q->tail = 0;
    }
}

size_t txq_pending(const txq_t *q)
{
    return (size_t)(q->tail - q->head);
}
