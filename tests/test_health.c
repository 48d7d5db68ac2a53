/* SPDX-License-Identifier: MIT */
/* Health registry tests (behaviour.md §6, HE-1 .. HE-13; protocol.md §9.14,
 * §10). Every expected code, text and time is written out by hand from the
 * spec's tables and numbers, never taken from the code under test.
 *
 * Tests marked "REGRESSION" caught spec deviations of an earlier version of
 * the code (fixed since); they keep asserting the spec. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "proto/health_code.h"
#include "proto/sb_defs.h"
#include "slambase/health.h"

#define T0 1000u
#define WRAP_MS 0xFFFFFFF0u

static health_t g_h;

static health_t *fresh(void)
{
    health_init(&g_h, 600u, false); /* health.latch_expiry_s default 600 */
    return &g_h;
}

/* HE-10 counters live in the condition record; no accessor exists. */
static const health_cond_t *cond_of(const health_t *h, health_cond_id_t cat, uint8_t inst)
{
    for (uint8_t i = 0; i < h->n_conds; i++) {
        if (h->conds[i].cat == (uint8_t)cat && h->conds[i].instance == inst) {
            return &h->conds[i];
        }
    }
    return NULL;
}

/* Snapshot via GET_HEALTH, then the code of snapshot entry id (GET_ERROR). */
static uint8_t snap_count(health_t *h, uint32_t now_ms)
{
    msg_health_ans_t a;
    memset(&a, 0xAA, sizeof(a));
    health_get_health(h, now_ms, &a);
    return a.error_count;
}

static uint32_t snap_code(health_t *h, uint8_t id, uint32_t now_ms)
{
    msg_error_ans_t e;
    memset(&e, 0, sizeof(e));
    sb_err_t rc = health_get_error(h, id, now_ms, &e);
    assert_int_equal(rc, SB_OK);
    return e.error_code;
}

static void assert_msg(health_cond_id_t cat, uint8_t inst, const char *text)
{
    char out[MSG_HEALTH_MSG_LEN];
    char want[MSG_HEALTH_MSG_LEN];
    memset(out, 0xA5, sizeof(out)); /* garbage that must be overwritten */
    memset(want, 0, sizeof(want));
    size_t n = strlen(text);
    assert_true(n <= 31u);
    memcpy(want, text, n);
    health_message(cat, inst, out);
    assert_memory_equal(out, want, MSG_HEALTH_MSG_LEN);
}

/* ---- HE-1 catalogue ------------------------------------------------------ */

static void test_HE_1_catalogue_membership(void **state)
{
    (void)state;
    assert_true(health_in_catalogue(0x00020100u));  /* POWER / LOW */
    assert_true(health_in_catalogue(0x00010100u));  /* SYSTEM / EMERGENCY_STOP */
    assert_true(health_in_catalogue(0x00018000u));  /* CORE_LINK_LOST */
    assert_true(health_in_catalogue(0x00018200u));  /* WATCHDOG_RESET */
    assert_true(health_in_catalogue(0x00030001u));  /* right drive offline */
    assert_true(health_in_catalogue(0x0004020Cu));  /* cliff sensor 12 */
    assert_true(health_in_catalogue(0x02010100u));  /* level byte ignored */
    assert_true(health_in_catalogue(0xFF020100u));
    assert_false(health_in_catalogue(0x00049900u)); /* SENSOR kind 0x99: none */
    assert_false(health_in_catalogue(0x00000000u)); /* USER is never raised */
    assert_false(health_in_catalogue(0x00010400u)); /* SYSTEM kind 4 not listed in HE-1 */
    assert_false(health_in_catalogue(0x00030400u)); /* BRUSH_STALL: not fitted */
    assert_false(health_in_catalogue(0x00040500u)); /* MAGTAPE: not raised */
    assert_false(health_in_catalogue(0x00050000u)); /* component 5 */
    /* Instance beyond range: drives are 0 (left) and 1 (right) only;
     * single-instance conditions have instance 0 only. */
    assert_false(health_in_catalogue(0x00030002u));
    assert_false(health_in_catalogue(0x00030102u));
    assert_false(health_in_catalogue(0x00010101u));
    assert_false(health_in_catalogue(0x000201FFu));
}

