/* SPDX-License-Identifier: MIT */
/* Receiver rules R1-R5 and the error reporting of protocol.md §4.4, driven
 * through the stub HAL and the whole firmware, plus deframer unit cases
 * (fed as the firmware feeds it: the stub driver and the link module).
 * Expected bytes come from frames.tsv rows (copied here by id) or §3/§4. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "fw_util.h"
#include "link_feed.h"
#include "proto/frame.h"
#include "proto/msg.h"
#include "slambase/service.h"

static const uint8_t E1[] = {0x50, 0x02, 0x00, 0xF8, 0x30, 0x9A};         /* GET_BASE_STATUS */
static const uint8_t ERR_0010[] = {0x50, 0x03, 0x00, 0x03, 0x10, 0x00, 0x40};
static const uint8_t ERR_0020[] = {0x50, 0x03, 0x00, 0x03, 0x20, 0x00, 0x70};
static const uint8_t ERR_0040[] = {0x50, 0x03, 0x00, 0x03, 0x40, 0x00, 0x10};

static int boot(void **state)
{
    (void)state;
    fw_boot(NULL);
    return 0;
}

static bool is_status_answer(const uint8_t *p, size_t n)
{
    return n == 7u && p[0] == 0x50 && p[1] == 0x03 && p[2] == 0x00 && p[3] == 0x02 &&
           frame_xor(p, 7u) == 0u;
}

static void test_R1_garbage_reported_once_after_idle(void **state)
{
    (void)state;
    uint8_t out[64];
    fw_send(FW_HEX(0xF8, 0x30));
    fw_run(19u);
    assert_int_equal(fw_recv(out, sizeof(out)), 0); /* not before T_byte */
    fw_run(5u);
    size_t n = fw_recv(out, sizeof(out));
    assert_int_equal(n, sizeof(ERR_0010));
    assert_memory_equal(out, ERR_0010, n);
    fw_run(100u);
    assert_int_equal(fw_recv(out, sizeof(out)), 0); /* exactly one */
}

static void test_R1_continuous_garbage_one_error_after_stream(void **state)
{
    (void)state;
    uint8_t out[64];
    for (int i = 0; i < 40; i++) { /* a byte every 5 ms for 200 ms */
        uint8_t b = (uint8_t)(0x20 + i);
        fw_send(&b, 1u);
        fw_run(5u);
        assert_int_equal(fw_recv(out, sizeof(out)), 0); /* §4.4 rule 4 */
    }
    fw_run(25u);
    size_t n = fw_recv(out, sizeof(out));
    assert_int_equal(n, sizeof(ERR_0010));
    assert_memory_equal(out, ERR_0010, n);
}

static void test_R2_zero_length_short_and_long(void **state)
{
    (void)state;
    uint8_t out[64];
    size_t n = fw_xfer(FW_HEX(0x10, 0x00, 0x10), out, sizeof(out));
    assert_int_equal(n, sizeof(ERR_0020));
    assert_memory_equal(out, ERR_0020, n);
    n = fw_xfer(FW_HEX(0x50, 0x00, 0x00, 0x50), out, sizeof(out)); /* X_ZEROLEN */
    assert_int_equal(n, sizeof(ERR_0020));
    assert_memory_equal(out, ERR_0020, n);
}

static void test_R2_oversize_reexamines_length_bytes(void **state)
{
    (void)state;
    uint8_t out[64];
    /* LEN 510 is rejected; the frame hidden behind the FLAG is then found
     * and answered, and the pending error is cancelled (§4.4 rule 2). */
    size_t n = fw_xfer(FW_HEX(0x50, 0xFE, 0x01, 0x50, 0x02, 0x00, 0xF8, 0x30, 0x9A), out, sizeof(out));
    assert_true(is_status_answer(out, n));
    assert_int_equal(g_fw.core.rx.stats.size_overflows, 1);
    assert_int_equal(g_fw.core.rx.stats.errors_cancelled, 1);
}

static void test_R3_bad_checksum_then_next_request_answered(void **state)
{
    (void)state;
    uint8_t out[64];
    size_t n = fw_xfer(FW_HEX(0x50, 0x02, 0x00, 0xF8, 0x30, 0x9B), out, sizeof(out)); /* X_BADCHK */
    assert_int_equal(n, sizeof(ERR_0040));
    assert_memory_equal(out, ERR_0040, n);
    n = fw_xfer(E1, sizeof(E1), out, sizeof(out));
    assert_true(is_status_answer(out, n));
}

