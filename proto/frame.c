/* SPDX-License-Identifier: MIT */
#include "proto/frame.h"

#include <string.h>

#define SB_ERR_CODE_NAME(name, val) \
    case val:                       \
        return #name;

const char *frame_err_name(uint16_t code)
{
    switch (code) {
        SB_ERR_CODE_LIST(SB_ERR_CODE_NAME)
    default:
        return "?";
    }
}
#undef SB_ERR_CODE_NAME

static void stat_inc(uint32_t *c)
{
    if (*c != UINT32_MAX) {
        (*c)++;
    }
}

uint8_t frame_xor(const uint8_t *p, size_t n)
{
    uint8_t x = 0;
    for (size_t i = 0; i < n; i++) {
        x ^= p[i];
    }
    return x;
}

void frame_rx_init(frame_rx_t *rx, uint32_t byte_timeout_ms)
{
    SB_ASSERT(rx != NULL);
    memset(rx, 0, sizeof(*rx));
    rx->byte_timeout_ms = byte_timeout_ms;
    rx->need = 1u;
}

/* §4.4 rule 1: keep only the highest-priority code. The codes are ordered so
 * that the numerically larger one has the higher priority:
 * CHECKSUM_FAIL 0x40 > SIZE_OVERFLOW 0x20 > NOT_SYNC_PKT 0x10. */
static void record_error(frame_rx_t *rx, uint16_t code)
{
    if (code > rx->pending_err) {
        rx->pending_err = code;
    }
}

static void consume(frame_rx_t *rx, uint16_t n)
{
    rx->start = (uint16_t)(rx->start + n);
    if (rx->start >= rx->end) {
        rx->start = 0;
        rx->end = 0;
    }
    rx->need = 1u;
}

/* The candidate at start is rejected: return to HUNT at the byte after its
 * FLAG (R2, R3, R4) so that the following bytes are examined afresh. */
static void reject(frame_rx_t *rx, uint16_t code, uint32_t *counter)
{
    stat_inc(counter);
    record_error(rx, code);
    consume(rx, 1u);
}

/* Examines buffered bytes until it needs more input, the budget is spent, or
 * no frame slot is free. Work is bounded by rx->budget bytes examined. */
static void scan(frame_rx_t *rx)
{
    while (rx->start < rx->end) {
        if (rx->budget == 0u) {
            rx->rescan_pending = true;
            return;
        }
        const uint8_t *c = &rx->buf[rx->start];
        uint16_t avail = (uint16_t)(rx->end - rx->start);
        uint8_t flag = c[0];

        if (flag != FRAME_FLAG_SHORT && flag != FRAME_FLAG_LONG) {
            /* R1: not a frame start. */
            rx->budget--;
            stat_inc(&rx->stats.bytes_discarded);
            record_error(rx, FRAME_ERR_NOT_SYNC_PKT);
            consume(rx, 1u);
            continue;
        }
        uint16_t hdr = (flag == FRAME_FLAG_LONG) ? 3u : 2u;
        if (avail < hdr) {
            if (rx->idle) {
                reject(rx, FRAME_ERR_NOT_SYNC_PKT, &rx->stats.truncations); /* R4 */
                continue;
            }
            rx->need = hdr;
            break;
        }
        uint16_t len = c[1];
        if (flag == FRAME_FLAG_LONG) {
            len = (uint16_t)(len | ((uint16_t)c[2] << 8));
        }
        if (len == 0u || (flag == FRAME_FLAG_LONG && len > FRAME_LONG_LEN_MAX)) {
            rx->budget--;
            reject(rx, FRAME_ERR_SIZE_OVERFLOW, &rx->stats.size_overflows); /* R2 */
            continue;
        }
        uint16_t total = (uint16_t)(len + hdr + 1u);
        if (avail < total) {
            if (rx->idle) {
                reject(rx, FRAME_ERR_NOT_SYNC_PKT, &rx->stats.truncations); /* R4 */
                continue;
            }
            rx->need = total;
            break;
        }
        if (rx->slot_count >= FRAME_RX_SLOTS) {
            /* No free slot: keep the bytes, stop taking input (back-pressure). */
            rx->rescan_pending = true;
            return;
        }
        rx->budget = (rx->budget > total) ? (uint16_t)(rx->budget - total) : 0u;
        if (frame_xor(c, (size_t)total - 1u) != c[total - 1u]) {
            reject(rx, FRAME_ERR_CHECKSUM_FAIL, &rx->stats.checksum_fails); /* R3 */
            continue;
        }
        /* R5: accepted. */
        uint8_t idx = (uint8_t)((rx->slot_head + rx->slot_count) % FRAME_RX_SLOTS);
        frame_t *f = &rx->slot[idx];
        memcpy(f->raw, c, total);
        f->raw_len = total;
        f->rx_ms = rx->last_rx_ms;
        f->len = len;
        f->flag = flag;
        f->cmd = c[hdr];
        rx->slot_count++;
        stat_inc(&rx->stats.frames_accepted);
        if (rx->pending_err != 0u) {
            /* §4.4 rule 2: cancelled, counted, not reported. */
            rx->pending_err = 0;
            stat_inc(&rx->stats.errors_cancelled);
        }
        consume(rx, total);
    }
    rx->rescan_pending = false;
}