static void test_HE_1_messages_exact_and_nul_padded(void **state)
{
    (void)state;
    assert_msg(HEALTH_EMERGENCY_STOP, 0, "Emergency stop");
    assert_msg(HEALTH_TEMPERATURE_HIGH, 0, "Temperature high");
    assert_msg(HEALTH_TEMPERATURE_LOW, 0, "Temperature low");
    assert_msg(HEALTH_BRAKE_RELEASED, 0, "Brake released");
    assert_msg(HEALTH_CORE_LINK_LOST, 0, "Core link lost");
    assert_msg(HEALTH_CONFIG_DEFAULTS, 0, "Config invalid, using defaults");
    assert_msg(HEALTH_WATCHDOG_RESET, 0, "Watchdog reset");
    assert_msg(HEALTH_LINK_ERRORS, 0, "Link framing errors");
    assert_msg(HEALTH_BATTERY_MONITOR, 0, "Battery monitor fault");
    assert_msg(HEALTH_BATTERY_LOW, 0, "Battery low");
    assert_msg(HEALTH_OVER_CURRENT, 0, "Over-current");
    assert_msg(HEALTH_DRIVE_OFFLINE, 0, "Left drive offline");
    assert_msg(HEALTH_DRIVE_OFFLINE, 1, "Right drive offline");
    assert_msg(HEALTH_MOTOR_ALARM, 0, "Left motor alarm");
    assert_msg(HEALTH_MOTOR_ALARM, 1, "Right motor alarm");
    assert_msg(HEALTH_ENCODER_FAULT, 0, "Left encoder fault");
    assert_msg(HEALTH_ENCODER_FAULT, 1, "Right encoder fault");
    assert_msg(HEALTH_SENSOR_BOARD, 0, "Sensor board offline");
    assert_msg(HEALTH_BUMPER_STUCK, 3, "Bumper 3 stuck");
    assert_msg(HEALTH_BUMPER_STUCK, 0, "Bumper 0 stuck");
    assert_msg(HEALTH_CLIFF_FAULT, 12, "Cliff sensor 12 fault");
    assert_msg(HEALTH_RANGE_FAULT, 2, "Range sensor 2 fault");
}

static void test_HE_1_code_composition(void **state)
{
    (void)state;
    health_t *h = fresh();
    /* protocol.md §10 examples */
    assert_int_equal(health_code(h, HEALTH_EMERGENCY_STOP, 0, HC_LEVEL_ERROR), 0x02010100u);
    assert_int_equal(health_code(h, HEALTH_BATTERY_LOW, 0, HC_LEVEL_WARN), 0x01020100u);
    assert_int_equal(health_code(h, HEALTH_DRIVE_OFFLINE, 1, HC_LEVEL_FATAL), 0x04030001u);
    assert_int_equal(health_code(h, HEALTH_CLIFF_FAULT, 12, HC_LEVEL_ERROR), 0x0204020Cu);
    assert_int_equal(health_code(h, HEALTH_CORE_LINK_LOST, 0, HC_LEVEL_WARN), 0x01018000u);

    health_t h3;
    health_init(&h3, 600u, true); /* compat.health_fatal_level = 3 */
    assert_int_equal(health_code(&h3, HEALTH_DRIVE_OFFLINE, 1, HC_LEVEL_FATAL), 0x03030001u);
    assert_int_equal(health_code(&h3, HEALTH_EMERGENCY_STOP, 0, HC_LEVEL_ERROR), 0x02010100u);

    /* The same codes on the GET_ERROR path, with messages. */
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_DRIVE_OFFLINE, 1, true, HC_LEVEL_NONE, T0 + 100u);
    assert_int_equal(snap_count(h, T0 + 200u), 2);
    msg_error_ans_t e;
    assert_int_equal(health_get_error(h, 0, T0 + 200u, &e), SB_OK);
    assert_int_equal(e.error_code, 0x02010100u);
    assert_string_equal(e.message, "Emergency stop");
    assert_int_equal(health_get_error(h, 1, T0 + 200u, &e), SB_OK);
    assert_int_equal(e.error_code, 0x04030001u);
    assert_string_equal(e.message, "Right drive offline");

    health_set(&h3, HEALTH_DRIVE_OFFLINE, 1, true, HC_LEVEL_NONE, T0);
    assert_int_equal(snap_count(&h3, T0), 1);
    assert_int_equal(snap_code(&h3, 0, T0), 0x03030001u);
}

static void test_HE_1_out_of_range_instance_is_ignored(void **state)
{
    (void)state;
    health_t *h = fresh();
    /* Fault case: instance 2 of a two-wheel condition, 1 of a single one. */
    health_set(h, HEALTH_DRIVE_OFFLINE, 2, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_EMERGENCY_STOP, 1, true, HC_LEVEL_NONE, T0);
    assert_int_equal(health_listed_count(h), 0);
    assert_int_equal(health_flag(h), 0);
    assert_false(health_take_prompt(h));
    assert_int_equal(snap_count(h, T0), 0);
    msg_error_ans_t e;
    assert_int_equal(health_get_error(h, 0, T0, &e), SB_ERR_RANGE);
}

/* ---- HE-2 capacity ------------------------------------------------------- */

static void test_HE_2_capacity_is_32(void **state)
{
    (void)state;
    health_t *h = fresh();
    for (uint8_t i = 0; i < 32u; i++) {
        health_set(h, HEALTH_BUMPER_STUCK, i, true, HC_LEVEL_NONE, T0 + i);
    }
    assert_int_equal(health_listed_count(h), 32);
    assert_int_equal(h->overflows, 0);
    /* A 33rd WARN: no strictly lower level to drop -> not listed, counted. */
    health_set(h, HEALTH_RANGE_FAULT, 0, true, HC_LEVEL_NONE, T0 + 100u);
    assert_int_equal(health_listed_count(h), 32);
    assert_false(health_is_listed(h, HEALTH_RANGE_FAULT, 0));
    assert_int_equal(h->overflows, 1);
    assert_int_equal(snap_count(h, T0 + 200u), 32);
}

