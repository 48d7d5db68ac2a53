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

/* x ^ XOR of n bytes. Byte by byte: frames are short, and a word loop
 * costs more flash than the few instructions per frame it saves. */
static uint8_t xor_more(const uint8_t *p, size_t n, uint8_t x)
{
    for (; n > 0u; n--) {
        x ^= *p++;
    }
    return x;
}

uint8_t frame_xor(const uint8_t *p, size_t n)
{
    return xor_more(p, n, 0u);
}

void frame_rx_init(frame_rx_t *rx, uint8_t *buf, size_t cap, uint32_t byte_timeout_ms)
{
    SB_ASSERT(rx != NULL && buf != NULL);
    SB_ASSERT(cap >= FRAME_RX_STORAGE_MIN && cap <= UINT16_MAX);
    memset(rx, 0, sizeof(*rx));
    rx->buf = buf;
    rx->cap = (uint16_t)cap;
    rx->frame_max = (uint16_t)SB_MIN(cap / 2u, (size_t)FRAME_MAX_SIZE);
    rx->len_max = (uint16_t)(rx->frame_max - 4u);
    rx->byte_timeout_ms = byte_timeout_ms;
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

/* A rejected byte or candidate (R1-R4): counted, its code recorded. */
static void reject(frame_rx_t *rx, uint32_t *counter, uint16_t code)
{
    stat_inc(counter);
    record_error(rx, code);
}

/* First byte still needed: the oldest completed frame, else the candidate. */
static SB_HOT_INLINE uint16_t held_from(const frame_rx_t *rx)
{
    return rx->slot_count != 0u ? (uint16_t)(rx->slot[rx->slot_head].raw - rx->buf) : rx->cand;
}

void frame_rx_shifted(frame_rx_t *rx, size_t from_n)
{
    SB_ASSERT(from_n <= held_from(rx));
    uint16_t from = (uint16_t)from_n;
    /* The held bytes moved from buf[from] to the front: follow them. */
    for (unsigned k = 0; k < rx->slot_count; k++) {
        rx->slot[(rx->slot_head + k) & (FRAME_RX_SLOTS - 1u)].raw -= from;
    }
    rx->idle_end = (uint16_t)(rx->idle_end - from); /* (read only while idle) */
    rx->cand = (uint16_t)(rx->cand - from);
    rx->pos = (uint16_t)(rx->pos - from);
    rx->end = (uint16_t)(rx->end - from);
}

/* R5: the frame at buf[cand, cand + total), its header hdr bytes long, is
 * accepted where it lies. */
static SB_HOT_INLINE void accept(frame_rx_t *rx, unsigned cand, unsigned total, unsigned hdr)
{
    const uint8_t *c = &rx->buf[cand];
    frame_t *f = &rx->slot[(rx->slot_head + rx->slot_count) & (FRAME_RX_SLOTS - 1u)];
    f->raw = c;
    f->raw_len = (uint16_t)total;
    f->flag = c[0];
    f->len = (uint16_t)(total - hdr - 1u);
    f->cmd = c[hdr];
    f->rx_ms = rx->last_rx_ms;
    rx->slot_count++;
    if (rx->stats.frames_accepted != UINT32_MAX) { /* stat_inc, inline here */
        rx->stats.frames_accepted++;
    }
    if (rx->pending_err != 0u) {
        /* §4.4 rule 2: cancelled, counted, not reported. */
        rx->pending_err = 0;
        stat_inc(&rx->stats.errors_cancelled);
    }
}

/* LEN of a candidate whose header is buffered at c, or 0 when invalid (R2):
 * above len_max, the link's limit (FRAME_LONG_LEN_MAX with full storage). */
static SB_HOT_INLINE uint16_t cand_len(const uint8_t *c, uint16_t len_max)
{
    uint16_t len = c[1];
    if (c[0] == FRAME_FLAG_LONG) {
        len = (uint16_t)(len | ((uint16_t)c[2] << 8));
    }
    return len <= len_max ? len : 0u;
}

/* The state machine of §4.2 over buf[pos, lim): HUNT, LENGTH, BODY, CHECK
 * with a running XOR, so every byte is examined once unless a candidate is
 * rejected, when examination restarts at the byte after its FLAG (R2-R4).
 * LENGTH and BODY take the bytes they still need in one pass, cut where
 * the bytes, the budget or the line (R4) end, exactly as byte by byte.
 * Stops at lim, when the budget is spent, or when a complete candidate finds
 * no free slot (back-pressure: its bytes stay where they are). */
static void scan(frame_rx_t *rx, uint16_t lim)
{
    /* Offsets in unsigned (all stay below cap <= UINT16_MAX), so they take
     * no 16-bit truncation. */
    const uint8_t *b = rx->buf;
    unsigned pos = rx->pos;
    unsigned cand = rx->cand;
    unsigned total = rx->total;
    uint32_t budget = rx->budget;
    uint8_t x = rx->x;
    bool pending = false;
    rx->blocked = false;
    for (;;) {
        uint32_t *counter;
        uint16_t code = FRAME_ERR_NOT_SYNC_PKT;
        if (rx->idle && cand >= rx->idle_end) {
            rx->idle = false; /* examination has passed the gap */
        }
        if (rx->idle && pos == rx->idle_end) {
            /* R4: the line went quiet inside this candidate. */
            counter = &rx->stats.truncations;
        } else {
            if (pos >= lim) {
                break;
            }
            if (budget == 0u) {
                pending = true;
                break;
            }
            if (cand == pos) {
                /* HUNT */
                uint8_t f = b[pos];
                if (f != FRAME_FLAG_SHORT && f != FRAME_FLAG_LONG) {
                    /* R1: not a frame start. */
                    budget--;
                    counter = &rx->stats.bytes_discarded;
                    goto rejected;
                }
                x = 0; /* the FLAG is taken with LENGTH below */
            }
            unsigned hdr = b[cand] == FRAME_FLAG_LONG ? 3u : 2u;
            /* Bytes examinable now: up to lim, the gap (R4), the budget. */
            unsigned cut = lim;
            if (rx->idle && rx->idle_end < cut) {
                cut = rx->idle_end;
            }
            if (cut - pos > budget) {
                cut = pos + budget;
            }
            /* LENGTH until the header is in, then BODY until CHK. */
            unsigned stop = cand + (total != 0u ? total - 1u : hdr);
            if (total == 0u && stop <= cut) {
                /* The header can be taken in full: LEN is checked now. */
                unsigned len = cand_len(&b[cand], rx->len_max);
                if (len == 0u) {
                    /* R2, once the header is examined */
                    budget -= stop - pos;
                    counter = &rx->stats.size_overflows;
                    code = FRAME_ERR_SIZE_OVERFLOW;
                    goto rejected;
                }
                total = len + hdr + 1u;
                stop = cand + total - 1u;
            }
            if (stop > cut) {
                stop = cut;
            }
            budget -= stop - pos;
            x = xor_more(&b[pos], (size_t)(stop - pos), x);
            pos = stop;
            if (total == 0u || pos == cut) {
                continue; /* header or body cut short: see the loop head */
            }
            /* CHECK: pos is the CHK byte of the candidate at cand. */
            if (rx->slot_count >= FRAME_RX_SLOTS) {
                rx->blocked = true;
                pending = true;
                break;
            }
            budget--;
            if (x == b[pos]) {
                accept(rx, cand, total, hdr);
                pos++;
                cand = pos;
                total = 0;
                continue;
            }
            /* R3 */
            counter = &rx->stats.checksum_fails;
            code = FRAME_ERR_CHECKSUM_FAIL;
        }
    rejected:
        reject(rx, counter, code);
        pos = cand + 1u;
        cand = pos;
        total = 0;
    }
    rx->pos = (uint16_t)pos;
    rx->cand = (uint16_t)cand;
    rx->total = (uint16_t)total;
    rx->x = x;
    rx->budget = (uint16_t)budget;
    rx->rescan_pending = pending;
}

_Static_assert((FRAME_RX_SLOTS & (FRAME_RX_SLOTS - 1u)) == 0u, "power of two");

static SB_HOT_INLINE void check_gap(frame_rx_t *rx, uint32_t now_ms)
{
    /* A complete candidate waiting for a slot is no open frame. */
    if (rx->cand != rx->end && !rx->idle && rx->have_rx && !rx->blocked &&
        sb_elapsed(now_ms, rx->last_rx_ms, rx->byte_timeout_ms)) {
        /* R4: the line went quiet inside a candidate. */
        rx->idle = true;
        rx->idle_end = rx->end;
        rx->rescan_pending = true;
    }
}

/* The gap check and any re-examination of what is held: every poll, and
 * before new bytes (the byte that ends a gap is processed after the
 * re-examination, R4). */
void frame_rx_poll_work(frame_rx_t *rx, uint32_t now_ms)
{
    rx->budget = FRAME_RX_BUDGET;
    check_gap(rx, now_ms);
    if (rx->rescan_pending) {
        scan(rx, rx->end);
    }
}

static SB_HOT_INLINE void took_input(frame_rx_t *rx, uint32_t now_ms)
{
    rx->last_rx_ms = now_ms;
    rx->have_rx = true;
}

void frame_rx_commit(frame_rx_t *rx, size_t n, uint32_t now_ms)
{
    SB_ASSERT(n <= (size_t)(rx->cap - rx->end));
    /* The gap check and any re-examination see the storage without the new
     * bytes (R4: the byte that ends a gap is processed afterwards). */
    rx->budget = FRAME_RX_BUDGET;
    frame_rx_poll(rx, now_ms);
    if (n != 0u) {
        rx->end = (uint16_t)(rx->end + n);
        took_input(rx, now_ms);
        if (!rx->rescan_pending) {
            scan(rx, rx->end);
        }
    }
}

void frame_rx_resume(frame_rx_t *rx, uint32_t now_ms)
{
    if (rx->cand != rx->end && !rx->idle) {
        rx->last_rx_ms = now_ms;
    }
}

void frame_rx_pop(frame_rx_t *rx)
{
    if (rx->slot_count == 0u) {
        return;
    }
    rx->slot_head = (uint8_t)((rx->slot_head + 1u) & (FRAME_RX_SLOTS - 1u));
    rx->slot_count--;
    if (rx->rescan_pending) {
        /* A frame was waiting for this slot. */
        rx->budget = FRAME_RX_BUDGET;
        scan(rx, rx->end);
    }
}

uint16_t frame_rx_take_error(frame_rx_t *rx, uint32_t now_ms)
{
    if (rx->pending_err == 0u || rx->cand != rx->end || rx->rescan_pending ||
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
    return rx->cand != rx->end || rx->rescan_pending;
}

/* The room for a long answer of body_len bytes at out (§5). */
static bool answer_fits(const uint8_t *out, size_t cap, size_t body_len)
{
    return out != NULL && body_len <= FRAME_ANS_BODY_MAX && cap >= body_len + FRAME_ANS_OVERHEAD;
}

/* FLAG, LEN, status and CHK around the body at out[4] (room checked). */
static size_t finish_answer(uint8_t *out, uint8_t status, size_t body_len,
                                           uint8_t body_xor)
{
    size_t len = body_len + 1u;
    out[0] = FRAME_FLAG_LONG;
    out[1] = (uint8_t)(len & 0xFFu);
    out[2] = (uint8_t)(len >> 8);
    out[3] = status;
    out[4u + body_len] = (uint8_t)(FRAME_FLAG_LONG ^ out[1] ^ out[2] ^ status ^ body_xor);
    return body_len + FRAME_ANS_OVERHEAD;
}

size_t frame_finish_answer_xor(uint8_t *out, size_t cap, uint8_t status, size_t body_len,
                               uint8_t body_xor)
{
    return answer_fits(out, cap, body_len) ? finish_answer(out, status, body_len, body_xor) : 0u;
}

size_t frame_finish_answer(uint8_t *out, size_t cap, uint8_t status, size_t body_len)
{
    if (!answer_fits(out, cap, body_len)) {
        return 0;
    }
    return finish_answer(out, status, body_len, frame_xor(&out[4], body_len));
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
    if (out == NULL || cap < 2u + FRAME_ANS_OVERHEAD) {
        return 0;
    }
    out[4] = (uint8_t)(code & 0xFFu);
    out[5] = (uint8_t)(code >> 8);
    return frame_finish_answer(out, cap, FRAME_CMD_ANS_RXERR, 2u);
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