static void test_R3_request_inside_rejected_candidate_is_found(void **state)
{
    (void)state;
    uint8_t out[64];
    /* A stray 0x10 claims LEN 7 and swallows the request; its CHK fails and
     * re-examination from the byte after it finds E1. */
    size_t n = fw_xfer(FW_HEX(0x10, 0x07, 0x50, 0x02, 0x00, 0xF8, 0x30, 0x9A, 0x00, 0x00), out,
                       sizeof(out));
    assert_true(n >= 7u);
    assert_true(is_status_answer(out, 7u));
    assert_int_equal(g_fw.core.rx.stats.checksum_fails, 1);
}

static void test_R4_truncated_frame_reported_then_next_answered(void **state)
{
    (void)state;
    uint8_t out[64];
    size_t n = fw_xfer(FW_HEX(0x50, 0x03, 0x00, 0xF8, 0x10), out, sizeof(out)); /* X_TRUNC */
    assert_int_equal(n, sizeof(ERR_0010));
    assert_memory_equal(out, ERR_0010, n);
    /* Two truncations: the candidate at 0x50, then the trailing 0x10 (a
     * short FLAG) found during re-examination. */
    assert_int_equal(g_fw.core.rx.stats.truncations, 2);
    n = fw_xfer(E1, sizeof(E1), out, sizeof(out));
    assert_true(is_status_answer(out, n));
}

static void test_R4_inter_byte_gap_below_timeout_keeps_frame(void **state)
{
    (void)state;
    uint8_t out[64];
    for (size_t i = 0; i < sizeof(E1); i++) {
        fw_send(&E1[i], 1u);
        if (i + 1u < sizeof(E1)) {
            fw_run(18u); /* under T_byte = 20 ms */
        }
    }
    size_t n = fw_recv(out, sizeof(out));
    assert_true(is_status_answer(out, n));
}

static void test_R4_dropped_byte_costs_one_timeout(void **state)
{
    (void)state;
    uint8_t out[64];
    hal_stub_rx_drop(3u); /* the CMD byte of the next request is lost */
    size_t n = fw_xfer(E1, sizeof(E1), out, sizeof(out));
    assert_int_equal(n, sizeof(ERR_0010));
    assert_memory_equal(out, ERR_0010, n);
    n = fw_xfer(E1, sizeof(E1), out, sizeof(out));
    assert_true(is_status_answer(out, n));
}

static void test_R4_gap_inside_frame_then_new_request(void **state)
{
    (void)state;
    uint8_t out[64];
    fw_send(E1, 3u);
    fw_run(25u); /* truncation, reported once idle */
    fw_send(E1, sizeof(E1));
    fw_run(30u);
    size_t n = fw_recv(out, sizeof(out));
    assert_int_equal(n, 14u);
    assert_memory_equal(out, ERR_0010, 7u);
    assert_true(is_status_answer(&out[7], 7u));
}

static void test_R4_host_stall_is_not_a_line_gap(void **state)
{
    (void)state;
    uint8_t out[64];
    fw_send(E1, 3u);
    /* The loop did not run for 30 ms (a stalled Linux process) while the
     * rest of the frame arrived: it is read on the next pass, no gap. */
    hal_stub_rx_inject(&E1[3], 3u);
    hal_stub_time_advance(30u);
    fw_run(30u);
    size_t n = fw_recv(out, sizeof(out));
    assert_true(is_status_answer(out, n));
    assert_int_equal(g_fw.core.rx.stats.truncations, 0);
    assert_int_equal(g_fw.core_link.stalls, 1);
}

/* The same on the service link: a request split by a 30 ms loop stall
 * (the second half read on the next pass) is answered, not truncated.
 * Without the stall the 30 ms gap is a line gap: SERVICE answers an error. */
static void test_R4_host_stall_on_the_service_link(void **state)
{
    (void)state;
    uint8_t req[16];
    uint8_t ans[80];
    size_t len = frame_encode(req, sizeof(req), true, SVC_CMD_ECHO, (const uint8_t *)"abcd", 4u);
    assert_int_equal(len, 9u); /* 50, u16 length 5, cmd, 4 bytes, xor */
    assert_int_equal(hal_stub_svc_inject(req, 3u), 3u);
    fw_run(2u);
    assert_int_equal(hal_stub_svc_inject(&req[3], len - 3u), len - 3u);
    hal_stub_time_advance(30u); /* the loop did not run meanwhile */
    fw_run(5u);
    size_t n = hal_stub_svc_drain(ans, sizeof(ans));
    assert_int_equal(n, len); /* ECHO: the request frame comes back as it was */
    assert_memory_equal(ans, req, len);
    assert_int_equal(g_fw.svc_rx.stats.truncations, 0);
    /* control: the loop runs through the same 30 ms gap, so it is a line gap */
    assert_int_equal(hal_stub_svc_inject(req, 3u), 3u);
    fw_run(30u);
    assert_int_equal(hal_stub_svc_inject(&req[3], len - 3u), len - 3u);
    fw_run(30u);
    (void)hal_stub_svc_drain(ans, sizeof(ans));
    assert_true(g_fw.svc_rx.stats.truncations >= 1u); /* (the tail may count once more) */
}