static void test_HE_2_full_list_drops_newest_lower_level(void **state)
{
    (void)state;
    health_t *h = fresh();
    for (uint8_t i = 0; i < 32u; i++) {
        health_set(h, HEALTH_BUMPER_STUCK, i, true, HC_LEVEL_NONE, T0 + i); /* WARN */
    }
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0 + 100u); /* ERROR */
    assert_int_equal(health_listed_count(h), 32);
    assert_int_equal(h->overflows, 1);
    assert_true(health_is_listed(h, HEALTH_EMERGENCY_STOP, 0));
    assert_false(health_is_listed(h, HEALTH_BUMPER_STUCK, 31)); /* the newest WARN */
    assert_true(health_is_listed(h, HEALTH_BUMPER_STUCK, 30));
    assert_true(health_is_listed(h, HEALTH_BUMPER_STUCK, 0));
    /* Snapshot: bumpers 0..30, then the e-stop appended last. */
    assert_int_equal(snap_count(h, T0 + 200u), 32);
    assert_int_equal(snap_code(h, 0, T0 + 200u), 0x01040100u);
    assert_int_equal(snap_code(h, 30, T0 + 200u), 0x0104011Eu);
    assert_int_equal(snap_code(h, 31, T0 + 200u), 0x02010100u);
    /* A FATAL: every listed entry is strictly lower; the newest of them is
     * the e-stop (listed last), so the e-stop is dropped. */
    health_set(h, HEALTH_DRIVE_OFFLINE, 0, true, HC_LEVEL_NONE, T0 + 300u);
    assert_int_equal(h->overflows, 2);
    assert_true(health_is_listed(h, HEALTH_DRIVE_OFFLINE, 0));
    assert_false(health_is_listed(h, HEALTH_EMERGENCY_STOP, 0));
    assert_true(health_is_listed(h, HEALTH_BUMPER_STUCK, 30));
}

static void test_HE_2_full_of_errors_new_warn_not_listed(void **state)
{
    (void)state;
    health_t *h = fresh();
    for (uint8_t i = 0; i < 32u; i++) {
        health_set(h, HEALTH_CLIFF_FAULT, i, true, HC_LEVEL_NONE, T0 + i); /* ERROR */
    }
    assert_int_equal(health_flag(h), 0x02);
    health_set(h, HEALTH_BUMPER_STUCK, 0, true, HC_LEVEL_NONE, T0 + 100u); /* WARN */
    assert_false(health_is_listed(h, HEALTH_BUMPER_STUCK, 0));
    assert_int_equal(health_listed_count(h), 32);
    assert_int_equal(h->overflows, 1);
    /* A new ERROR: equal level is not strictly lower -> not listed either. */
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0 + 200u);
    assert_false(health_is_listed(h, HEALTH_EMERGENCY_STOP, 0));
    assert_true(health_is_listed(h, HEALTH_CLIFF_FAULT, 31));
    assert_int_equal(h->overflows, 2);
    assert_int_equal(snap_count(h, T0 + 300u), 32);
    assert_int_equal(snap_code(h, 31, T0 + 300u), 0x0204021Fu);
}

static void test_HE_2_flag_includes_unlisted_active_conditions(void **state)
{
    (void)state;
    health_t *h = fresh();
    for (uint8_t i = 0; i < 32u; i++) {
        health_set(h, HEALTH_CLIFF_FAULT, i, true, HC_LEVEL_NONE, T0 + i); /* ERROR */
    }
    health_set(h, HEALTH_BUMPER_STUCK, 5, true, HC_LEVEL_NONE, T0 + 100u); /* WARN, unlisted */
    msg_health_ans_t a;
    health_get_health(h, T0 + 200u, &a);
    assert_int_equal(a.error_count, 32);
    assert_int_equal(a.health_flag, 0x03); /* WARN bit from the unlisted bumper */
    /* When the unlisted condition ends, its bit goes. */
    health_set(h, HEALTH_BUMPER_STUCK, 5, false, HC_LEVEL_NONE, T0 + 300u);
    health_get_health(h, T0 + 400u, &a);
    assert_int_equal(a.health_flag, 0x02);
}

/* REGRESSION (HE-2): with 48 conditions active (32 cliffs ERROR listed,
 * 16 bumpers WARN unlisted), a new FATAL must still drop the newest lower
 * entry, be listed, and set flag bit 2. */
static void test_HE_2_many_active_conditions_fatal_still_listed(void **state)
{
    (void)state;
    health_t *h = fresh();
    for (uint8_t i = 0; i < 32u; i++) {
        health_set(h, HEALTH_CLIFF_FAULT, i, true, HC_LEVEL_NONE, T0 + i);
    }
    for (uint8_t i = 0; i < 16u; i++) {
        health_set(h, HEALTH_BUMPER_STUCK, i, true, HC_LEVEL_NONE, T0 + 100u + i);
    }
    health_set(h, HEALTH_DRIVE_OFFLINE, 1, true, HC_LEVEL_NONE, T0 + 200u);
    assert_int_equal(health_flag(h), 0x07);
    assert_true(health_is_listed(h, HEALTH_DRIVE_OFFLINE, 1));
    assert_false(health_is_listed(h, HEALTH_CLIFF_FAULT, 31)); /* newest ERROR dropped */
    assert_int_equal(health_listed_count(h), 32);
}

