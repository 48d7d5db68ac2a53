/* SPDX-License-Identifier: MIT */
/* In-process Core UART with fault injection: see uart_pipe.h. */
#include "uart_pipe.h"

#include <string.h>

#include "hal_linux/hal_linux.h"
#include "core_req.h"
#include "plant.h"
#include "proto/frame.h"

#define PIPE_TAG_START 0x01u /* first byte of a client frame */
#define PIPE_TAG_END 0x02u   /* last byte of a client frame */

static size_t fifo_put(pipe_fifo_t *f, const uint8_t *p, size_t n, uint8_t first_tag,
                       uint8_t last_tag)
{
    size_t k = 0;
    while (k < n && f->len < PIPE_CAP) {
        size_t at = (f->head + f->len) % PIPE_CAP;
        f->q[at] = p[k];
        f->tag[at] = (uint8_t)((k == 0u ? first_tag : 0u) | (k + 1u == n ? last_tag : 0u));
        f->len++;
        k++;
    }
    return k;
}

static bool fifo_get(pipe_fifo_t *f, uint8_t *b, uint8_t *tag)
{
    if (f->len == 0u) {
        return false;
    }
    *b = f->q[f->head];
    *tag = f->tag[f->head];
    f->head = (f->head + 1u) % PIPE_CAP;
    f->len--;
    return true;
}

static bool active(uint32_t until, uint32_t now)
{
    return (int32_t)(until - now) > 0;
}

/* The windows are compared wrap-safe, so an unset one must not count: the
 * clock may start anywhere (the soak starts it just before the u32 wrap). */
static bool dropping(const uart_pipe_t *w)
{
    return w->drop_set && active(w->drop_until, w->now_ms);
}

static bool noisy_now(const uart_pipe_t *w)
{
    return w->noise_set && active(w->noise_until, w->now_ms);
}

/* ---- the firmware's side: hal_uart_read / hal_uart_write ---- */

static size_t hook_rx(void *ctx, uint8_t *buf, size_t n)
{
    uart_pipe_t *w = ctx;
    size_t k = 0;
    uint8_t tag;
    while (k < n && fifo_get(&w->to_fw, &buf[k], &tag)) {
        k++;
    }
    return k;
}

static size_t hook_tx(void *ctx, const uint8_t *buf, size_t n)
{
    uart_pipe_t *w = ctx;
    return fifo_put(&w->to_cl_q, buf, n, 0u, 0u);
}

void pipe_init(uart_pipe_t *w, double bytes_per_ms, uint64_t *rng)
{
    memset(w, 0, sizeof(*w));
    w->bytes_per_ms = bytes_per_ms;
    w->rng = rng;
}

void pipe_attach(uart_pipe_t *w)
{
    if (w == NULL) {
        hal_linux_uart_set_hooks(NULL);
        return;
    }
    hal_linux_uart_hooks_t hooks = {w, hook_rx, hook_tx};
    hal_linux_uart_set_hooks(&hooks);
}

/* ---- client side ---- */

size_t pipe_send(uart_pipe_t *w, const uint8_t *frame, size_t n)
{
    if (w->closed) {
        return 0;
    }
    return fifo_put(&w->to_fw_q, frame, n, PIPE_TAG_START, PIPE_TAG_END);
}

size_t pipe_client_queued(const uart_pipe_t *w)
{
    return w->to_fw_q.len;
}

void pipe_client_flush(uart_pipe_t *w)
{
    w->cl_rx_len = 0;
}

static void rx_consume(uart_pipe_t *w, size_t n)
{
    memmove(w->cl_rx, w->cl_rx + n, w->cl_rx_len - n);
    memmove(w->cl_taint, w->cl_taint + n, w->cl_rx_len - n);
    w->cl_rx_len -= n;
}

bool pipe_take_frame(uart_pipe_t *w, pipe_frame_t *f)
{
    static uint8_t frame[PIPE_RX_CAP];
    while (w->cl_rx_len > 0u) {
        size_t total = 0;
        size_t hdr = 0;
        core_scan_t scan = core_frame_scan(w->cl_rx, w->cl_rx_len, &total, &hdr);
        if (scan == CORE_SCAN_MORE) {
            return false;
        }
        if (scan == CORE_SCAN_BAD) {
            rx_consume(w, 1u); /* resynchronise one byte on */
            continue;
        }
        bool tainted = false;
        for (size_t i = 0; i < total; i++) {
            tainted = tainted || w->cl_taint[i] != 0u;
        }
        memcpy(frame, w->cl_rx, total);
        rx_consume(w, total);
        f->status = frame[hdr];
        f->body = &frame[hdr + 1u];
        f->len = total - hdr - 2u; /* less the status byte and CHK */
        f->tainted = tainted;
        return true;
    }
    return false;
}

/* ---- the wire ---- */

static void fault_event(uart_pipe_t *w, pipe_dir_t d)
{
    w->last_fault_ms[d] = w->now_ms;
    w->any_fault[d] = true;
}

/* One byte across the wire in direction d: *keep false when it is lost,
 * *hit true when a fault touched it. */
