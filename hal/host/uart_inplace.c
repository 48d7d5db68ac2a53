/* SPDX-License-Identifier: MIT */
/* The in-place Core UART calls of the seam (hal_uart_tx_reserve/commit,
 * hal_uart_rx_attach/claim/compact) for host backends whose driver is a
 * byte stream (hal_uart_read/hal_uart_write): the stub and Linux HALs.
 * An MCU driver implements them natively (hal/stm32f4/src/uart.c). */
#include "uart_inplace.h"

#include <string.h>

/* The Core UART's transmit queue: whole frames, contiguous, handed to
 * hal_uart_write once per reserve and commit (TM-5: >= 2 x 513 bytes). */
#define UART_INPLACE_TXQ_SIZE 1040u
static struct {
    uint8_t q[UART_INPLACE_TXQ_SIZE];
    size_t head, tail;
} s_txq;

/* Zero-copy receive for the Core UART, emulated over hal_uart_read. */
static struct {
    uint8_t *buf;
    size_t cap, w;
} s_rxa;

void uart_inplace_reset(void)
{
    memset(&s_txq, 0, sizeof(s_txq));
    memset(&s_rxa, 0, sizeof(s_rxa));
}

static void txq_flush(void)
{
    if (s_txq.tail > s_txq.head) {
        size_t w = hal_uart_write(HAL_UART_CORE, &s_txq.q[s_txq.head], s_txq.tail - s_txq.head);
        s_txq.head += w;
    }
    if (s_txq.head == s_txq.tail) {
        s_txq.head = 0;
        s_txq.tail = 0;
    }
}

uint8_t *hal_uart_tx_reserve(hal_uart_id_t id, size_t n)
{
    if (id != HAL_UART_CORE) {
        return NULL;
    }
    txq_flush();
    if (sizeof(s_txq.q) - s_txq.tail < n && s_txq.head > 0u) {
        size_t keep = s_txq.tail - s_txq.head;
        memmove(s_txq.q, &s_txq.q[s_txq.head], keep);
        s_txq.head = 0;
        s_txq.tail = keep;
    }
    return sizeof(s_txq.q) - s_txq.tail >= n ? &s_txq.q[s_txq.tail] : NULL;
}

void hal_uart_tx_commit(hal_uart_id_t id, size_t n)
{
    if (id != HAL_UART_CORE || n == 0u) {
        return;
    }
    s_txq.tail += n;
    txq_flush();
}

size_t uart_inplace_tx_queued(void)
{
    return s_txq.tail - s_txq.head;
}

void hal_uart_rx_attach(hal_uart_id_t id, uint8_t *buf, size_t cap)
{
    if (id == HAL_UART_CORE) {
        s_rxa.buf = buf;
        s_rxa.cap = buf != NULL ? cap : 0u;
        s_rxa.w = 0;
    }
}

size_t hal_uart_rx_claim(hal_uart_id_t id)
{
    if (id != HAL_UART_CORE || s_rxa.buf == NULL || s_rxa.w >= s_rxa.cap) {
        return 0;
    }
    size_t n = hal_uart_read(HAL_UART_CORE, &s_rxa.buf[s_rxa.w], s_rxa.cap - s_rxa.w);
    s_rxa.w += n;
    return n;
}

void hal_uart_rx_compact(hal_uart_id_t id, size_t from)
{
    if (id != HAL_UART_CORE || s_rxa.buf == NULL || from == 0u || from > s_rxa.w) {
        return;
    }
    memmove(s_rxa.buf, &s_rxa.buf[from], s_rxa.w - from);
    s_rxa.w -= from;
}