/* REGRESSION (HE-2): the overflow counter counts new entries that
 * arrive at a full list. A latched entry that is already listed and occurs
 * again is not a new entry: nothing may be dropped or counted. */
static void test_HE_2_listed_reoccurrence_on_full_list_is_not_overflow(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0);
    for (uint8_t i = 0; i < 31u; i++) {
        health_set(h, HEALTH_BUMPER_STUCK, i, true, HC_LEVEL_NONE, T0 + 1u + i);
    }
    assert_int_equal(health_listed_count(h), 32);
    health_set(h, HEALTH_CORE_LINK_LOST, 0, false, HC_LEVEL_NONE, T0 + 100u);
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0 + 200u);
    assert_true(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    assert_int_equal(health_listed_count(h), 32);
    assert_int_equal(h->overflows, 0);
}

/* ---- HE-3 level change keeps identity and position ----------------------- */

static void test_HE_3_level_change_keeps_position(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_BATTERY_LOW, 0, true, HC_LEVEL_WARN, T0);
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0 + 100u);
    health_set(h, HEALTH_BATTERY_LOW, 0, true, HC_LEVEL_ERROR, T0 + 200u);
    assert_int_equal(snap_count(h, T0 + 300u), 2);
    assert_int_equal(snap_code(h, 0, T0 + 300u), 0x02020100u); /* ERROR, POWER, LOW */
    assert_int_equal(snap_code(h, 1, T0 + 300u), 0x02010100u);
    const health_cond_t *c = cond_of(h, HEALTH_BATTERY_LOW, 0);
    assert_non_null(c);
    assert_int_equal(c->count, 1); /* a level change is not a new occurrence */
}

/* ---- HE-4 order ---------------------------------------------------------- */

static void test_HE_4_order_of_first_raise(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_TEMPERATURE_HIGH, 0, true, HC_LEVEL_NONE, T0);       /* A */
    health_set(h, HEALTH_DRIVE_OFFLINE, 0, true, HC_LEVEL_NONE, T0 + 100u);   /* B */
    health_set(h, HEALTH_BUMPER_STUCK, 3, true, HC_LEVEL_NONE, T0 + 200u);    /* C */
    /* Repeated evaluation of active conditions keeps the order. */
    health_set(h, HEALTH_TEMPERATURE_HIGH, 0, true, HC_LEVEL_NONE, T0 + 300u);
    health_set(h, HEALTH_DRIVE_OFFLINE, 0, true, HC_LEVEL_NONE, T0 + 300u);
    assert_int_equal(snap_count(h, T0 + 400u), 3);
    assert_int_equal(snap_code(h, 0, T0 + 400u), 0x01010200u);
    assert_int_equal(snap_code(h, 1, T0 + 400u), 0x04030000u);
    assert_int_equal(snap_code(h, 2, T0 + 400u), 0x01040103u);
    /* B leaves, D arrives, B comes back: A C D B. */
    health_set(h, HEALTH_DRIVE_OFFLINE, 0, false, HC_LEVEL_NONE, T0 + 500u);
    health_set(h, HEALTH_OVER_CURRENT, 0, true, HC_LEVEL_NONE, T0 + 600u);    /* D */
    health_set(h, HEALTH_DRIVE_OFFLINE, 0, true, HC_LEVEL_NONE, T0 + 700u);
    assert_int_equal(snap_count(h, T0 + 800u), 4);
    assert_int_equal(snap_code(h, 0, T0 + 800u), 0x01010200u);
    assert_int_equal(snap_code(h, 1, T0 + 800u), 0x01040103u);
    assert_int_equal(snap_code(h, 2, T0 + 800u), 0x02020200u);
    assert_int_equal(snap_code(h, 3, T0 + 800u), 0x04030000u);
}

/* REGRESSION (HE-4 / HE-3): a latched entry that is still listed and
 * occurs again is not a new entry; "new entries append, so existing ids do
 * not shift" - it must keep its position. */
static void test_HE_4_listed_latched_reoccurrence_keeps_position(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0);        /* id 0 */
    health_set(h, HEALTH_CORE_LINK_LOST, 0, false, HC_LEVEL_NONE, T0 + 100u);
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0 + 200u); /* id 1 */
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0 + 300u); /* again */
    assert_int_equal(snap_count(h, T0 + 400u), 2);
    assert_int_equal(snap_code(h, 0, T0 + 400u), 0x01018000u);
    assert_int_equal(snap_code(h, 1, T0 + 400u), 0x02010100u);
}

/* ---- HE-5 snapshot ------------------------------------------------------- */

