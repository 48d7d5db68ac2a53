/* SPDX-License-Identifier: MIT */
/* Fuzz target: the whole firmware step (src/app.c over hal/stub).
 *
 * Input: byte 0 is the configuration: bit 0 compat.legacy_lengths, bits 1-2
 * link.byte_timeout_ms (20, 2, 100, 50), bit 7 start time just before the
 * u32 wrap. Then operations, one op byte each:
 *   0x00-0x7F  inject the next (op & 0x7F) + 1 bytes (hal_stub_rx_inject),
 *              then app_step until no completed frame waits (bounded)
 *   0x80-0xBF  advance time by op & 0x3F ms, one app_step
 *   0xC0-0xFF  bit 5 toggles "UART busy" (hal_stub_tx_busy: nothing is
 *              transmitted, the transmit queue fills), then
 *              ((op & 7) + 1) x (advance 10/30/100/1000 ms by bits 3-4,
 *              app_step)
 * At the end the line goes quiet: time runs on in 5 ms steps until a step
 * has nothing to do (everything read, no partial frame, nothing sent), then
 * jumps to 125 ms (> T_byte) in one step that must stay idle too (else the
 * 5 ms steps resume), so that everything is read and answered.
 *
 * Invariants checked after every app_step (abort on violation):
 *  T1 every transmitted frame is a well-formed long frame (0x50, LEN,
 *     status 0x02/0x03, XOR) or a verbatim echo of a SYNC/ECHO request, i.e.
 *     a frame with CMD 0x00/0x01 that occurs in the injected bytes;
 *  T2 no answer body > 507 bytes;
 *  T3 ANS_RXERR bodies are exactly one of 0x0010 0x0020 0x0040 0x8000
 *     0x8001 0x8002;
 *  T4 answers (ANS + app errors + echoes) <= accepted requests, and
 *     answers + link error frames <= accepted requests + link error frames
 *     reported by the deframer; at the end: every accepted request answered
 *     exactly once, and the firmware's answers_sent matches what was seen;
 *  T5 the motion watchdog (core.motion.last_cmd_ms / have_cmd) changes only
 *     in a step that dispatched a well-formed 0xF8 0x40 (>= 16 argument
 *     bytes) or 0xF8 0x41 (>= 12) request, whose answer in that step (UART
 *     not busy) is an empty ANS (0x40) or a dead-reckoning ANS (0x41); and
 *     never more often
 *     than such frames occur in the injected bytes. */
#include "fuzz_common.h"

#include "hal_stub/hal_stub.h"
#include "slambase/app.h"

#define INJECTED_MAX (FZ_MAX_INPUT + 64u)
#define TX_ACC_MAX (2u * HAL_STUB_TX_BUF)
/* quiet line at the end of an input: longer than the largest T_byte */
#define QUIET_MS 125u

static app_t g_app;
static uint8_t g_inj[INJECTED_MAX];
static size_t g_inj_len;
static uint8_t g_tx[TX_ACC_MAX];
static size_t g_tx_len; /* bytes accumulated, not yet parsed */
static bool g_legacy;
static bool g_tx_busy;

static struct {
    uint32_t answers;     /* ANS and application ANS_RXERR */
    uint32_t link_errors; /* ANS_RXERR 0x0010/0x0020/0x0040 */
    uint32_t echoes;
    uint32_t wd_feeds;
    /* shape of the last frame parsed in the current step */
    uint32_t step_frames;
    uint8_t step_status;
    size_t step_body_len;
} g;

static uint32_t dispatched(void)
{
    const frame_rx_t *rx = &g_app.core.rx;
    return rx->stats.frames_accepted - rx->slot_count;
}

static uint32_t requests_accepted(void)
{
    return dispatched() - g_app.core.link.looped_back;
}

static bool is_motion_request(const uint8_t *raw, size_t len_total)
{
    size_t hdr = 0;
    size_t len = 0;
    if (fz_frame_at(raw, len_total, &hdr, &len) != len_total) {
        return false;
    }
    const uint8_t *pl = &raw[hdr];
    if (pl[0] != 0xF8u || len < 2u) {
        return false;
    }
    size_t args = len - 2u;
    return (pl[1] == 0x40u && args >= 16u) || (pl[1] == 0x41u && args >= 12u);
}