static void test_R5_flipped_bit_is_checksum_fail(void **state)
{
    (void)state;
    uint8_t out[64];
    hal_stub_rx_flip(4u, 0x01u);
    size_t n = fw_xfer(E1, sizeof(E1), out, sizeof(out));
    assert_int_equal(n, sizeof(ERR_0040));
    assert_memory_equal(out, ERR_0040, n);
}

static void test_4_4_priority_checksum_over_others(void **state)
{
    (void)state;
    uint8_t out[64];
    /* garbage (NOT_SYNC), a zero-length frame (SIZE), a bad checksum: one
     * report, the highest-priority code. */
    size_t n = fw_xfer(FW_HEX(0x01, 0x02, 0x10, 0x00, 0x50, 0x02, 0x00, 0xF8, 0x30, 0x9B, 0x77),
                       out, sizeof(out));
    assert_int_equal(n, sizeof(ERR_0040));
    assert_memory_equal(out, ERR_0040, n);
}

static void test_3_looped_back_status_frame_discarded(void **state)
{
    (void)state;
    uint8_t out[64];
    size_t n = fw_xfer(FW_HEX(0x50, 0x01, 0x00, 0x02, 0x53), out, sizeof(out)); /* E11 */
    assert_int_equal(n, 0);
    n = fw_xfer(FW_HEX(0x50, 0x03, 0x00, 0x03, 0x40, 0x00, 0x10), out, sizeof(out)); /* ERR_0040 */
    assert_int_equal(n, 0);
    assert_int_equal(g_fw.core.link.looped_back, 2);
    assert_false(g_fw.core.motion.link_armed); /* no liveness refresh (MS-4) */
}

static void test_4_5_back_to_back_requests_answered_in_order(void **state)
{
    (void)state;
    uint8_t out[4096];
    uint8_t burst[600];
    size_t k = 0;
    static const uint8_t bump[] = {0x50, 0x02, 0x00, 0xF8, 0x33, 0x99}; /* E16 */
    for (int i = 0; i < 50; i++) {
        const uint8_t *r = (i % 2 == 0) ? E1 : bump;
        memcpy(&burst[k], r, 6u);
        k += 6u;
    }
    size_t n = fw_xfer(burst, k, out, sizeof(out));
    assert_int_equal(n, 25u * 7u + 25u * 9u);
    size_t off = 0;
    for (int i = 0; i < 50; i++) {
        size_t len = (i % 2 == 0) ? 7u : 9u;
        assert_int_equal(out[off + 1u], len - 4u);
        assert_int_equal(frame_xor(&out[off], len), 0);
        off += len;
    }
}

static void test_LK_1_max_latency_counts_a_held_request(void **state)
{
    (void)state;
    uint8_t out[64];
    (void)fw_xfer(E1, sizeof(E1), out, sizeof(out));
    assert_int_equal(g_fw.core.link.max_latency_ms, 0); /* answered in the same pass */
    /* A full transmit queue holds the next request back for 40 ms. */
    hal_stub_tx_busy(true);
    for (int i = 0; i < 200; i++) {
        fw_send(E1, sizeof(E1));
    }
    fw_run(40u);
    hal_stub_tx_busy(false);
    fw_run(50u);
    assert_true(g_fw.core.link.max_latency_ms >= 40u);
    (void)fw_recv(out, sizeof(out));
}

static void test_TM_5_tx_busy_loses_nothing(void **state)
{
    (void)state;
    uint8_t out[4096];
    hal_stub_tx_busy(true);
    for (int i = 0; i < 10; i++) {
        fw_send(E1, sizeof(E1));
    }
    fw_run(50u);
    assert_int_equal(fw_recv(out, sizeof(out)), 0);
    hal_stub_tx_busy(false);
    hal_stub_tx_limit(3u); /* a slow driver taking 3 bytes per call */
    fw_run(100u);
    size_t n = fw_recv(out, sizeof(out));
    assert_int_equal(n, 70u);
    for (int i = 0; i < 10; i++) {
        assert_true(is_status_answer(&out[i * 7], 7u));
    }
}

/* ---- deframer unit cases ----
 * The deframer is fed as in the firmware (tests/link_feed.h): bytes are
 * received by the stub driver, and the link module takes them into the
 * deframer's storage each pass. */

