/* SPDX-License-Identifier: MIT */
/* Base-command queue tests (behaviour.md §8, BQ-1 .. BQ-10; protocol.md
 * §9.11, §9.12). Expected codes, bytes and times are written out from the
 * spec (frames.tsv V_POLL_HEALTH and V_POLL_ANCHOR for the bytes), never taken
 * from the code under test.
 *
 * Tests marked "REGRESSION" caught spec deviations of an earlier version of
 * the code (fixed since); they keep asserting the spec. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "proto/msg.h"
#include "proto/sb_defs.h"
#include "slambase/bqueue.h"

#define EXPIRY_MS 10000u /* basecmd.expiry_ms default */
#define WRAP_MS 0xFFFFFFF0u

/* protocol.md §9.11 / frames.tsv V_POLL_ANCHOR, data after the code 0xB0:
 * Flag 0x12 (UWB, bearing valid, n = 2), then
 * id 7, 0x0009C480 = 2500.5 mm Q8, 0xFFFFE200 = -30 deg Q8, q 90, 0;
 * id 12, 0x00032C00 = 812 mm Q8, 0x00002D40 = 45.25 deg Q8, q 55, 0. */
static const uint8_t k_anchor2[25] = {0x12, 0x07, 0x00, 0x80, 0xC4, 0x09, 0x00, 0x00, 0xE2,
                                      0xFF, 0xFF, 0x5A, 0x00, 0x0C, 0x00, 0x00, 0x2C, 0x03,
                                      0x00, 0x40, 0x2D, 0x00, 0x00, 0x37, 0x00};
/* A one-anchor report: Flag 0x11, id 7, 256 = 1 mm Q8, bearing 0, q 100. */
static const uint8_t k_anchor1[13] = {0x11, 0x07, 0x00, 0x00, 0x01, 0x00, 0x00,
                                      0x00, 0x00, 0x00, 0x00, 0x64, 0x00};

static bq_t g_q;

static bq_t *fresh(void)
{
    bq_init(&g_q, EXPIRY_MS);
    return &g_q;
}

static void post_ok(bq_t *q, uint8_t code, uint32_t now_ms)
{
    assert_int_equal(bq_post(q, code, NULL, 0, now_ms), SB_OK);
}

/* Poll; return the head code, or 0xFF when empty. */
static uint8_t head(bq_t *q, uint32_t now_ms)
{
    msg_poll_ans_t a;
    bq_poll(q, now_ms, &a);
    return a.present ? a.code : 0xFFu;
}

/* ---- BQ-2 FIFO ----------------------------------------------------------- */

static void test_BQ_2_fifo_of_8_served_oldest_first(void **state)
{
    (void)state;
    bq_t *q = fresh();
    const uint8_t codes[8] = {0x90, 0x51, 0xA4, 0x52, 0x80, 0x81, 0xA0, 0x53};
    for (uint32_t i = 0; i < 8u; i++) {
        post_ok(q, codes[i], 100u + i);
    }
    assert_int_equal(bq_count(q), 8);
    for (uint32_t i = 0; i < 8u; i++) {
        assert_int_equal(head(q, 200u + i), codes[i]);
        bq_ack(q, 200u + i);
        assert_int_equal(bq_count(q), 7u - i);
    }
    assert_int_equal(head(q, 300u), 0xFF);
}

static void test_BQ_2_reserved_and_unknown_codes_rejected(void **state)
{
    (void)state;
    bq_t *q = fresh();
    const uint8_t bad[] = {0xFF, 0x00, 0x01, 0x50, 0x54, 0x83, 0x91, 0xA5, 0xAE, 0xB1, 0xFE};
    for (size_t i = 0; i < sizeof(bad); i++) {
        assert_int_equal(bq_post(q, bad[i], NULL, 0, 100u), SB_ERR_RANGE);
    }
    assert_int_equal(bq_count(q), 0);
    assert_int_equal(q->dropped_full, 0);
    assert_false(bq_ncmd_low(q, 100u));
    msg_poll_ans_t a;
    bq_poll(q, 100u, &a);
    assert_false(a.present);
}