/* Well-formed motion request frames anywhere in the injected bytes. */
static uint32_t motion_frames_injected(void)
{
    uint32_t count = 0;
    for (size_t i = 0; i < g_inj_len; i++) {
        size_t hdr = 0;
        size_t len = 0;
        size_t t = fz_frame_at(&g_inj[i], g_inj_len - i, &hdr, &len);
        if (t != 0u && is_motion_request(&g_inj[i], t)) {
            count++;
        }
    }
    return count;
}

static void parse_tx(void)
{
    size_t pos = 0;
    while (pos < g_tx_len) {
        const uint8_t *p = &g_tx[pos];
        size_t avail = g_tx_len - pos;
        FZ_CHECK(p[0] == 0x50u || p[0] == 0x10u); /* T1 */
        size_t hdr = p[0] == 0x50u ? 3u : 2u;
        if (avail < hdr) {
            break;
        }
        size_t len = p[1];
        if (hdr == 3u) {
            len |= (size_t)p[2] << 8;
        }
        FZ_CHECK(len >= 1u && len <= 509u);
        size_t total = hdr + len + 1u;
        if (avail < total) {
            break;
        }
        FZ_CHECK(fz_xor(p, total - 1u) == p[total - 1u]); /* T1 */
        uint8_t cmd = p[hdr];
        if (hdr == 3u && (cmd == 0x02u || cmd == 0x03u)) {
            size_t body = len - 1u;
            FZ_CHECK(body <= 507u); /* T2 */
            if (cmd == 0x03u) {
                FZ_CHECK(body == 2u); /* T3 */
                uint16_t code = (uint16_t)(p[4] | (p[5] << 8));
                bool link = code == 0x0010u || code == 0x0020u || code == 0x0040u;
                bool app = code == 0x8000u || code == 0x8001u || code == 0x8002u;
                FZ_CHECK(link || app);
                if (link) {
                    g.link_errors++;
                } else {
                    g.answers++;
                }
            } else {
                g.answers++;
            }
            g.step_status = cmd;
            g.step_body_len = body;
        } else {
            /* T1: verbatim echo of a SYNC/ECHO request that was sent. */
            FZ_CHECK(cmd == 0x00u || cmd == 0x01u);
            FZ_CHECK(fz_contains(g_inj, g_inj_len, p, total));
            g.echoes++;
            g.step_status = cmd;
            g.step_body_len = 0;
        }
        g.step_frames++;
        pos += total;
    }
    memmove(g_tx, &g_tx[pos], g_tx_len - pos);
    g_tx_len -= pos;
}

static void drain(void)
{
    for (;;) {
        size_t room = sizeof(g_tx) - g_tx_len;
        FZ_CHECK(room > 0u);
        size_t n = hal_stub_tx_drain(&g_tx[g_tx_len], room);
        g_tx_len += n;
        if (n == 0u) {
            break;
        }
    }
    parse_tx();
}

static void step(void)
{
    const motion_t *m = &g_app.core.motion;
    uint32_t last0 = m->last_cmd_ms;
    bool have0 = m->have_cmd;
    uint32_t disp0 = dispatched();
    /* frames are views into the deframer's storage: keep the bytes */
    static uint8_t head_raw[FRAME_MAX_SIZE];
    static size_t head_len;
    const frame_t *h = frame_rx_peek(&g_app.core.rx);
    bool have_head = h != NULL;
    if (have_head) {
        memcpy(head_raw, h->raw, h->raw_len);
        head_len = h->raw_len;
    }
    g.step_frames = 0;

    app_step(&g_app);
    drain();

    /* T4 */
    uint32_t acc = requests_accepted();
    FZ_CHECK(g.answers + g.echoes <= acc);
    FZ_CHECK(g.answers + g.echoes + g.link_errors <= acc + g_app.core.rx.stats.errors_reported);
    FZ_CHECK(g.link_errors <= g_app.core.rx.stats.errors_reported);

    /* T5 */
    if (m->last_cmd_ms != last0 || (!have0 && m->have_cmd)) {
        g.wd_feeds++;
        FZ_CHECK(dispatched() == disp0 + 1u);
        if (have_head) {
            FZ_CHECK(is_motion_request(head_raw, head_len));
        }
        if (!g_tx_busy) { /* the answer went out in this step */
            FZ_CHECK(g.step_frames >= 1u && g.step_status == 0x02u);
            FZ_CHECK(g.step_body_len == 0u ||
                     g.step_body_len == (g_legacy ? MSG_DR_ANS_LEGACY_LEN : MSG_DR_ANS_LEN));
        }
        FZ_CHECK(g.wd_feeds <= motion_frames_injected());
    }
}