static lf_t g_lf;

static void test_deframer_limits_and_counters(void **state)
{
    (void)state;
    static uint8_t rx_buf[FRAME_RX_BUF_SIZE];
    lf_open(&g_lf, rx_buf, sizeof(rx_buf), 20u);
    frame_rx_t *rx = &g_lf.rx;
    /* Short frame with LEN 255 (largest) is accepted. */
    uint8_t f[260];
    size_t n = frame_encode(f, sizeof(f), false, 0x01, (const uint8_t[254]){0}, 254u);
    assert_int_equal(n, 258u);
    assert_int_equal(lf_send(&g_lf, f, n, 0u), n);
    assert_int_equal(lf_waiting(), 0u); /* all taken */
    assert_non_null(frame_rx_peek(rx));
    assert_int_equal(frame_rx_peek(rx)->len, 255);
    frame_rx_pop(rx);
    /* A long frame cannot be encoded beyond LEN 509. */
    uint8_t big[600];
    assert_int_equal(frame_encode(big, sizeof(big), true, 0x00, big, 509u), 0u);
    assert_int_equal(frame_encode(big, sizeof(big), true, 0x00, (const uint8_t[508]){0}, 508u),
                     513u);
    /* Answers: body up to 507 bytes only (§5). */
    uint8_t ans[600];
    assert_int_equal(frame_encode_answer(ans, sizeof(ans), 0x02, NULL, 0u), 5u);
    assert_int_equal(frame_encode_answer(ans, sizeof(ans), 0x02, (const uint8_t[508]){0}, 508u), 0u);
    assert_int_equal(frame_encode_answer(ans, sizeof(ans), 0x02, (const uint8_t[507]){0}, 507u), 512u);
}

static void test_deframer_backpressure_when_slots_full(void **state)
{
    (void)state;
    static uint8_t rx_buf[FRAME_RX_BUF_SIZE];
    lf_open(&g_lf, rx_buf, sizeof(rx_buf), 20u);
    frame_rx_t *rx = &g_lf.rx;
    uint8_t three[18];
    memcpy(three, E1, 6u);
    memcpy(&three[6], E1, 6u);
    memcpy(&three[12], E1, 6u);
    assert_int_equal(lf_send(&g_lf, three, sizeof(three), 0u), sizeof(three));
    assert_int_equal(lf_waiting(), 0u); /* all in the storage */
    assert_int_equal(rx->slot_count, 2); /* 2 slots (§4.1); the third is held */
    assert_true(frame_rx_busy(rx));
    /* While a completed frame waits for a slot, no further byte is
     * examined: it waits in the storage where the driver put it. */
    uint16_t pos = rx->pos;
    assert_int_equal(lf_send(&g_lf, E1, sizeof(E1), 0u), sizeof(E1));
    assert_int_equal(rx->pos, pos);
    assert_int_equal(rx->stats.frames_accepted, 2);
    frame_rx_pop(rx);
    assert_int_equal(rx->slot_count, 2); /* the held frame moved in */
    frame_rx_pop(rx);
    assert_non_null(frame_rx_peek(rx));
    frame_rx_pop(rx);
    /* the bytes that came while it waited: taken in order, nothing lost */
    assert_non_null(frame_rx_peek(rx));
    assert_memory_equal(frame_rx_peek(rx)->raw, E1, sizeof(E1));
    frame_rx_pop(rx);
    assert_null(frame_rx_peek(rx));
    assert_int_equal(rx->stats.frames_accepted, 4);
    assert_int_equal(rx->stats.frames_dropped, 0);
}

static void test_deframer_time_wrap(void **state)
{
    (void)state;
    static uint8_t rx_buf[FRAME_RX_BUF_SIZE];
    lf_open(&g_lf, rx_buf, sizeof(rx_buf), 20u);
    frame_rx_t *rx = &g_lf.rx;
    /* Bytes straddling the u32 ms wrap (TM-2): 10 ms apart is no gap. */
    assert_int_equal(lf_send(&g_lf, E1, 3u, 0xFFFFFFFBu), 3u);
    frame_rx_poll(rx, 0x00000005u);
    assert_int_equal(lf_send(&g_lf, &E1[3], 3u, 0x00000005u), 3u);
    assert_non_null(frame_rx_peek(rx));
    assert_int_equal(frame_rx_take_error(rx, 0x00000030u), 0);
}

/* ---- in-place storage (one buffer: receive ring + frame buffers) ---- */

/* A frame whose first bytes arrived before the storage moved is accepted
 * whole after the move (the "ring wrap" of an in-place receiver). */