/* ---- BQ-3 de-duplication ------------------------------------------------- */

static void test_BQ_3_dedup_refreshes_expiry(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0x51, 0u);
    post_ok(q, 0x52, 1000u);
    post_ok(q, 0x51, 5000u); /* de-duplicated: no new entry, expiry restarts */
    assert_int_equal(bq_count(q), 2);
    assert_int_equal(head(q, 5000u), 0x51); /* position kept */
    bq_expire(q, 10000u);                   /* 10 s after the first post */
    assert_int_equal(bq_count(q), 2);
    bq_expire(q, 11000u); /* 0x52 posted at 1000 expires */
    assert_int_equal(bq_count(q), 1);
    bq_expire(q, 14999u);
    assert_int_equal(bq_count(q), 1);
    bq_expire(q, 15000u); /* 10 s after the refresh */
    assert_int_equal(bq_count(q), 0);
}

static void test_BQ_3_anchor_newest_data_wins(void **state)
{
    (void)state;
    bq_t *q = fresh();
    assert_int_equal(bq_post(q, 0xB0, k_anchor2, sizeof(k_anchor2), 0u), SB_OK);
    assert_int_equal(bq_post(q, 0xB0, k_anchor1, sizeof(k_anchor1), 500u), SB_OK);
    assert_int_equal(bq_count(q), 1);
    msg_poll_ans_t a;
    bq_poll(q, 600u, &a);
    assert_true(a.present);
    assert_int_equal(a.code, 0xB0);
    assert_int_equal(a.data_len, 13);
    assert_memory_equal(a.data, k_anchor1, sizeof(k_anchor1));
    /* Expiry restarted at 500: the 1 s limit ends at 1500, not 1000. */
    bq_expire(q, 1499u);
    assert_int_equal(bq_count(q), 1);
    bq_expire(q, 1500u);
    assert_int_equal(bq_count(q), 0);
}

static void test_BQ_3_polled_entry_is_not_a_dedup_target(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0x90, 0u);
    assert_int_equal(head(q, 10u), 0x90); /* polled */
    post_ok(q, 0x90, 20u);                /* a new entry */
    assert_int_equal(bq_count(q), 2);
    bq_ack(q, 30u);
    assert_int_equal(bq_count(q), 1);
    assert_int_equal(head(q, 40u), 0x90);
    /* The remaining one is the entry posted at 20: it expires at 10020. */
    bq_expire(q, 10019u);
    assert_int_equal(bq_count(q), 1);
    bq_expire(q, 10020u);
    assert_int_equal(bq_count(q), 0);
}

/* ---- BQ-4 expiry --------------------------------------------------------- */

static void test_BQ_4_expiry_10s(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0xA4, 2000u);
    bq_expire(q, 11999u);
    assert_int_equal(bq_count(q), 1);
    assert_true(bq_ncmd_low(q, 11999u));
    bq_expire(q, 12000u);
    assert_int_equal(bq_count(q), 0);
    assert_int_equal(q->expired, 1);
    /* Poll runs expiry too. */
    post_ok(q, 0x51, 20000u);
    assert_int_equal(head(q, 30000u), 0xFF);
}

static void test_BQ_4_anchor_expiry_1s_V_POLL_ANCHOR(void **state)
{
    (void)state;
    bq_t *q = fresh();
    assert_int_equal(bq_post(q, 0xB0, k_anchor2, sizeof(k_anchor2), 0u), SB_OK);
    post_ok(q, 0x51, 0u);
    msg_poll_ans_t a;
    bq_poll(q, 999u, &a);
    assert_true(a.present);
    assert_int_equal(a.code, 0xB0);
    assert_int_equal(a.data_len, 25); /* V_POLL_ANCHOR body 26 = code + 25 */
    assert_memory_equal(a.data, k_anchor2, sizeof(k_anchor2));
    bq_expire(q, 1000u);
    assert_int_equal(bq_count(q), 1); /* 0xB0 gone, 0x51 has 10 s */
    assert_int_equal(head(q, 1000u), 0x51);
}