static uint8_t wire_byte(uart_pipe_t *w, pipe_dir_t d, uint8_t b, bool *keep, bool *hit)
{
    *keep = true;
    *hit = false;
    if (dropping(w) || w->closed) {
        *keep = false;
        *hit = true;
        w->dropped_bytes++;
        return b;
    }
    if (noisy_now(w) && plant_rand(w->rng) < 0.3) {
        w->noise_bytes++;
        *hit = true;
        return (uint8_t)(plant_rand(w->rng) * 256.0);
    }
    if (w->drop_next[d] > 0u) {
        w->drop_next[d]--;
        *keep = false;
        *hit = true;
        w->dropped_bytes++;
        return b;
    }
    if (w->flip_next[d] > 0u) {
        w->flip_next[d]--;
        *hit = true;
        w->flipped_bytes++;
        return (uint8_t)(b ^ (1u << (unsigned)(plant_rand(w->rng) * 8.0)));
    }
    return b;
}

static void to_fw_step(uart_pipe_t *w)
{
    bool noisy = noisy_now(w);
    while (w->credit_fw >= 1.0) {
        uint8_t b;
        uint8_t tag = 0;
        bool hit = false;
        bool keep = true;
        if (noisy && plant_rand(w->rng) < 0.15) {
            b = (uint8_t)(plant_rand(w->rng) * 256.0); /* a burst byte */
            w->noise_bytes++;
            hit = true;
            if (w->frame_started) {
                w->fw_frame_hit = true; /* inside a frame in transit */
            }
        } else if (!fifo_get(&w->to_fw_q, &b, &tag)) {
            break;
        } else {
            b = wire_byte(w, PIPE_TO_FW, b, &keep, &hit);
        }
        if ((tag & PIPE_TAG_START) != 0u) {
            w->frame_started = true;
            w->frame_start_ms = w->now_ms;
            w->fw_frame_hit = w->any_fault[PIPE_TO_FW] &&
                              (uint32_t)(w->now_ms - w->last_fault_ms[PIPE_TO_FW]) <= PIPE_SETTLE_MS;
        }
        if (hit) {
            fault_event(w, PIPE_TO_FW);
            if (tag != 0u || w->frame_started) {
                w->fw_frame_hit = true;
            }
        }
        if ((tag & PIPE_TAG_END) != 0u) {
            if (!w->fw_frame_hit) {
                w->clean_frame_ms = w->now_ms;
                w->have_clean_frame = true;
            }
            w->frame_started = false;
        }
        w->credit_fw -= 1.0;
        if (keep) {
            (void)fifo_put(&w->to_fw, &b, 1u, 0u, 0u);
        }
    }
    if (w->credit_fw > 2.0) {
        w->credit_fw = 2.0; /* an idle line saves no time */
    }
}

static void to_client_step(uart_pipe_t *w)
{
    while (w->credit_cl >= 1.0) {
        uint8_t b;
        uint8_t tag;
        if (!fifo_get(&w->to_cl_q, &b, &tag)) {
            break;
        }
        bool keep;
        bool hit;
        b = wire_byte(w, PIPE_TO_CLIENT, b, &keep, &hit);
        if (hit) {
            fault_event(w, PIPE_TO_CLIENT);
        }
        if (!keep) {
            w->taint_next_cl = true;
        } else if (w->cl_rx_len < PIPE_RX_CAP) {
            w->cl_rx[w->cl_rx_len] = b;
            w->cl_taint[w->cl_rx_len] = (uint8_t)(hit || w->taint_next_cl);
            w->cl_rx_len++;
            w->taint_next_cl = false;
        }
        w->credit_cl -= 1.0;
    }
    if (w->credit_cl > 2.0) {
        w->credit_cl = 2.0;
    }
}

void pipe_step(uart_pipe_t *w, uint32_t now_ms)
{
    w->now_ms = now_ms;
    if (w->closed && !active(w->closed_until, now_ms)) {
        w->closed = false; /* the client has reopened the port */
    }
    if (w->closed || dropping(w) || noisy_now(w)) {
        fault_event(w, PIPE_TO_FW);
        fault_event(w, PIPE_TO_CLIENT);
    }
    w->credit_fw += w->bytes_per_ms;
    w->credit_cl += w->bytes_per_ms;
    to_fw_step(w);
    to_client_step(w);
}

/* ---- faults ---- */

void pipe_noise(uart_pipe_t *w, uint32_t now_ms, uint32_t dur_ms)
{
    w->noise_until = now_ms + dur_ms;
    w->noise_set = true;
}

void pipe_drop(uart_pipe_t *w, uint32_t now_ms, uint32_t dur_ms)
{
    w->drop_until = now_ms + dur_ms;
    w->drop_set = true;
}

void pipe_flip(uart_pipe_t *w, pipe_dir_t d, unsigned n)
{
    w->flip_next[d] += n;
}

void pipe_lose(uart_pipe_t *w, pipe_dir_t d, unsigned n)
{
    w->drop_next[d] += n;
}

void pipe_close(uart_pipe_t *w, uint32_t now_ms, uint32_t dur_ms)
{
    w->now_ms = now_ms;
    w->closed = true;
    w->closed_until = now_ms + dur_ms;
    w->closes++;
    w->to_fw_q.len = 0;
    w->cl_rx_len = 0;
    w->taint_next_cl = true;
    if (w->frame_started) {
        w->fw_frame_hit = true; /* the frame in transit is cut short */
        w->frame_started = false;
    }
    fault_event(w, PIPE_TO_FW);
    fault_event(w, PIPE_TO_CLIENT);
}

bool pipe_is_closed(const uart_pipe_t *w)
{
    return w->closed;
}

bool pipe_fault_since(const uart_pipe_t *w, uint32_t since_ms)
{
    for (int d = 0; d < 2; d++) {
        if (w->any_fault[d] && (int32_t)(w->last_fault_ms[d] - since_ms) >= 0) {
            return true;
        }
    }
    return w->closed || dropping(w) || noisy_now(w);
}