static void test_inplace_compaction_in_the_middle_of_a_frame(void **state)
{
    (void)state;
    static uint8_t rx_buf[FRAME_RX_BUF_SIZE];
    lf_open(&g_lf, rx_buf, sizeof(rx_buf), 20u);
    frame_rx_t *rx = &g_lf.rx;
    /* 700 bytes of garbage (R1), then the first half of a long frame, both
     * appended by the driver before the pass at 101 */
    static uint8_t junk[700];
    memset(junk, 0x77, sizeof(junk));
    assert_int_equal(hal_stub_rx_inject(junk, sizeof(junk)), sizeof(junk));
    uint8_t f[300];
    uint8_t pl[290];
    for (size_t i = 0; i < sizeof(pl); i++) {
        pl[i] = (uint8_t)(i * 7u);
    }
    size_t n = frame_encode(f, sizeof(f), true, 0x01, pl, sizeof(pl));
    assert_int_equal(n, 295u);
    assert_int_equal(lf_send(&g_lf, f, 100u, 101u), 100u);
    assert_null(frame_rx_peek(rx));
    /* room at the end < a frame: the garbage can go, the candidate moves
     * (at the next pass) */
    assert_int_equal(frame_rx_compactable(rx), 700u);
    assert_int_equal(lf_pass(&g_lf, 101u), 0u);
    assert_int_equal(rx->end, 100u);
    assert_int_equal(lf_send(&g_lf, &f[100], n - 100u, 102u), n - 100u);
    const frame_t *got = frame_rx_peek(rx);
    assert_non_null(got);
    assert_int_equal(got->raw_len, n);
    assert_memory_equal(got->raw, f, n);
    assert_ptr_equal(got->raw, rx->buf); /* parsed where it lies, no copy */
    assert_int_equal(got->rx_ms, 102u);
    frame_rx_pop(rx);
    assert_int_equal(rx->stats.bytes_discarded, 700u);
    assert_int_equal(rx->stats.frames_accepted, 1u);
    assert_int_equal(rx->stats.errors_cancelled, 1u); /* §4.4 rule 2 */
}

/* Two completed frames are held where they were received; a third waits
 * in the storage (back-pressure), and the first ones never move or get
 * overwritten while they wait, even when the storage is compacted. */
static void test_inplace_backpressure_keeps_held_frames(void **state)
{
    (void)state;
    static uint8_t rx_buf[FRAME_RX_BUF_SIZE];
    lf_open(&g_lf, rx_buf, sizeof(rx_buf), 20u);
    frame_rx_t *rx = &g_lf.rx;
    uint8_t a[513], b[513], c[100];
    static const uint8_t zeros[508];
    assert_int_equal(frame_encode(a, sizeof(a), true, 0x01, zeros, 508u), 513u);
    memset(&a[4], 0xAA, 508u);
    a[512] = frame_xor(a, 512u);
    assert_int_equal(frame_encode(b, sizeof(b), true, 0x00, zeros, 508u), 513u);
    assert_int_equal(frame_encode(c, sizeof(c), false, 0x01, zeros, 50u), 54u);
    assert_int_equal(lf_send(&g_lf, a, 513u, 10u), 513u);
    assert_int_equal(lf_send(&g_lf, b, 513u, 11u), 513u);
    assert_int_equal(rx->slot_count, 2u);
    assert_int_equal(rx->end, FRAME_RX_BUF_SIZE); /* two maximum frames fill it */
    assert_int_equal(frame_rx_compactable(rx), 0u); /* nothing may move yet */
    const frame_t *f = frame_rx_peek(rx);
    assert_ptr_equal(f->raw, rx->buf);
    assert_memory_equal(f->raw, a, 513u);
    frame_rx_pop(rx);
    /* the first one is done: the second moves to the front (at the next
     * pass), room for c */
    assert_int_equal(frame_rx_compactable(rx), 513u);
    assert_int_equal(lf_pass(&g_lf, 11u), 0u);
    f = frame_rx_peek(rx);
    assert_ptr_equal(f->raw, rx->buf);
    assert_memory_equal(f->raw, b, 513u);
    assert_int_equal(lf_send(&g_lf, c, 54u, 12u), 54u);
    assert_int_equal(rx->slot_count, 2u);
    assert_int_equal(lf_send(&g_lf, c, 54u, 13u), 54u); /* a third while both slots are taken: it waits */
    assert_int_equal(rx->slot_count, 2u);
    assert_true(rx->rescan_pending && rx->blocked);
    frame_rx_poll(rx, 200u); /* no line gap while it waits for a slot */
    assert_int_equal(rx->stats.truncations, 0u);
    assert_memory_equal(frame_rx_peek(rx)->raw, b, 513u);
    frame_rx_pop(rx);
    assert_memory_equal(frame_rx_peek(rx)->raw, c, 54u);
    frame_rx_pop(rx);
    assert_memory_equal(frame_rx_peek(rx)->raw, c, 54u);
    frame_rx_pop(rx);
    assert_null(frame_rx_peek(rx));
    assert_int_equal(rx->stats.frames_accepted, 4u);
    assert_int_equal(rx->stats.frames_dropped, 0u);
    assert_int_equal(frame_rx_compactable(rx), rx->end); /* all done: back to the front */
}