static void test_BQ_4_expiry_across_clock_wrap(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0x90, WRAP_MS);
    /* 0xFFFFFFF0 + 9999 = 0x000026FF, + 10000 = 0x00002700 (wrapped). */
    bq_expire(q, 0x00000005u);
    bq_expire(q, 0x000026FFu);
    assert_int_equal(bq_count(q), 1);
    bq_expire(q, 0x00002700u);
    assert_int_equal(bq_count(q), 0);
    /* 0xB0 across the wrap: + 999 = 0x000003D7, + 1000 = 0x000003D8. */
    assert_int_equal(bq_post(q, 0xB0, k_anchor1, sizeof(k_anchor1), WRAP_MS), SB_OK);
    bq_expire(q, 0x000003D7u);
    assert_int_equal(bq_count(q), 1);
    bq_expire(q, 0x000003D8u);
    assert_int_equal(bq_count(q), 0);
}

static void test_BQ_4_bad_anchor_payload_rejected(void **state)
{
    (void)state;
    bq_t *q = fresh();
    uint8_t n0[13];
    memcpy(n0, k_anchor1, sizeof(n0));
    n0[0] = 0x10; /* n = 0 anchors */
    uint8_t long26[26];
    memcpy(long26, k_anchor2, sizeof(k_anchor2));
    long26[25] = 0x00;
    assert_int_equal(bq_post(q, 0xB0, NULL, 0, 0u), SB_ERR_LENGTH);
    assert_int_equal(bq_post(q, 0xB0, k_anchor2, 24u, 0u), SB_ERR_LENGTH); /* truncated */
    assert_int_equal(bq_post(q, 0xB0, long26, sizeof(long26), 0u), SB_ERR_LENGTH);
    assert_int_equal(bq_post(q, 0xB0, n0, sizeof(n0), 0u), SB_ERR_LENGTH);
    assert_int_equal(bq_count(q), 0);
    assert_false(bq_ncmd_low(q, 0u));
}

/* ---- BQ-5 CANCEL_ACTION -------------------------------------------------- */

static void test_BQ_5_cancel_action_withdraws_moves(void **state)
{
    (void)state;
    bq_t *q = fresh();
    const uint8_t in[8] = {0x51, 0xA0, 0xA3, 0x80, 0x81, 0x82, 0xA4, 0xA1};
    for (uint32_t i = 0; i < 8u; i++) {
        post_ok(q, in[i], i);
    }
    post_ok(q, 0xAF, 100u);
    /* Left: GET_INFO, STOP_SWEEP (not withdrawn), then CANCEL_ACTION. */
    assert_int_equal(bq_count(q), 3);
    const uint8_t out[3] = {0x51, 0x81, 0xAF};
    for (uint32_t i = 0; i < 3u; i++) {
        assert_int_equal(head(q, 200u), out[i]);
        bq_ack(q, 200u);
    }
    assert_int_equal(bq_count(q), 0);
    assert_int_equal(q->dropped_full, 0);
}

static void test_BQ_5_cancel_keeps_polled_move(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0xA2, 0u);
    post_ok(q, 0xA3, 1u);
    assert_int_equal(head(q, 10u), 0xA2); /* polled: no longer withdrawable */
    post_ok(q, 0xAF, 20u);
    assert_int_equal(bq_count(q), 2);
    assert_int_equal(head(q, 30u), 0xA2);
    bq_ack(q, 30u);
    assert_int_equal(head(q, 40u), 0xAF);
}

static void test_BQ_5_cancel_on_full_queue_is_not_dropped(void **state)
{
    (void)state;
    bq_t *q = fresh();
    const uint8_t in[8] = {0x51, 0x52, 0x53, 0x81, 0x90, 0xA0, 0xA1, 0xA2};
    for (uint32_t i = 0; i < 8u; i++) {
        post_ok(q, in[i], i);
    }
    post_ok(q, 0xAF, 100u);
    assert_int_equal(bq_count(q), 6);
    assert_int_equal(q->dropped_full, 0);
    const uint8_t out[6] = {0x51, 0x52, 0x53, 0x81, 0x90, 0xAF};
    for (uint32_t i = 0; i < 6u; i++) {
        assert_int_equal(head(q, 200u), out[i]);
        bq_ack(q, 200u);
    }
}