static void test_HE_5_get_error_answers_from_snapshot(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_BUMPER_STUCK, 3, true, HC_LEVEL_NONE, T0);
    assert_int_equal(snap_count(h, T0 + 100u), 2);
    /* Entry 0 clears after the snapshot; ids stay stable. */
    health_set(h, HEALTH_EMERGENCY_STOP, 0, false, HC_LEVEL_NONE, T0 + 200u);
    assert_false(health_is_listed(h, HEALTH_EMERGENCY_STOP, 0));
    msg_error_ans_t e;
    assert_int_equal(health_get_error(h, 0, T0 + 300u, &e), SB_OK);
    assert_int_equal(e.error_code, 0x02010100u);
    assert_string_equal(e.message, "Emergency stop");
    assert_int_equal(health_get_error(h, 1, T0 + 300u, &e), SB_OK);
    assert_int_equal(e.error_code, 0x01040103u);
    assert_string_equal(e.message, "Bumper 3 stuck");
    assert_int_equal(health_get_error(h, 2, T0 + 300u, &e), SB_ERR_RANGE);
    /* Still the old snapshot at 1999 ms after it was taken. */
    assert_int_equal(health_get_error(h, 1, T0 + 100u + 1999u, &e), SB_OK);
    assert_int_equal(e.error_code, 0x01040103u);
    /* At 2000 ms it is too old: retaken, only the bumper remains as id 0. */
    assert_int_equal(health_get_error(h, 1, T0 + 100u + 2000u, &e), SB_ERR_RANGE);
    assert_int_equal(health_get_error(h, 0, T0 + 100u + 2001u, &e), SB_OK);
    assert_int_equal(e.error_code, 0x01040103u);
}

static void test_HE_5_get_error_without_snapshot_takes_one(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_OVER_CURRENT, 0, true, HC_LEVEL_NONE, T0);
    msg_error_ans_t e;
    assert_int_equal(health_get_error(h, 0, T0 + 10u, &e), SB_OK);
    assert_int_equal(e.error_code, 0x02020200u);
    assert_string_equal(e.message, "Over-current");
}

static void test_HE_5_snapshot_age_across_clock_wrap(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, WRAP_MS);
    assert_int_equal(snap_count(h, WRAP_MS), 1);
    health_set(h, HEALTH_EMERGENCY_STOP, 0, false, HC_LEVEL_NONE, WRAP_MS + 5u);
    msg_error_ans_t e;
    /* 0xFFFFFFF0 + 1999 wraps to 0x000007BF: 1999 ms old, still valid. */
    assert_int_equal(health_get_error(h, 0, 0x000007BFu, &e), SB_OK);
    assert_int_equal(e.error_code, 0x02010100u);
    /* 0x000007C0 is 2000 ms: retaken, now empty. */
    assert_int_equal(health_get_error(h, 0, 0x000007C0u, &e), SB_ERR_RANGE);
}

/* ---- HE-6 level encoding ------------------------------------------------- */

static void test_HE_6_levels_never_or_combined(void **state)
{
    (void)state;
    health_t *h = fresh();
    /* WARN and ERROR active at once: each entry keeps its own level byte. */
    health_set(h, HEALTH_BUMPER_STUCK, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0);
    assert_int_equal(snap_count(h, T0), 2);
    assert_int_equal(snap_code(h, 0, T0) >> 24, 0x01u);
    assert_int_equal(snap_code(h, 1, T0) >> 24, 0x02u);
}

/* ---- HE-7 clearing ------------------------------------------------------- */

static void test_HE_7_clear_with_cause_present_reraises_last(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_BUMPER_STUCK, 1, true, HC_LEVEL_NONE, T0 + 100u);
    assert_int_equal(health_clear(h, 0x02010100u, T0 + 150u), SB_OK);
    assert_false(health_is_listed(h, HEALTH_EMERGENCY_STOP, 0));
    assert_int_equal(snap_count(h, T0 + 160u), 1);
    /* Next evaluation: cause still present -> raised again, last position. */
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0 + 200u);
    health_set(h, HEALTH_BUMPER_STUCK, 1, true, HC_LEVEL_NONE, T0 + 200u);
    assert_true(health_is_listed(h, HEALTH_EMERGENCY_STOP, 0));
    assert_int_equal(snap_count(h, T0 + 250u), 2);
    assert_int_equal(snap_code(h, 0, T0 + 250u), 0x01040101u);
    assert_int_equal(snap_code(h, 1, T0 + 250u), 0x02010100u);
    const health_cond_t *c = cond_of(h, HEALTH_EMERGENCY_STOP, 0);
    assert_non_null(c);
    assert_int_equal(c->count, 2);
    assert_int_equal(c->first_ms, T0);
    assert_int_equal(c->last_ms, T0 + 200u);
}

static void test_HE_7_clear_with_cause_gone_removes(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_OVER_CURRENT, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_OVER_CURRENT, 0, false, HC_LEVEL_NONE, T0 + 100u);
    assert_int_equal(health_clear(h, 0x00020200u, T0 + 150u), SB_OK);
    health_set(h, HEALTH_OVER_CURRENT, 0, false, HC_LEVEL_NONE, T0 + 200u);
    assert_false(health_is_listed(h, HEALTH_OVER_CURRENT, 0));
    assert_int_equal(snap_count(h, T0 + 250u), 0);
    assert_int_equal(health_flag(h), 0);
}