/* A frame that does not fit behind two held ones waits in the driver
 * (its ring on the host; on the MCU the sender is paced by the answers),
 * and is taken once a frame is released and the storage has moved. */
static void test_storage_full_bytes_wait_in_the_driver(void **state)
{
    (void)state;
    static uint8_t rx_buf[FRAME_RX_BUF_SIZE];
    lf_open(&g_lf, rx_buf, sizeof(rx_buf), 20u);
    frame_rx_t *rx = &g_lf.rx;
    uint8_t big[513];
    static const uint8_t zeros[508];
    assert_int_equal(frame_encode(big, sizeof(big), true, 0x01, zeros, 508u), 513u);
    assert_int_equal(lf_send(&g_lf, big, 513u, 0u), 513u);
    assert_int_equal(lf_send(&g_lf, big, 513u, 0u), 513u);
    assert_int_equal(rx->slot_count, 2u);
    assert_int_equal(lf_send(&g_lf, big, 513u, 1u), 513u);
    assert_int_equal(lf_waiting(), 513u); /* full: held by the driver */
    frame_rx_poll(rx, 100u);
    frame_rx_pop(rx);
    assert_int_equal(lf_pass(&g_lf, 101u), 513u); /* moved, fits */
    assert_int_equal(lf_waiting(), 0u);
    frame_rx_pop(rx);
    frame_rx_pop(rx);
    assert_null(frame_rx_peek(rx));
    assert_int_equal(rx->stats.frames_accepted, 3u);
    assert_int_equal(rx->stats.truncations, 0u);
}

/* Bytes that wait in the storage while both slots are full are no line
 * gap; once the slots are free, an open candidate whose rest never comes
 * is a truncation T_byte after its last byte (R4) and the receiver returns
 * to HUNT with its error reported. (First found by fuzz_frame, when the
 * deframer had a copying input: the receiver stayed busy forever;
 * corpus/frame/refused_never_reoffered.) */
static void test_R4_open_candidate_after_blocked_frames_drains(void **state)
{
    (void)state;
    static uint8_t rx_buf[FRAME_RX_BUF_SIZE];
    lf_open(&g_lf, rx_buf, sizeof(rx_buf), 4u);
    frame_rx_t *rx = &g_lf.rx;
    /* two SYNC requests fill both slots, a third is blocked, then the head
     * of a long candidate (LEN 0xF8) */
    static const uint8_t b[] = {0x10, 0x02, 0x00, 0x10, 0x02, 0x10, 0x02, 0x00,
                                0x10, 0x02, 0x10, 0x02, 0x10, 0xF8, 0x02, 0xF8};
    assert_int_equal(lf_send(&g_lf, b, sizeof(b), 1000u), sizeof(b));
    assert_true(rx->pos < rx->end); /* not all examined: they wait */
    assert_int_equal(rx->slot_count, 2u);
    uint32_t now = 1000u;
    unsigned popped = 0;
    for (unsigned k = 0; k < 20u; k++) {
        now += 4u;
        frame_rx_poll(rx, now);
        while (frame_rx_peek(rx) != NULL) {
            frame_rx_pop(rx);
            popped++;
        }
        (void)frame_rx_take_error(rx, now);
    }
    assert_int_equal(popped, 2u);
    assert_false(frame_rx_busy(rx));
    assert_int_equal(rx->pending_err, 0u);
    assert_true(rx->stats.errors_reported >= 1u);
}

/* A small storage (a link with a bounded frame size, e.g. the service
 * link): frames up to cap / 2 bytes are taken; a larger LEN is R2
 * (SIZE_OVERFLOW, reported once the line is quiet) and the bytes after the
 * FLAG are examined again, so the next frame is found. */