/* REGRESSION (BQ-5 with BQ-3): posting CANCEL_ACTION "first removes
 * every queued, not yet polled MOVE_* ... entry". When a CANCEL_ACTION is
 * already queued, de-duplication (BQ-3) keeps one CANCEL entry, but the
 * MOVE_FORWARD posted after it must still be withdrawn. */
static void test_BQ_5_repeated_cancel_still_withdraws_moves(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0xAF, 0u);
    post_ok(q, 0xA0, 10u);
    post_ok(q, 0xAF, 20u);
    assert_int_equal(bq_count(q), 1);
    assert_int_equal(head(q, 30u), 0xAF);
}

/* ---- BQ-6 full queue ----------------------------------------------------- */

static void test_BQ_6_full_queue_drop_counted(void **state)
{
    (void)state;
    bq_t *q = fresh();
    const uint8_t in[8] = {0x51, 0x52, 0x53, 0x80, 0x81, 0x82, 0x90, 0xA0};
    for (uint32_t i = 0; i < 8u; i++) {
        post_ok(q, in[i], 1000u + i);
    }
    assert_int_equal(bq_post(q, 0xA1, NULL, 0, 2000u), SB_ERR_FULL);
    assert_int_equal(q->dropped_full, 1);
    assert_int_equal(bq_post(q, 0xB0, k_anchor2, sizeof(k_anchor2), 2001u), SB_ERR_FULL);
    assert_int_equal(q->dropped_full, 2);
    assert_int_equal(bq_count(q), 8);
    /* A duplicate of a queued code is a refresh, not a drop. */
    post_ok(q, 0x90, 2002u);
    assert_int_equal(q->dropped_full, 2);
    /* Nothing was overwritten: the order is intact, newest still 0xA0. */
    for (uint32_t i = 0; i < 8u; i++) {
        assert_int_equal(head(q, 3000u), in[i]);
        bq_ack(q, 3000u);
    }
    /* Full again; room after expiry: 0x51 posted at 5000 expires at 15000. */
    for (uint32_t i = 0; i < 8u; i++) {
        post_ok(q, in[i], 5000u + i);
    }
    assert_int_equal(bq_post(q, 0xA1, NULL, 0, 14999u), SB_ERR_FULL);
    assert_int_equal(bq_post(q, 0xA1, NULL, 0, 15000u), SB_OK); /* 0x51 expired */
    assert_int_equal(q->dropped_full, 3);
}

/* ---- BQ-7 nCMD ----------------------------------------------------------- */

static void test_BQ_7_ncmd_low_while_non_empty_and_pulse_after_ack(void **state)
{
    (void)state;
    bq_t *q = fresh();
    assert_false(bq_ncmd_low(q, 0u));
    post_ok(q, 0x90, 100u);
    post_ok(q, 0x51, 100u);
    assert_true(bq_ncmd_low(q, 100u));
    assert_true(bq_ncmd_low(q, 150u));
    /* Ack with an entry left: released for 5 ms, then low again. */
    assert_int_equal(head(q, 200u), 0x90);
    bq_ack(q, 200u);
    assert_int_equal(bq_count(q), 1);
    assert_false(bq_ncmd_low(q, 200u));
    assert_false(bq_ncmd_low(q, 204u));
    assert_true(bq_ncmd_low(q, 205u));
    assert_true(bq_ncmd_low(q, 299u));
    /* Ack that empties the queue: released and stays released. */
    assert_int_equal(head(q, 300u), 0x51);
    bq_ack(q, 300u);
    assert_false(bq_ncmd_low(q, 300u));
    assert_false(bq_ncmd_low(q, 305u));
    assert_false(bq_ncmd_low(q, 5000u));
    /* A later post drives it low at once. */
    post_ok(q, 0xA4, 6000u);
    assert_true(bq_ncmd_low(q, 6000u));
}