static void test_HE_7_clear_latched_back_only_on_new_edge(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0);
    assert_true(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    assert_int_equal(health_clear(h, 0x00018000u, T0 + 50u), SB_OK);
    assert_false(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    /* Cause still reported active: no new occurrence, stays removed. */
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0 + 100u);
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0 + 200u);
    assert_false(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    health_set(h, HEALTH_CORE_LINK_LOST, 0, false, HC_LEVEL_NONE, T0 + 300u);
    assert_false(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    /* New inactive -> active edge: back. */
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0 + 400u);
    assert_true(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    const health_cond_t *c = cond_of(h, HEALTH_CORE_LINK_LOST, 0);
    assert_non_null(c);
    assert_int_equal(c->count, 2);

    /* Watchdog reset: latched too; cleared after its one-shot cause. */
    health_set(h, HEALTH_WATCHDOG_RESET, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_WATCHDOG_RESET, 0, false, HC_LEVEL_NONE, T0 + 10u);
    assert_true(health_is_listed(h, HEALTH_WATCHDOG_RESET, 0));
    assert_int_equal(health_clear(h, 0x01018200u, T0 + 20u), SB_OK);
    health_set(h, HEALTH_WATCHDOG_RESET, 0, false, HC_LEVEL_NONE, T0 + 100u);
    assert_false(health_is_listed(h, HEALTH_WATCHDOG_RESET, 0));
}

static void test_HE_7_catalogue_code_not_listed_is_ok_no_effect(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_BUMPER_STUCK, 3, true, HC_LEVEL_NONE, T0);
    assert_int_equal(health_clear(h, 0x00020100u, T0 + 10u), SB_OK); /* battery low */
    assert_int_equal(health_clear(h, 0x00040104u, T0 + 10u), SB_OK); /* bumper 4, not 3 */
    assert_int_equal(health_clear(h, 0x00030000u, T0 + 10u), SB_OK); /* left drive */
    assert_int_equal(health_listed_count(h), 2);
    assert_true(health_is_listed(h, HEALTH_EMERGENCY_STOP, 0));
    assert_true(health_is_listed(h, HEALTH_BUMPER_STUCK, 3));
    /* Idempotent on an empty registry too. */
    health_t e;
    health_init(&e, 600u, false);
    assert_int_equal(health_clear(&e, 0x00010100u, T0), SB_OK);
}

static void test_HE_7_unknown_code_is_notfound(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0);
    assert_int_equal(health_clear(h, 0x00049900u, T0), SB_ERR_NOTFOUND);
    assert_int_equal(health_clear(h, 0x02049900u, T0), SB_ERR_NOTFOUND);
    assert_int_equal(health_clear(h, 0x00030002u, T0), SB_ERR_NOTFOUND); /* instance 2 */
    assert_int_equal(health_clear(h, 0x00010101u, T0), SB_ERR_NOTFOUND); /* e-stop inst 1 */
    assert_int_equal(health_clear(h, 0x00000000u, T0), SB_ERR_NOTFOUND);
    assert_int_equal(health_clear(h, 0xFFFFFFFFu, T0), SB_ERR_NOTFOUND);
    assert_true(health_is_listed(h, HEALTH_EMERGENCY_STOP, 0));
}

static void test_HE_7_level_byte_ignored(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0); /* ERROR */
    health_set(h, HEALTH_DRIVE_OFFLINE, 1, true, HC_LEVEL_NONE, T0);  /* FATAL */
    health_set(h, HEALTH_BATTERY_LOW, 0, true, HC_LEVEL_WARN, T0);
    /* WARN level byte on an ERROR entry. */
    assert_int_equal(health_clear(h, 0x01010100u, T0 + 10u), SB_OK);
    assert_false(health_is_listed(h, HEALTH_EMERGENCY_STOP, 0));
    /* Level 3 (compat FATAL) on a FATAL=4 registry, and a nonsense 0xFF. */
    assert_int_equal(health_clear(h, 0x03030001u, T0 + 10u), SB_OK);
    assert_false(health_is_listed(h, HEALTH_DRIVE_OFFLINE, 1));
    assert_int_equal(health_clear(h, 0xFF020100u, T0 + 10u), SB_OK);
    assert_false(health_is_listed(h, HEALTH_BATTERY_LOW, 0));
}

/* ---- HE-8 auto-leave ----------------------------------------------------- */

static void test_HE_8_level_triggered_leaves_when_cause_clears(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_TEMPERATURE_HIGH, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0);
    assert_int_equal(health_flag(h), 0x03);
    health_set(h, HEALTH_TEMPERATURE_HIGH, 0, false, HC_LEVEL_NONE, T0 + 100u);
    assert_false(health_is_listed(h, HEALTH_TEMPERATURE_HIGH, 0));
    assert_int_equal(health_flag(h), 0x02);
    health_set(h, HEALTH_EMERGENCY_STOP, 0, false, HC_LEVEL_NONE, T0 + 200u);
    assert_int_equal(health_listed_count(h), 0);
    assert_int_equal(health_flag(h), 0x00);
    /* Latched ones do not auto-leave. */
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0 + 300u);
    health_set(h, HEALTH_CORE_LINK_LOST, 0, false, HC_LEVEL_NONE, T0 + 400u);
    health_tick(h, T0 + 500u);
    assert_true(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
}

