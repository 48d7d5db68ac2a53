/* SPDX-License-Identifier: MIT */
/* Fuzz target: the deframer (proto/frame.h), with time advancing from the
 * input, fed by the firmware's input path: the bytes are received by the
 * stub HAL's Core UART driver (its 1,024 B ring) and taken into the
 * deframer's storage by the link module (slambase/link.h: compaction,
 * claim, commit), as app_step does every pass (tests/link_feed.h).
 *
 * Input: byte 0 selects T_byte = 2 + b0 % 99, (bit 7) a start time just
 * before the u32 wrap and (bit 6) a small storage of 138 bytes (the service
 * link's: frames of at most 69 bytes) instead of the full one. Then operations, one op byte each:
 *   0x00-0x7F  the next (op & 0x7F) + 1 bytes arrive at the driver, then a
 *              loop pass (link_in) at the current time
 *   0x80-0xBF  advance time by op & 0x3F ms, a loop pass
 *   0xC0-0xFF  bit 5 toggles "hold" (frames are left in their slots, so the
 *              storage fills and bytes wait in the driver), time +=
 *              (op & 0x1F) * 64 ms, a loop pass
 * After every op, completed frames are checked and popped (unless held) and
 * frame_rx_take_error is asked. At the end the line goes quiet and the
 * receiver must drain to HUNT with nothing pending and nothing left in the
 * driver.
 *
 * Invariants (abort on violation): the driver never takes more than sent,
 * and the input always makes progress once frames are popped (the driver's
 * ring empties into the storage); every completed frame is well-formed
 * (FLAG, LEN, CMD, XOR, raw_len, payload view) and a verbatim run of bytes
 * that were received; error codes are only 0x0010/0x0020/0x0040; counters
 * agree with what was seen. */
#include "fuzz_common.h"

#include "link_feed.h"
#include "proto/frame.h"

static lf_t g_lf;
static uint8_t g_rx_buf[FRAME_RX_BUF_SIZE];
static uint8_t g_fed[FZ_MAX_INPUT];
static size_t g_fed_len;
static uint32_t g_popped;
static uint32_t g_errors;
static uint32_t g_checked; /* frames (by arrival index) already checked */

static void check_frame(const frame_t *f)
{
    size_t hdr = 0;
    size_t len = 0;
    FZ_CHECK(f->flag == FRAME_FLAG_SHORT || f->flag == FRAME_FLAG_LONG);
    FZ_CHECK(f->raw_len <= FRAME_MAX_SIZE && f->raw_len <= g_lf.rx.frame_max);
    size_t total = fz_frame_at(f->raw, f->raw_len, &hdr, &len);
    FZ_CHECK(total == f->raw_len);
    FZ_CHECK(f->raw[0] == f->flag);
    FZ_CHECK(len == f->len);
    FZ_CHECK(f->cmd == f->raw[hdr]);
    FZ_CHECK(frame_payload(f) == &f->raw[hdr + 1u]);
    FZ_CHECK(frame_payload_len(f) == len - 1u);
    /* The frame is a run of consecutive fed bytes. */
    FZ_CHECK(fz_contains(g_fed, g_fed_len, f->raw, f->raw_len));
}

static void service(uint32_t now, bool hold)
{
    const frame_t *f;
    while ((f = frame_rx_peek(&g_lf.rx)) != NULL) {
        if (g_popped >= g_checked) {
            check_frame(f);
            g_checked = g_popped + 1u;
        }
        if (hold) {
            break;
        }
        frame_rx_pop(&g_lf.rx);
        g_popped++;
    }
    uint16_t code = frame_rx_take_error(&g_lf.rx, now);
    FZ_CHECK(code == 0u || code == FRAME_ERR_NOT_SYNC_PKT || code == FRAME_ERR_SIZE_OVERFLOW ||
             code == FRAME_ERR_CHECKSUM_FAIL);
    if (code != 0u) {
        g_errors++;
        FZ_CHECK(!frame_rx_busy(&g_lf.rx));
        FZ_CHECK(frame_rx_peek(&g_lf.rx) == NULL);
        FZ_CHECK(frame_rx_take_error(&g_lf.rx, now) == 0u); /* reporting clears it */
    }
    FZ_CHECK(g_lf.rx.stats.frames_accepted == g_popped + g_lf.rx.slot_count);
    FZ_CHECK(g_lf.rx.stats.errors_reported == g_errors);
    FZ_CHECK(g_lf.rx.slot_count <= FRAME_RX_SLOTS);
}

/* A loop pass: the link takes in what the driver holds (or polls). */
static void pass(uint32_t now)
{
    size_t waiting = lf_waiting();
    size_t taken = lf_pass(&g_lf, now);
    FZ_CHECK(taken <= waiting);
}

static void offer(const uint8_t *p, size_t n, uint32_t now, bool hold)
{
    size_t done = 0;
    /* Without hold every byte must get into the driver within a bounded
     * number of passes (budgeted re-examination: at most ~2 x 513 bytes
     * pending; the ring empties into the storage as frames are popped). */
    for (unsigned tries = 0;; tries++) {
        size_t taken = hal_stub_rx_inject(&p[done], n - done);
        FZ_CHECK(taken <= n - done);
        memcpy(&g_fed[g_fed_len], &p[done], taken);
        g_fed_len += taken;
        done += taken;
        pass(now);
        if (done == n) {
            break;
        }
        if (hold) {
            if (tries > 4u) {
                return; /* the rest is lost on the line (the ring is full) */
            }
            continue;
        }
        FZ_CHECK(tries < 2048u);
        service(now, false);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1u || size > FZ_MAX_INPUT) {
        return 0;
    }
    uint32_t tb = 2u + data[0] % 99u;
    uint32_t now = (data[0] & 0x80u) != 0u ? 0xFFFFF000u : 1000u;
    lf_open(&g_lf, g_rx_buf, (data[0] & 0x40u) != 0u ? 138u : sizeof(g_rx_buf), tb);
    FZ_CHECK(!frame_rx_busy(&g_lf.rx));
    g_fed_len = 0;
    g_popped = 0;
    g_errors = 0;
    g_checked = 0;
    bool hold = false;
    size_t i = 1;
    while (i < size) {
        uint8_t op = data[i++];
        if (op < 0x80u) {
            size_t n = (size_t)(op & 0x7Fu) + 1u;
            if (n > size - i) {
                n = size - i;
            }
            offer(&data[i], n, now, hold);
            i += n;
        } else if (op < 0xC0u) {
            now += (uint32_t)(op & 0x3Fu);
            pass(now);
        } else {
            if ((op & 0x20u) != 0u) {
                hold = !hold;
            }
            now += (uint32_t)(op & 0x1Fu) * 64u;
            pass(now);
        }
        service(now, hold);
    }
    /* The line goes quiet: everything drains, the receiver ends in HUNT. */
    for (unsigned k = 0; k < 1024u; k++) {
        now += tb;
        pass(now);
        service(now, false);
        if (!frame_rx_busy(&g_lf.rx) && g_lf.rx.pending_err == 0u && lf_waiting() == 0u) {
            break;
        }
    }
    FZ_CHECK(lf_waiting() == 0u);
    FZ_CHECK(!frame_rx_busy(&g_lf.rx));
    FZ_CHECK(frame_rx_peek(&g_lf.rx) == NULL);
    FZ_CHECK(g_lf.rx.pending_err == 0u);
    return 0;
}