static void test_BQ_7_ncmd_released_when_expiry_empties(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0x51, 0u);
    assert_int_equal(bq_post(q, 0xB0, k_anchor1, sizeof(k_anchor1), 0u), SB_OK);
    bq_expire(q, 1000u); /* only the 0xB0 goes */
    assert_true(bq_ncmd_low(q, 1000u));
    bq_expire(q, 10000u);
    assert_int_equal(bq_count(q), 0);
    assert_false(bq_ncmd_low(q, 10000u));
}

static void test_BQ_7_ncmd_pulse_across_clock_wrap(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0x51, WRAP_MS);
    post_ok(q, 0x52, WRAP_MS);
    assert_int_equal(head(q, 0xFFFFFFFEu), 0x51);
    bq_ack(q, 0xFFFFFFFEu);
    /* Released 0xFFFFFFFE .. 0x00000002 (5 ms), low from 0x00000003. */
    assert_false(bq_ncmd_low(q, 0xFFFFFFFEu));
    assert_false(bq_ncmd_low(q, 0xFFFFFFFFu));
    assert_false(bq_ncmd_low(q, 0x00000000u));
    assert_false(bq_ncmd_low(q, 0x00000002u));
    assert_true(bq_ncmd_low(q, 0x00000003u));
    assert_true(bq_ncmd_low(q, 0x00001000u));
}

/* ---- BQ-8 poll and acknowledge ------------------------------------------- */

static void test_BQ_8_poll_keeps_head_ack_removes_it(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0x90, 0u);
    post_ok(q, 0x51, 1u);
    assert_int_equal(head(q, 10u), 0x90);
    assert_int_equal(head(q, 20u), 0x90); /* every poll until the ack */
    assert_int_equal(bq_count(q), 2);
    bq_ack(q, 30u);
    assert_int_equal(bq_count(q), 1);
    /* A second ack without a new poll removes nothing. */
    bq_ack(q, 40u);
    assert_int_equal(bq_count(q), 1);
    assert_int_equal(head(q, 50u), 0x51);
}

static void test_BQ_8_ack_without_poll_does_nothing(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0x90, 0u);
    post_ok(q, 0x51, 0u);
    bq_ack(q, 50u);
    assert_int_equal(bq_count(q), 2);
    assert_true(bq_ncmd_low(q, 50u)); /* no release pulse either */
    assert_true(bq_ncmd_low(q, 52u));
    /* Empty poll, then ack: still nothing. */
    bq_t e;
    bq_init(&e, EXPIRY_MS);
    assert_int_equal(head(&e, 60u), 0xFF);
    post_ok(&e, 0x52, 70u);
    bq_ack(&e, 80u);
    assert_int_equal(bq_count(&e), 1);
}

static void test_BQ_8_expired_polled_entry_later_ack_removes_nothing(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0x51, 0u);
    post_ok(q, 0x52, 5000u);
    assert_int_equal(head(q, 6000u), 0x51); /* polled */
    bq_expire(q, 10000u);                   /* the polled entry expires */
    assert_int_equal(bq_count(q), 1);
    post_ok(q, 0x51, 10500u); /* same code again, a different entry */
    assert_int_equal(bq_count(q), 2);
    bq_ack(q, 11000u);
    assert_int_equal(bq_count(q), 2); /* neither 0x52 nor the new 0x51 */
    assert_int_equal(head(q, 11000u), 0x52);
    bq_ack(q, 11000u);
    assert_int_equal(head(q, 11000u), 0x51);
}

/* ---- BQ-10 data ---------------------------------------------------------- */

/* bq_poll_view: the same head as bq_poll (V_POLL_HEALTH, V_POLL_ANCHOR
 * bodies), its data in place; remembered as polled (BQ-8). */
