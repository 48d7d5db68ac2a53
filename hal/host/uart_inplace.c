/* SPDX-License-Identifier: MIT */
/* The in-place UART calls of the seam (hal_uart_tx_reserve/commit,
 * hal_uart_rx_attach/claim/compact) for host backends whose driver is a
 * byte stream (hal_uart_read/hal_uart_write): the stub and Linux HALs.
 * An MCU driver implements them natively (hal/stm32f4/src/uart.c). */
#include "uart_inplace.h"

#include <string.h>

/* The transmit queues: whole frames, contiguous, handed to hal_uart_write
 * once per reserve and commit. The Core's holds >= 2 x 513 bytes (TM-5),
 * the service link's one answer frame. */
#define UART_INPLACE_TXQ_CORE 1040u
#define UART_INPLACE_TXQ_SVC 72u
_Static_assert(UART_INPLACE_TXQ_SVC >= HAL_UART_SVC_TX_MIN, "one service answer frame");
static uint8_t s_q_core[UART_INPLACE_TXQ_CORE];
static uint8_t s_q_svc[UART_INPLACE_TXQ_SVC];
typedef struct {
    uint8_t *q;
    size_t size;
    size_t head, tail;
} txq_t;
static txq_t s_txq[2] = {{s_q_core, sizeof(s_q_core), 0, 0}, {s_q_svc, sizeof(s_q_svc), 0, 0}};

/* Zero-copy receive, emulated over hal_uart_read. */
typedef struct {
    uint8_t *buf;
    size_t cap, w;
} rxa_t;
static rxa_t s_rxa[2];

void uart_inplace_reset(void)
{
    for (unsigned i = 0; i < 2u; i++) {
        s_txq[i].head = 0;
        s_txq[i].tail = 0;
    }
    memset(s_rxa, 0, sizeof(s_rxa));
}

static txq_t *txq_of(hal_uart_id_t id)
{
    return (unsigned)id < 2u ? &s_txq[id] : NULL;
}

static void txq_flush(hal_uart_id_t id, txq_t *t)
{
    if (t->tail > t->head) {
        t->head += hal_uart_write(id, &t->q[t->head], t->tail - t->head);
    }
    if (t->head == t->tail) {
        t->head = 0;
        t->tail = 0;
    }
}

uint8_t *hal_uart_tx_reserve(hal_uart_id_t id, size_t n)
{
    txq_t *t = txq_of(id);
    if (t == NULL) {
        return NULL;
    }
    txq_flush(id, t);
    if (t->size - t->tail < n && t->head > 0u) {
        size_t keep = t->tail - t->head;
        memmove(t->q, &t->q[t->head], keep);
        t->head = 0;
        t->tail = keep;
    }
    return t->size - t->tail >= n ? &t->q[t->tail] : NULL;
}

void hal_uart_tx_commit(hal_uart_id_t id, size_t n)
{
    txq_t *t = txq_of(id);
    if (t == NULL || n == 0u) {
        return;
    }
    t->tail += n;
    txq_flush(id, t);
}

size_t uart_inplace_tx_queued(hal_uart_id_t id)
{
    const txq_t *t = txq_of(id);
    return t != NULL ? t->tail - t->head : 0u;
}

void hal_uart_rx_attach(hal_uart_id_t id, uint8_t *buf, size_t cap)
{
    if ((unsigned)id < 2u) {
        s_rxa[id].buf = buf;
        s_rxa[id].cap = buf != NULL ? cap : 0u;
        s_rxa[id].w = 0;
    }
}

size_t hal_uart_rx_claim(hal_uart_id_t id)
{
    if ((unsigned)id >= 2u) {
        return 0;
    }
    /* A byte stream may take part of a frame: what is left goes on from
     * here too, as the app claims on every pass (an MCU's interrupt drains
     * its queue by itself). */
    txq_flush(id, &s_txq[id]);
    rxa_t *r = &s_rxa[id];
    if (r->buf == NULL || r->w >= r->cap) {
        return 0;
    }
    size_t n = hal_uart_read(id, &r->buf[r->w], r->cap - r->w);
    r->w += n;
    return n;
}

void hal_uart_rx_compact(hal_uart_id_t id, size_t from)
{
    if ((unsigned)id >= 2u) {
        return;
    }
    rxa_t *r = &s_rxa[id];
    if (r->buf == NULL || from == 0u || from > r->w) {
        return;
    }
    memmove(r->buf, &r->buf[from], r->w - from);
    r->w -= from;
}