static void test_small_storage_oversize_is_size_overflow(void **state)
{
    (void)state;
    static uint8_t rx_buf[40];
    lf_open(&g_lf, rx_buf, sizeof(rx_buf), 20u);
    frame_rx_t *rx = &g_lf.rx;
    assert_int_equal(rx->frame_max, 20u);
    static const uint8_t pl[32] = {0};
    uint8_t f[40];
    /* largest: LEN 16, long (20 bytes) and short (19 bytes) */
    size_t n = frame_encode(f, sizeof(f), true, 0x01, pl, 15u);
    assert_int_equal(n, 20u);
    assert_int_equal(lf_send(&g_lf, f, n, 0u), n);
    assert_int_equal(frame_rx_peek(rx)->len, 16u);
    frame_rx_pop(rx);
    n = frame_encode(f, sizeof(f), false, 0x01, pl, 15u);
    assert_int_equal(lf_send(&g_lf, f, n, 1u), n);
    assert_int_equal(frame_rx_peek(rx)->len, 16u);
    frame_rx_pop(rx);
    /* one more byte: refused by LEN, whatever the form */
    n = frame_encode(f, sizeof(f), true, 0x01, pl, 16u);
    assert_int_equal(lf_send(&g_lf, f, n, 2u), n);
    assert_null(frame_rx_peek(rx));
    n = frame_encode(f, sizeof(f), false, 0x01, pl, 16u);
    assert_int_equal(lf_send(&g_lf, f, n, 3u), n);
    assert_null(frame_rx_peek(rx));
    assert_int_equal(lf_waiting(), 0u);
    assert_int_equal(rx->stats.size_overflows, 2u);
    assert_false(frame_rx_busy(rx));
    assert_int_equal(frame_rx_take_error(rx, 10u), 0u); /* not before T_byte */
    assert_int_equal(frame_rx_take_error(rx, 30u), FRAME_ERR_SIZE_OVERFLOW);
    /* the link goes on */
    assert_int_equal(lf_send(&g_lf, E1, sizeof(E1), 40u), sizeof(E1));
    assert_non_null(frame_rx_peek(rx));
    assert_memory_equal(frame_rx_peek(rx)->raw, E1, sizeof(E1));
}

/* A small storage receiving pieces that do not line up with the frames:
 * the held frames stay intact while the storage moves under them, and a
 * full storage leaves bytes in the driver (taken later) instead of losing
 * any. */
static void test_small_storage_wrap_and_backpressure(void **state)
{
    (void)state;
    static uint8_t rx_buf[48];
    lf_open(&g_lf, rx_buf, sizeof(rx_buf), 20u);
    frame_rx_t *rx = &g_lf.rx;
    /* 40 frames of 11..24 bytes back to back, payload = frame index */
    static uint8_t stream[1200];
    size_t len[40];
    size_t total = 0;
    for (unsigned i = 0; i < 40u; i++) {
        uint8_t pl[24];
        size_t k = 6u + (i * 5u) % 14u; /* long frames of 11..24 bytes */
        memset(pl, (int)i, k);
        len[i] = frame_encode(&stream[total], sizeof(stream) - total, true, 0x01, pl, k);
        assert_true(len[i] >= 11u && len[i] <= 24u);
        total += len[i];
    }
    size_t fed = 0;
    unsigned got = 0;
    unsigned refusals = 0; /* passes that left bytes in the driver */
    uint32_t now = 0;
    while (got < 40u) {
        size_t piece = SB_MIN((size_t)7u, total - fed);
        fed += lf_send(&g_lf, &stream[fed], piece, now);
        if (lf_waiting() != 0u) {
            refusals++;
        }
        /* take a frame only every fourth pass: the slots fill up */
        if ((now & 3u) == 3u || fed == total) {
            const frame_t *f = frame_rx_peek(rx);
            if (f != NULL) {
                assert_int_equal(f->raw_len, len[got]);
                assert_int_equal(frame_payload(f)[0], got);
                assert_int_equal(frame_payload(f)[frame_payload_len(f) - 1u], got);
                assert_int_equal(frame_xor(f->raw, f->raw_len), 0u);
                frame_rx_pop(rx);
                got++;
            }
        }
        frame_rx_poll(rx, now);
        now++;
        assert_true(now < 2000u);
    }
    assert_int_equal(fed, total);
    assert_true(refusals > 0u); /* back-pressure was exercised */
    assert_int_equal(rx->stats.frames_accepted, 40u);
    assert_int_equal(rx->stats.frames_dropped, 0u);
    assert_int_equal(rx->stats.truncations, 0u);
    assert_int_equal(rx->stats.bytes_discarded, 0u);
}

/* Through the whole firmware: 1500 bytes of garbage then a request, in
 * small pieces, so the storage is compacted with a candidate open. */