/* ---- HE-9 latch expiry --------------------------------------------------- */

static void test_HE_9_latch_expires_600s_after_cause_ended(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0);
    /* Cause lasting 700 s: no expiry while present. */
    health_tick(h, T0 + 700000u);
    assert_true(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    uint32_t end = T0 + 700000u;
    health_set(h, HEALTH_CORE_LINK_LOST, 0, false, HC_LEVEL_NONE, end);
    health_tick(h, end + 599999u);
    assert_true(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    health_tick(h, end + 600000u);
    assert_false(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    assert_int_equal(health_flag(h), 0);
}

/* Two latched entries whose causes end 300 s apart expire 300 s apart:
 * each keeps its own cause-end time. */
static void test_HE_9_two_latched_entries_expire_on_their_own(void **state)
{
    (void)state;
    health_t *h = fresh();
    health_set(h, HEALTH_WATCHDOG_RESET, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0);
    health_set(h, HEALTH_CORE_LINK_LOST, 0, false, HC_LEVEL_NONE, T0 + 1000u);
    health_set(h, HEALTH_WATCHDOG_RESET, 0, false, HC_LEVEL_NONE, T0 + 301000u);
    health_tick(h, T0 + 601000u); /* link lost: 600 s after its end */
    assert_false(health_is_listed(h, HEALTH_CORE_LINK_LOST, 0));
    assert_true(health_is_listed(h, HEALTH_WATCHDOG_RESET, 0));
    health_tick(h, T0 + 900999u);
    assert_true(health_is_listed(h, HEALTH_WATCHDOG_RESET, 0));
    health_tick(h, T0 + 901000u);
    assert_false(health_is_listed(h, HEALTH_WATCHDOG_RESET, 0));
}

static void test_HE_9_latch_expiry_configurable_and_wrap_safe(void **state)
{
    (void)state;
    health_t h;
    health_init(&h, 10u, false); /* minimum of the range: 10 s */
    health_set(&h, HEALTH_WATCHDOG_RESET, 0, true, HC_LEVEL_NONE, WRAP_MS - 100u);
    health_set(&h, HEALTH_WATCHDOG_RESET, 0, false, HC_LEVEL_NONE, WRAP_MS);
    /* 0xFFFFFFF0 + 9999 = 0x000026FF (wrapped), + 10000 = 0x00002700. */
    health_tick(&h, 0x000026FFu);
    assert_true(health_is_listed(&h, HEALTH_WATCHDOG_RESET, 0));
    health_tick(&h, 0x00002700u);
    assert_false(health_is_listed(&h, HEALTH_WATCHDOG_RESET, 0));
}

/* ---- HE-12 flag ---------------------------------------------------------- */

static void test_HE_12_flag_bits(void **state)
{
    (void)state;
    health_t *h = fresh();
    msg_health_ans_t a;
    health_get_health(h, T0, &a);
    assert_int_equal(a.health_flag, 0x00);
    assert_int_equal(a.error_count, 0);
    health_set(h, HEALTH_BUMPER_STUCK, 0, true, HC_LEVEL_NONE, T0);
    assert_int_equal(health_flag(h), 0x01);
    health_set(h, HEALTH_DRIVE_OFFLINE, 0, true, HC_LEVEL_NONE, T0);
    assert_int_equal(health_flag(h), 0x05);
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0);
    health_get_health(h, T0, &a);
    assert_int_equal(a.health_flag, 0x07);
    assert_int_equal(a.error_count, 3);
    assert_int_equal(a.health_flag & 0xF8u, 0);

    /* FATAL = 3 on the wire changes codes, never the flag bit. */
    health_t h3;
    health_init(&h3, 600u, true);
    health_set(&h3, HEALTH_DRIVE_OFFLINE, 1, true, HC_LEVEL_NONE, T0);
    assert_int_equal(health_flag(&h3), 0x04);

    /* A cleared level-triggered entry whose cause persists still counts. */
    health_t *h2 = fresh();
    health_set(h2, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0);
    assert_int_equal(health_clear(h2, 0x00010100u, T0 + 10u), SB_OK);
    assert_int_equal(health_flag(h2), 0x02);
}

/* ---- HE-13 prompt -------------------------------------------------------- */

static void test_HE_13_prompt_on_new_error_or_fatal_not_warn(void **state)
{
    (void)state;
    health_t *h = fresh();
    assert_false(health_take_prompt(h));
    health_set(h, HEALTH_BUMPER_STUCK, 0, true, HC_LEVEL_NONE, T0); /* WARN */
    assert_false(health_take_prompt(h));
    health_set(h, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, T0); /* WARN latched */
    assert_false(health_take_prompt(h));
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0 + 100u); /* ERROR */
    assert_true(health_take_prompt(h));
    assert_false(health_take_prompt(h)); /* taken once */
    /* Re-evaluation of the same active entry is not a new raise. */
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0 + 200u);
    assert_false(health_take_prompt(h));
    health_set(h, HEALTH_DRIVE_OFFLINE, 0, true, HC_LEVEL_NONE, T0 + 300u); /* FATAL */
    assert_true(health_take_prompt(h));
    /* Cleared while present: raised again at ERROR -> prompted again. */
    assert_int_equal(health_clear(h, 0x00010100u, T0 + 400u), SB_OK);
    health_set(h, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, T0 + 500u);
    assert_true(health_take_prompt(h));
    /* An ERROR given explicitly on a WARN-default condition. */
    health_set(h, HEALTH_BATTERY_LOW, 0, true, HC_LEVEL_ERROR, T0 + 600u);
    assert_true(health_take_prompt(h));
}