static void inject(const uint8_t *p, size_t n)
{
    size_t done = 0;
    for (unsigned tries = 0; done < n; tries++) {
        size_t k = hal_stub_rx_inject(&p[done], n - done);
        memcpy(&g_inj[g_inj_len], &p[done], k);
        g_inj_len += k;
        done += k;
        if (done < n) {
            FZ_CHECK(tries < 4096u); /* the firmware must keep reading */
            step();
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1u || size > FZ_MAX_INPUT) {
        return 0;
    }
    static const uint32_t k_tbyte[4] = {20u, 2u, 100u, 50u};
    uint8_t conf = data[0];
    hal_stub_reset();
    hal_stub_time_set((conf & 0x80u) != 0u ? 0xFFFFF000u : 1000u);
    static settings_t cfg;
    settings_defaults(&cfg);
    g_legacy = (conf & 0x01u) != 0u;
    cfg.legacy_lengths = g_legacy;
    cfg.byte_timeout_ms = k_tbyte[(conf >> 1) & 3u];
    memset(&g, 0, sizeof(g));
    g_tx_busy = false;
    g_inj_len = 0;
    g_tx_len = 0;
    app_init(&g_app, &cfg, APP_WATCHDOG_MS);
    drain();
    FZ_CHECK(g.step_frames == 0u); /* nothing is sent unasked */

    size_t i = 1;
    while (i < size) {
        uint8_t op = data[i++];
        if (op < 0x80u) {
            size_t n = (size_t)(op & 0x7Fu) + 1u;
            if (n > size - i) {
                n = size - i;
            }
            inject(&data[i], n);
            i += n;
            step();
            for (unsigned k = 0; k < 8u && frame_rx_peek(&g_app.core.rx) != NULL; k++) {
                step();
            }
        } else if (op < 0xC0u) {
            hal_stub_time_advance((uint32_t)(op & 0x3Fu));
            step();
        } else {
            static const uint32_t k_adv[4] = {10u, 30u, 100u, 1000u};
            if ((op & 0x20u) != 0u) {
                g_tx_busy = !g_tx_busy;
                hal_stub_tx_busy(g_tx_busy);
            }
            unsigned reps = (unsigned)(op & 0x07u) + 1u;
            for (unsigned k = 0; k < reps; k++) {
                hal_stub_time_advance(k_adv[(op >> 3) & 3u]);
                step();
            }
        }
    }
    /* Quiet line: everything pending is read, answered and sent. */
    g_tx_busy = false;
    hal_stub_tx_busy(false);
    uint32_t quiet_ms = 0;
    for (unsigned k = 0; k < 2000u && quiet_ms < QUIET_MS; k++) {
        uint32_t sent = g.answers + g.echoes + g.link_errors;
        uint32_t adv = quiet_ms == 0u ? 5u : QUIET_MS - quiet_ms;
        hal_stub_time_advance(adv);
        step();
        bool idle = sent == g.answers + g.echoes + g.link_errors &&
                    app_core_rx_drained(&g_app) && !frame_rx_busy(&g_app.core.rx) &&
                    frame_rx_peek(&g_app.core.rx) == NULL;
        quiet_ms = idle ? quiet_ms + adv : 0u;
    }
    FZ_CHECK(g_tx_len == 0u);                 /* no partial frame left */
    FZ_CHECK(frame_rx_peek(&g_app.core.rx) == NULL);
    FZ_CHECK(g.answers + g.echoes == requests_accepted());
    FZ_CHECK(g.link_errors == g_app.core.rx.stats.errors_reported);
    FZ_CHECK(g_app.core.link.answers_sent == g.answers + g.echoes + g.link_errors);
    return 0;
}