static void test_inplace_long_stream_then_request(void **state)
{
    (void)state;
    uint8_t out[64];
    static uint8_t junk[1500];
    memset(junk, 0x33, sizeof(junk));
    for (size_t off = 0; off < sizeof(junk); off += 100u) {
        fw_send(&junk[off], 100u);
    }
    fw_send(E1, 3u);
    fw_send(&E1[3], 3u);
    fw_run(5u);
    size_t n = fw_recv(out, sizeof(out));
    assert_true(is_status_answer(out, n));
    assert_int_equal(g_fw.core.rx.stats.bytes_discarded, 1500u);
    assert_int_equal(hal_uart_rx_overruns(HAL_UART_CORE), 0u);
}

/* The SET_V answer's CHK comes from the values (msg_dr_ans_xor): the same
 * as the XOR over the encoded body, in both layouts. */
static void test_dr_answer_xor_matches_body(void **state)
{
    (void)state;
    uint32_t seed = 12345u;
    for (int i = 0; i < 2000; i++) {
        msg_dr_ans_t m;
        seed = seed * 1103515245u + 12345u;
        m.dx_mm_q16 = (int32_t)seed;
        seed = seed * 1103515245u + 12345u;
        m.dy_mm_q16 = (int32_t)seed;
        seed = seed * 1103515245u + 12345u;
        m.dtheta_deg_q16 = (int32_t)seed;
        m.motor_status = (uint8_t)(seed >> 24);
        seed = seed * 1103515245u + 12345u;
        m.timestamp_ms = seed;
        for (int legacy = 0; legacy < 2; legacy++) {
            uint8_t body[32];
            cur_w_t w = cur_w_init(body, sizeof(body));
            assert_true(msg_dr_ans_encode(&w, &m, legacy != 0));
            assert_int_equal(msg_dr_ans_xor(&m, legacy != 0), frame_xor(body, w.used));
            uint8_t a1[40], a2[40];
            memcpy(&a1[4], body, w.used);
            memcpy(&a2[4], body, w.used);
            size_t n1 = frame_finish_answer(a1, sizeof(a1), 0x02, w.used);
            size_t n2 = frame_finish_answer_xor(a2, sizeof(a2), 0x02, w.used,
                                                msg_dr_ans_xor(&m, legacy != 0));
            assert_int_equal(n1, n2);
            assert_memory_equal(a1, a2, n1);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_R1_garbage_reported_once_after_idle, boot),
        cmocka_unit_test_setup(test_R1_continuous_garbage_one_error_after_stream, boot),
        cmocka_unit_test_setup(test_R2_zero_length_short_and_long, boot),
        cmocka_unit_test_setup(test_R2_oversize_reexamines_length_bytes, boot),
        cmocka_unit_test_setup(test_R3_bad_checksum_then_next_request_answered, boot),
        cmocka_unit_test_setup(test_R3_request_inside_rejected_candidate_is_found, boot),
        cmocka_unit_test_setup(test_R4_truncated_frame_reported_then_next_answered, boot),
        cmocka_unit_test_setup(test_R4_inter_byte_gap_below_timeout_keeps_frame, boot),
        cmocka_unit_test_setup(test_R4_dropped_byte_costs_one_timeout, boot),
        cmocka_unit_test_setup(test_R4_gap_inside_frame_then_new_request, boot),
        cmocka_unit_test_setup(test_R4_host_stall_is_not_a_line_gap, boot),
        cmocka_unit_test_setup(test_R4_host_stall_on_the_service_link, boot),
        cmocka_unit_test_setup(test_R5_flipped_bit_is_checksum_fail, boot),
        cmocka_unit_test_setup(test_4_4_priority_checksum_over_others, boot),
        cmocka_unit_test_setup(test_3_looped_back_status_frame_discarded, boot),
        cmocka_unit_test_setup(test_4_5_back_to_back_requests_answered_in_order, boot),
        cmocka_unit_test_setup(test_LK_1_max_latency_counts_a_held_request, boot),
        cmocka_unit_test_setup(test_TM_5_tx_busy_loses_nothing, boot),
        cmocka_unit_test(test_inplace_compaction_in_the_middle_of_a_frame),
        cmocka_unit_test(test_inplace_backpressure_keeps_held_frames),
        cmocka_unit_test(test_storage_full_bytes_wait_in_the_driver),
        cmocka_unit_test(test_R4_open_candidate_after_blocked_frames_drains),
        cmocka_unit_test(test_small_storage_oversize_is_size_overflow),
        cmocka_unit_test(test_small_storage_wrap_and_backpressure),
        cmocka_unit_test_setup(test_inplace_long_stream_then_request, boot),
        cmocka_unit_test(test_dr_answer_xor_matches_body),
        cmocka_unit_test(test_deframer_limits_and_counters),
        cmocka_unit_test(test_deframer_backpressure_when_slots_full),
        cmocka_unit_test(test_deframer_time_wrap),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