static void check_gap(frame_rx_t *rx, uint32_t now_ms)
{
    if (rx->start != rx->end && !rx->idle && rx->have_rx &&
        sb_elapsed(now_ms, rx->last_rx_ms, rx->byte_timeout_ms)) {
        /* R4: the line went quiet inside a candidate. */
        rx->idle = true;
        rx->rescan_pending = true;
    }
}

void frame_rx_poll(frame_rx_t *rx, uint32_t now_ms)
{
    rx->budget = FRAME_RX_BUDGET;
    check_gap(rx, now_ms);
    if (rx->rescan_pending) {
        scan(rx);
    }
}

size_t frame_rx_feed(frame_rx_t *rx, const uint8_t *data, size_t n, uint32_t now_ms)
{
    size_t taken = 0;
    rx->budget = FRAME_RX_BUDGET;
    /* The byte that ends a gap is processed after the re-examination (R4). */
    check_gap(rx, now_ms);
    if (rx->rescan_pending) {
        scan(rx);
    }
    while (taken < n && !rx->rescan_pending) {
        if (rx->end >= sizeof(rx->buf)) {
            /* Only the current candidate (< FRAME_MAX_SIZE bytes) is buffered
             * here: move it to the front. */
            uint16_t keep = (uint16_t)(rx->end - rx->start);
            memmove(rx->buf, &rx->buf[rx->start], keep);
            rx->start = 0;
            rx->end = keep;
        }
        rx->buf[rx->end++] = data[taken++];
        rx->last_rx_ms = now_ms;
        rx->have_rx = true;
        rx->idle = false;
        if ((uint16_t)(rx->end - rx->start) >= rx->need) {
            scan(rx);
        }
    }
    return taken;
}

void frame_rx_resume(frame_rx_t *rx, uint32_t now_ms)
{
    if (rx->start != rx->end && !rx->idle) {
        rx->last_rx_ms = now_ms;
    }
}

const frame_t *frame_rx_peek(const frame_rx_t *rx)
{
    return rx->slot_count > 0u ? &rx->slot[rx->slot_head] : NULL;
}

void frame_rx_pop(frame_rx_t *rx)
{
    if (rx->slot_count > 0u) {
        rx->slot_head = (uint8_t)((rx->slot_head + 1u) % FRAME_RX_SLOTS);
        rx->slot_count--;
        if (rx->rescan_pending) {
            /* A frame was waiting for this slot. */
            rx->budget = FRAME_RX_BUDGET;
            scan(rx);
        }
    }
}

uint16_t frame_rx_take_error(frame_rx_t *rx, uint32_t now_ms)
{
    if (rx->pending_err == 0u || rx->start != rx->end || rx->rescan_pending ||
        rx->slot_count != 0u || !sb_elapsed(now_ms, rx->last_rx_ms, rx->byte_timeout_ms)) {
        return 0;
    }
    uint16_t code = rx->pending_err;
    rx->pending_err = 0;
    stat_inc(&rx->stats.errors_reported);
    return code;
}

bool frame_rx_busy(const frame_rx_t *rx)
{
    return rx->start != rx->end || rx->rescan_pending;
}

size_t frame_finish_answer(uint8_t *out, size_t cap, uint8_t status, size_t body_len)
{
    if (out == NULL || body_len > FRAME_ANS_BODY_MAX || cap < body_len + FRAME_ANS_OVERHEAD) {
        return 0;
    }
    size_t len = body_len + 1u;
    out[0] = FRAME_FLAG_LONG;
    out[1] = (uint8_t)(len & 0xFFu);
    out[2] = (uint8_t)(len >> 8);
    out[3] = status;
    out[4u + body_len] = frame_xor(out, 4u + body_len);
    return body_len + FRAME_ANS_OVERHEAD;
}

size_t frame_encode_answer(uint8_t *out, size_t cap, uint8_t status, const uint8_t *body,
                           size_t body_len)
{
    if (out == NULL || body_len > FRAME_ANS_BODY_MAX || cap < body_len + FRAME_ANS_OVERHEAD ||
        (body == NULL && body_len != 0u)) {
        return 0;
    }
    if (body_len != 0u) {
        memmove(&out[4], body, body_len);
    }
    return frame_finish_answer(out, cap, status, body_len);
}

size_t frame_encode_error(uint8_t *out, size_t cap, uint16_t code)
{
    uint8_t body[2] = {(uint8_t)(code & 0xFFu), (uint8_t)(code >> 8)};
    return frame_encode_answer(out, cap, FRAME_CMD_ANS_RXERR, body, sizeof(body));
}

size_t frame_encode(uint8_t *out, size_t cap, bool long_form, uint8_t cmd, const uint8_t *payload,
                    size_t payload_len)
{
    size_t hdr = long_form ? 3u : 2u;
    size_t max_len = long_form ? FRAME_LONG_LEN_MAX : FRAME_SHORT_LEN_MAX;
    size_t len = payload_len + 1u;
    if (out == NULL || len > max_len || cap < len + hdr + 1u ||
        (payload == NULL && payload_len != 0u)) {
        return 0;
    }
    out[0] = long_form ? FRAME_FLAG_LONG : FRAME_FLAG_SHORT;
    out[1] = (uint8_t)(len & 0xFFu);
    if (long_form) {
        out[2] = (uint8_t)(len >> 8);
    }
    out[hdr] = cmd;
    if (payload_len != 0u) {
        memmove(&out[hdr + 1u], payload, payload_len);
    }
    out[hdr + len] = frame_xor(out, hdr + len);
    return hdr + len + 1u;
}