/* health_may_track: false until a condition of the category is raised;
 * inactive reports of untracked categories leave everything unchanged. */
static void test_HE_1_inactive_reports_of_untracked_conditions(void **state)
{
    (void)state;
    health_t *h = fresh();
    assert_false(health_may_track(h, HEALTH_CLIFF_FAULT));
    health_set(h, HEALTH_CLIFF_FAULT, 3, false, HC_LEVEL_NONE, T0);
    assert_false(health_may_track(h, HEALTH_CLIFF_FAULT));
    assert_int_equal(h->n_conds, 0);
    assert_int_equal(health_flag(h), 0);
    health_set(h, HEALTH_CLIFF_FAULT, 3, true, HC_LEVEL_NONE, T0);
    assert_true(health_may_track(h, HEALTH_CLIFF_FAULT));
    assert_false(health_may_track(h, HEALTH_BUMPER_STUCK));
    assert_false(health_may_track(h, HEALTH_CATALOGUE_COUNT));
    /* another instance of a tracked category is found, not re-added */
    health_set(h, HEALTH_CLIFF_FAULT, 4, false, HC_LEVEL_NONE, T0);
    assert_int_equal(h->n_conds, 1);
    assert_true(health_is_listed(h, HEALTH_CLIFF_FAULT, 3));
    health_set(h, HEALTH_CLIFF_FAULT, 3, false, HC_LEVEL_NONE, T0 + 100u);
    assert_false(health_is_listed(h, HEALTH_CLIFF_FAULT, 3));
    assert_int_equal(health_flag(h), 0);
    /* snapshot codes are made from the stored level */
    health_set(h, HEALTH_CLIFF_FAULT, 3, true, HC_LEVEL_WARN, T0 + 200u);
    assert_int_equal(snap_count(h, T0 + 200u), 1);
    assert_int_equal(snap_code(h, 0, T0 + 200u), 0x01040203u); /* WARN, SENSOR, 02, #3 */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_HE_1_inactive_reports_of_untracked_conditions),
        cmocka_unit_test(test_HE_1_catalogue_membership),
        cmocka_unit_test(test_HE_1_messages_exact_and_nul_padded),
        cmocka_unit_test(test_HE_1_code_composition),
        cmocka_unit_test(test_HE_1_out_of_range_instance_is_ignored),
        cmocka_unit_test(test_HE_2_capacity_is_32),
        cmocka_unit_test(test_HE_2_full_list_drops_newest_lower_level),
        cmocka_unit_test(test_HE_2_full_of_errors_new_warn_not_listed),
        cmocka_unit_test(test_HE_2_flag_includes_unlisted_active_conditions),
        cmocka_unit_test(test_HE_2_many_active_conditions_fatal_still_listed),
        cmocka_unit_test(test_HE_2_listed_reoccurrence_on_full_list_is_not_overflow),
        cmocka_unit_test(test_HE_3_level_change_keeps_position),
        cmocka_unit_test(test_HE_4_order_of_first_raise),
        cmocka_unit_test(test_HE_4_listed_latched_reoccurrence_keeps_position),
        cmocka_unit_test(test_HE_5_get_error_answers_from_snapshot),
        cmocka_unit_test(test_HE_5_get_error_without_snapshot_takes_one),
        cmocka_unit_test(test_HE_5_snapshot_age_across_clock_wrap),
        cmocka_unit_test(test_HE_6_levels_never_or_combined),
        cmocka_unit_test(test_HE_7_clear_with_cause_present_reraises_last),
        cmocka_unit_test(test_HE_7_clear_with_cause_gone_removes),
        cmocka_unit_test(test_HE_7_clear_latched_back_only_on_new_edge),
        cmocka_unit_test(test_HE_7_catalogue_code_not_listed_is_ok_no_effect),
        cmocka_unit_test(test_HE_7_unknown_code_is_notfound),
        cmocka_unit_test(test_HE_7_level_byte_ignored),
        cmocka_unit_test(test_HE_8_level_triggered_leaves_when_cause_clears),
        cmocka_unit_test(test_HE_9_latch_expires_600s_after_cause_ended),
        cmocka_unit_test(test_HE_9_latch_expiry_configurable_and_wrap_safe),
        cmocka_unit_test(test_HE_9_two_latched_entries_expire_on_their_own),
        cmocka_unit_test(test_HE_12_flag_bits),
        cmocka_unit_test(test_HE_13_prompt_on_new_error_or_fatal_not_warn),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