static void test_BQ_8_poll_view_gives_head_in_place(void **state)
{
    (void)state;
    bq_t *q = fresh();
    uint8_t code = 0;
    const uint8_t *data = NULL;
    size_t len = 0;
    assert_false(bq_poll_view(q, 0u, &code, &data, &len));
    post_ok(q, 0x90, 0u);
    assert_int_equal(bq_post(q, 0xB0, k_anchor2, sizeof(k_anchor2), 0u), SB_OK);
    assert_true(bq_poll_view(q, 1u, &code, &data, &len));
    assert_int_equal(code, 0x90);
    assert_int_equal(len, 1);
    assert_int_equal(data[0], 0x00); /* BQ-10 filler */
    bq_ack(q, 2u);                   /* the viewed head was the polled one */
    assert_int_equal(bq_count(q), 1);
    assert_true(bq_poll_view(q, 3u, &code, &data, &len));
    assert_int_equal(code, 0xB0);
    assert_int_equal(len, sizeof(k_anchor2));
    assert_memory_equal(data, k_anchor2, sizeof(k_anchor2));
    bq_ack(q, 4u);
    assert_int_equal(bq_count(q), 0);
    assert_false(bq_poll_view(q, 5u, &code, &data, &len));
}

static void test_BQ_10_filler_byte_for_commands_without_data(void **state)
{
    (void)state;
    bq_t *q = fresh();
    post_ok(q, 0x90, 0u);
    msg_poll_ans_t a;
    memset(&a, 0xA5, sizeof(a));
    bq_poll(q, 1u, &a);
    /* V_POLL_HEALTH body: 90 00 */
    assert_true(a.present);
    assert_int_equal(a.code, 0x90);
    assert_int_equal(a.data_len, 1);
    assert_int_equal(a.data[0], 0x00);
    uint8_t zeros[MSG_BASECMD_DATA_MAX];
    memset(zeros, 0, sizeof(zeros));
    assert_memory_equal(a.data, zeros, sizeof(zeros)); /* no stale bytes */
    /* Empty queue: no answer body at all. */
    bq_ack(q, 2u);
    bq_poll(q, 3u, &a);
    assert_false(a.present);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_BQ_2_fifo_of_8_served_oldest_first),
        cmocka_unit_test(test_BQ_2_reserved_and_unknown_codes_rejected),
        cmocka_unit_test(test_BQ_3_dedup_refreshes_expiry),
        cmocka_unit_test(test_BQ_3_anchor_newest_data_wins),
        cmocka_unit_test(test_BQ_3_polled_entry_is_not_a_dedup_target),
        cmocka_unit_test(test_BQ_4_expiry_10s),
        cmocka_unit_test(test_BQ_4_anchor_expiry_1s_V_POLL_ANCHOR),
        cmocka_unit_test(test_BQ_4_expiry_across_clock_wrap),
        cmocka_unit_test(test_BQ_4_bad_anchor_payload_rejected),
        cmocka_unit_test(test_BQ_5_cancel_action_withdraws_moves),
        cmocka_unit_test(test_BQ_5_cancel_keeps_polled_move),
        cmocka_unit_test(test_BQ_5_cancel_on_full_queue_is_not_dropped),
        cmocka_unit_test(test_BQ_5_repeated_cancel_still_withdraws_moves),
        cmocka_unit_test(test_BQ_6_full_queue_drop_counted),
        cmocka_unit_test(test_BQ_7_ncmd_low_while_non_empty_and_pulse_after_ack),
        cmocka_unit_test(test_BQ_7_ncmd_released_when_expiry_empties),
        cmocka_unit_test(test_BQ_7_ncmd_pulse_across_clock_wrap),
        cmocka_unit_test(test_BQ_8_poll_keeps_head_ack_removes_it),
        cmocka_unit_test(test_BQ_8_ack_without_poll_does_nothing),
        cmocka_unit_test(test_BQ_8_expired_polled_entry_later_ack_removes_nothing),
        cmocka_unit_test(test_BQ_8_poll_view_gives_head_in_place),
        cmocka_unit_test(test_BQ_10_filler_byte_for_commands_without_data),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
