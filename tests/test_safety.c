/* SPDX-License-Identifier: MIT */
/* Safety sensors and motion inhibit (behaviour.md §5 SI-2..SI-14, MS-1 rows
 * 2, 3, 5, 6). Pure logic, literal times, one safety_update() every 5 ms.
 *
 * Configuration: settings_defaults() (CF-5): id 0/1 bumpers on lines 0/1
 * (x 120), id 2/3 front cliffs on lines 2/3 (x 150), id 4/5 rear cliffs on
 * lines 4/5 (x -150), e-stop line 8, brake line 9, wheel drops lines 10/11.
 *
 * Expected times come from the SI-2/SI-7 tables, counted from the first
 * reading of a stable run: an input that first reads active at t asserts at
 * the first reading >= t + assert_ms, releases at the first reading
 * >= t' + release_ms after its first inactive reading t', and inhibits until
 * the reading before release + hold_ms. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "proto/sb_defs.h"
#include "slambase/kin.h"
#include "slambase/motion.h"
#include "slambase/safety.h"
#include "slambase/settings.h"

#define L_BUMPER_L (1u << 0)
#define L_BUMPER_R (1u << 1)
#define L_CLIFF_FL (1u << 2)
#define L_CLIFF_FR (1u << 3)
#define L_CLIFF_RL (1u << 4)
#define L_CLIFF_RR (1u << 5)
#define L_ESTOP (1u << 8)
#define L_BRAKE (1u << 9)
#define L_DROP_L (1u << 10)
#define L_DROP_R (1u << 11)

#define ALL_ONES 0xFFFFFFFFu
#define FWD MOTION_INHIBIT_FORWARD
#define BWD MOTION_INHIBIT_BACKWARD
#define BOTH (MOTION_INHIBIT_FORWARD | MOTION_INHIBIT_BACKWARD)
#define DIS MOTION_DISABLE

static settings_t g_cfg;
static safety_t g_s;

static safety_t *fresh(void)
{
    settings_defaults(&g_cfg);
    safety_init(&g_s, &g_cfg);
    return &g_s;
}

static void step_full(safety_t *s, uint32_t active, uint32_t invalid, bool board_ok,
                      uint32_t now_ms)
{
    safety_in_t in;
    memset(&in, 0, sizeof(in));
    in.active = active;
    in.invalid = invalid;
    in.sensor_board_ok = board_ok;
    in.now_ms = now_ms;
    safety_update(s, &g_cfg, &in);
}

static void step(safety_t *s, uint32_t active, uint32_t now_ms)
{
    step_full(s, active, 0u, true, now_ms);
}

/* Readings every 5 ms from from_ms to to_ms inclusive (wrap-safe). */
static void run_full(safety_t *s, uint32_t active, uint32_t invalid, bool board_ok,
                     uint32_t from_ms, uint32_t to_ms)
{
    assert_int_equal((uint32_t)(to_ms - from_ms) % 5u, 0u);
    for (uint32_t t = from_ms;; t += 5u) {
        step_full(s, active, invalid, board_ok, t);
        if (t == to_ms) {
            break;
        }
    }
}

static void run(safety_t *s, uint32_t active, uint32_t from_ms, uint32_t to_ms)
{
    run_full(s, active, 0u, true, from_ms, to_ms);
}

/* ---- start-up ------------------------------------------------------------ */

static void test_MS_1_disabled_until_first_update(void **state)
{
    (void)state;
    safety_t *s = fresh();
    assert_int_equal(safety_restrict(s, 1000u), DIS);
    step(s, 0u, 1000u);
    assert_int_equal(safety_restrict(s, 1000u), 0u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
}

/* ---- SI-2 debounce ------------------------------------------------------- */

static void test_SI_2_bumper_asserts_after_10ms_stable(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, 0u, 1000u);
    step(s, L_BUMPER_L, 1005u);
    step(s, L_BUMPER_L, 1010u); /* 5 ms stable */
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    assert_int_equal(safety_restrict(s, 1010u), 0u);
    step(s, L_BUMPER_L, 1015u); /* 10 ms stable */
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFEu);
    assert_int_equal(safety_restrict(s, 1015u), FWD);
}

static void test_SI_2_bumper_bounce_does_not_assert(void **state)
{
    (void)state;
    safety_t *s = fresh();
    /* Two active readings (5 ms), one inactive, repeated for 300 ms. */
    for (uint32_t t = 1000u; t < 1300u; t += 15u) {
        step(s, L_BUMPER_R, t);
        step(s, L_BUMPER_R, t + 5u);
        step(s, 0u, t + 10u);
        assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
        assert_int_equal(safety_restrict(s, t + 10u), 0u);
    }
    assert_int_equal(safety_assertions(s, 1u, NULL), 0u);
    step(s, L_BUMPER_R, 1305u);
    step(s, L_BUMPER_R, 1310u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    step(s, L_BUMPER_R, 1315u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFDu);
}

static void test_SI_2_bumper_release_after_50ms_stable(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_BUMPER_L, 1000u, 1095u); /* asserted at 1010 */
    run(s, 0u, 1100u, 1145u);         /* 45 ms inactive */
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFEu);
    step(s, 0u, 1150u); /* 50 ms */
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);

    /* A bounce inside the 50 ms restarts it. */
    run(s, L_BUMPER_L, 2000u, 2095u);
    run(s, 0u, 2100u, 2140u);
    step(s, L_BUMPER_L, 2145u);
    run(s, 0u, 2150u, 2195u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFEu);
    step(s, 0u, 2200u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
}

static void test_SI_2_cliff_asserts_on_first_drop_reading(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, 0u, 1000u);
    step(s, L_CLIFF_FR, 1005u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFF7u);
    assert_int_equal(safety_restrict(s, 1005u), FWD);
}

static void test_SI_2_cliff_release_needs_100ms_and_two_floor_readings(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, L_CLIFF_FL, 1000u);
    run(s, 0u, 1005u, 1100u); /* first floor 1005: 95 ms at 1100 */
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFBu);
    step(s, 0u, 1105u); /* 100 ms, 21 readings */
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);

    /* Sparse readings: drop 2000, floor 2010, drop 2050, then floor from
     * 2150. 100 ms after the last drop (2150) there is only one floor
     * reading; 2160 has two but only 10 ms; 2250 has 100 ms and four. */
    step(s, L_CLIFF_FL, 2000u);
    step(s, 0u, 2010u);
    step(s, L_CLIFF_FL, 2050u);
    step(s, 0u, 2150u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFBu);
    step(s, 0u, 2160u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFBu);
    step(s, 0u, 2245u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFBu);
    step(s, 0u, 2250u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
}

static void test_SI_2_wheel_drop_asserts_20ms_releases_200ms(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_DROP_L, 1000u, 1015u);
    assert_false(safety_wheel_drop(s));
    step(s, L_DROP_L, 1020u);
    assert_true(safety_wheel_drop(s));
    run(s, 0u, 1100u, 1295u);
    assert_true(safety_wheel_drop(s));
    step(s, 0u, 1300u);
    assert_false(safety_wheel_drop(s));
}

static void test_SI_2_estop_immediate_release_500ms(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, 0u, 995u);
    step(s, L_ESTOP, 1000u);
    assert_true(safety_estop(s));
    assert_int_equal(safety_restrict(s, 1000u) & DIS, DIS);
    run(s, 0u, 1005u, 1500u); /* 495 ms inactive */
    assert_true(safety_estop(s));
    step(s, 0u, 1505u);
    assert_false(safety_estop(s));
}

static void test_SI_2_brake_asserts_20ms_releases_500ms(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_BRAKE, 1000u, 1015u);
    assert_false(safety_brake(s));
    assert_int_equal(safety_restrict(s, 1015u), 0u);
    step(s, L_BRAKE, 1020u);
    assert_true(safety_brake(s));
    run(s, 0u, 1100u, 1595u);
    assert_true(safety_brake(s));
    step(s, 0u, 1600u);
    assert_false(safety_brake(s));
}

/* ---- SI-3 reporting ------------------------------------------------------ */

static void test_SI_3_bitmap_active_low_unused_ones(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, 0u, 1000u, 1100u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    run(s, L_BUMPER_R | L_CLIFF_RR, 1105u, 1200u);
    /* ~(bit 1 | bit 5) = ~0x22 */
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFDDu);
    /* E-stop, brake and wheel drop are not in this bitmap. */
    run(s, L_BUMPER_R | L_CLIFF_RR | L_ESTOP | L_BRAKE | L_DROP_L, 1205u, 1300u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFDDu);
}

static void test_SI_3_hold_does_not_affect_report(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_BUMPER_L, 1000u, 1095u);
    run(s, 0u, 1100u, 1150u); /* released at 1150, hold to 1450 */
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    assert_int_equal(safety_restrict(s, 1150u), FWD);
    run(s, L_DROP_R, 2000u, 2095u);
    run(s, 0u, 2100u, 2300u); /* released at 2300, hold to 3300 */
    assert_false(safety_wheel_drop(s));
    assert_int_equal(safety_restrict(s, 2300u), BOTH);
}

/* ---- SI-4 direction ------------------------------------------------------ */

static void test_SI_4_rear_cliff_blocks_backward(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, L_CLIFF_RL, 1000u);
    assert_int_equal(safety_restrict(s, 1000u), BWD);
    step(s, L_CLIFF_RL | L_CLIFF_FR, 1005u);
    assert_int_equal(safety_restrict(s, 1005u), BOTH);
}

static void test_SI_4_x_zero_blocks_forward(void **state)
{
    (void)state;
    safety_t *s = fresh();
    g_cfg.safety[2].x_mm = 0;
    g_cfg.safety[3].x_mm = -1;
    step(s, L_CLIFF_FL, 1000u);
    assert_int_equal(safety_restrict(s, 1000u), FWD);
    s = fresh();
    g_cfg.safety[2].x_mm = 0;
    g_cfg.safety[3].x_mm = -1;
    step(s, L_CLIFF_FR, 1000u);
    assert_int_equal(safety_restrict(s, 1000u), BWD);
}

static void test_SI_4_blocks_override(void **state)
{
    (void)state;
    safety_t *s = fresh();
    g_cfg.safety[0].blocks = SAFETY_BLOCKS_BACKWARD; /* front bumper, x 120 */
    g_cfg.safety[4].blocks = SAFETY_BLOCKS_FORWARD;  /* rear cliff, x -150 */
    g_cfg.safety[3].blocks = SAFETY_BLOCKS_BOTH;
    run(s, L_BUMPER_L, 1000u, 1010u);
    assert_int_equal(safety_restrict(s, 1010u), BWD);
    s = fresh();
    g_cfg.safety[4].blocks = SAFETY_BLOCKS_FORWARD;
    step(s, L_CLIFF_RL, 1000u);
    assert_int_equal(safety_restrict(s, 1000u), FWD);
    s = fresh();
    g_cfg.safety[3].blocks = SAFETY_BLOCKS_BOTH;
    step(s, L_CLIFF_FR, 1000u);
    assert_int_equal(safety_restrict(s, 1000u), BOTH);
}

/* ---- SI-5 reaction ------------------------------------------------------- */

static void test_SI_5_forward_blocked_reverse_allowed(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_BUMPER_L, 1000u, 1010u);
    uint8_t mask = safety_restrict(s, 1010u);
    assert_int_equal(mask, FWD); /* not BACKWARD, not DISABLE */

    /* Through the motion chain: 200 mm/s forward is cut to 0 at once;
     * -200 mm/s backward starts its ramp (1000 mm/s^2 * 10 ms = 10 mm/s). */
    const kin_limits_t lim = {500, 2000, 800, 1000, 1500, 3000, 4000};
    motion_t m;
    int32_t w[2] = {1, 1};
    motion_init(&m, &lim, 118 * 65536, 500u, 1000u, 10u);
    motion_cmd_wheels(&m, 200, 200, 1010u);
    (void)motion_tick(&m, mask, 1020u, w);
    assert_int_equal(w[0], 0);
    assert_int_equal(w[1], 0);
    motion_cmd_wheels(&m, -200, -200, 1020u);
    (void)motion_tick(&m, mask, 1030u, w);
    assert_int_equal(w[0], -10 * 65536);
    assert_int_equal(w[1], -10 * 65536);
}

/* ---- SI-7 hold time ------------------------------------------------------ */

static void test_SI_7_bumper_hold_300ms_restarts_on_reassert(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_BUMPER_L, 1000u, 1095u); /* asserted 1010 */
    run(s, 0u, 1100u, 1150u);         /* released 1150 */
    for (uint32_t t = 1155u; t <= 1295u; t += 5u) {
        step(s, 0u, t);
        assert_int_equal(safety_restrict(s, t), FWD);
    }
    run(s, L_BUMPER_L, 1300u, 1315u); /* asserted again at 1310 */
    run(s, 0u, 1320u, 1370u);         /* released 1370, hold to 1670 */
    run(s, 0u, 1375u, 1665u);
    assert_int_equal(safety_restrict(s, 1665u), FWD);
    step(s, 0u, 1670u);
    assert_int_equal(safety_restrict(s, 1670u), 0u);

    /* Without the re-assertion the first hold would have ended at 1450. */
    s = fresh();
    run(s, L_BUMPER_L, 1000u, 1095u);
    run(s, 0u, 1100u, 1445u);
    assert_int_equal(safety_restrict(s, 1445u), FWD);
    step(s, 0u, 1450u);
    assert_int_equal(safety_restrict(s, 1450u), 0u);
}

static void test_SI_7_cliff_hold_500ms(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, L_CLIFF_RR, 1000u);
    run(s, 0u, 1005u, 1105u); /* released 1105, hold to 1605 */
    run(s, 0u, 1110u, 1600u);
    assert_int_equal(safety_restrict(s, 1600u), BWD);
    step(s, 0u, 1605u);
    assert_int_equal(safety_restrict(s, 1605u), 0u);
}

/* ---- SI-9 wheel drop ----------------------------------------------------- */

static void test_SI_9_wheel_drop_blocks_both(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_DROP_R, 1000u, 1015u);
    assert_int_equal(safety_restrict(s, 1015u), 0u);
    step(s, L_DROP_R, 1020u);
    assert_true(safety_wheel_drop(s)); /* TRACTION_LOST for either wheel */
    assert_int_equal(safety_restrict(s, 1020u), BOTH);
    run(s, L_DROP_R, 1025u, 1095u);
    run(s, 0u, 1100u, 1300u); /* released 1300, hold to 2300 */
    run(s, 0u, 1305u, 2295u);
    assert_int_equal(safety_restrict(s, 2295u), BOTH);
    step(s, 0u, 2300u);
    assert_int_equal(safety_restrict(s, 2300u), 0u);
}

/* ---- SI-10 / SI-11 e-stop and brake restart ------------------------------ */

static void test_SI_10_estop_needs_release_and_zero_command(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, L_ESTOP, 1000u);
    assert_int_equal(safety_restrict(s, 1000u), DIS);
    safety_on_motion_cmd(s, true, 1002u); /* while active: does not count */
    run(s, 0u, 1005u, 1300u);
    safety_on_motion_cmd(s, true, 1300u); /* before the 500 ms: does not count */
    run(s, 0u, 1305u, 1500u);
    safety_on_motion_cmd(s, true, 1502u); /* just before the release: does not count */
    step(s, 0u, 1505u);                   /* released 1505 */
    assert_false(safety_estop(s));
    assert_int_equal(safety_restrict(s, 1505u), DIS);
    run(s, 0u, 1510u, 1600u);
    safety_on_motion_cmd(s, false, 1600u); /* non-zero: does not count */
    run(s, 0u, 1605u, 1700u);
    assert_int_equal(safety_restrict(s, 1700u), DIS);
    safety_on_motion_cmd(s, true, 1700u);
    assert_int_equal(safety_restrict(s, 1700u), 0u);

    /* A new press needs a new restart. */
    step(s, L_ESTOP, 2000u);
    run(s, 0u, 2005u, 2505u);
    assert_int_equal(safety_restrict(s, 2505u), DIS);
    safety_on_motion_cmd(s, true, 2510u);
    assert_int_equal(safety_restrict(s, 2510u), 0u);
}

static void test_SI_10_bounce_restarts_500ms(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, L_ESTOP, 1000u);
    run(s, 0u, 1005u, 1400u);
    step(s, L_ESTOP, 1405u); /* re-asserts at once */
    run(s, 0u, 1410u, 1905u);
    assert_true(safety_estop(s));
    safety_on_motion_cmd(s, true, 1905u);
    assert_int_equal(safety_restrict(s, 1905u), DIS);
    step(s, 0u, 1910u); /* 500 ms after 1410 */
    assert_false(safety_estop(s));
    safety_on_motion_cmd(s, true, 1910u);
    assert_int_equal(safety_restrict(s, 1910u), 0u);
}

static void test_SI_10_watchdog_expiry_also_rearms(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, L_ESTOP, 1000u);
    run(s, 0u, 1005u, 1200u);
    safety_on_watchdog_expired(s, 1200u); /* before the release */
    run(s, 0u, 1205u, 2000u);
    assert_int_equal(safety_restrict(s, 2000u), DIS);
    safety_on_watchdog_expired(s, 2000u);
    assert_int_equal(safety_restrict(s, 2000u), 0u);
}

static void test_SI_11_brake_release_disables(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_BRAKE, 1000u, 1015u);
    assert_int_equal(safety_restrict(s, 1015u), 0u);
    step(s, L_BRAKE, 1020u);
    assert_true(safety_brake(s));
    assert_int_equal(safety_restrict(s, 1020u), DIS);
    run(s, 0u, 1100u, 1595u);
    safety_on_watchdog_expired(s, 1597u); /* just before the release: does not count */
    step(s, 0u, 1600u);                   /* released 1600 */
    assert_false(safety_brake(s));
    assert_int_equal(safety_restrict(s, 1600u), DIS);
    safety_on_motion_cmd(s, true, 1600u);
    assert_int_equal(safety_restrict(s, 1600u), 0u);
}

static void test_SI_11_estop_and_brake_both_must_release(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_ESTOP | L_BRAKE, 1000u, 1100u);
    run(s, L_BRAKE, 1105u, 1700u); /* e-stop released at 1605 */
    assert_false(safety_estop(s));
    assert_true(safety_brake(s));
    safety_on_motion_cmd(s, true, 1700u);
    assert_int_equal(safety_restrict(s, 1700u), DIS);
    run(s, 0u, 1705u, 2205u); /* brake released at 2205 */
    assert_int_equal(safety_restrict(s, 2205u), DIS);
    safety_on_motion_cmd(s, true, 2205u);
    assert_int_equal(safety_restrict(s, 2205u), 0u);
}

/* ---- SI-12 fail-safe sensors --------------------------------------------- */

static void test_SI_12_blinded_cliff_reads_triggered_and_inhibits(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, 0u, 995u);
    step_full(s, 0u, L_CLIFF_FR, true, 1000u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFF7u);
    assert_int_equal(safety_restrict(s, 1000u), FWD);
    step_full(s, 0u, L_CLIFF_FR | L_CLIFF_RR, true, 1005u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFD7u);
    assert_int_equal(safety_restrict(s, 1005u), BOTH);
    /* Valid floor again: normal cliff release, 100 ms. */
    run(s, 0u, 1010u, 1105u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFD7u);
    step(s, 0u, 1110u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
}

static void test_SI_12_cliff_fault_after_1s_warn_if_ignored(void **state)
{
    (void)state;
    safety_t *s = fresh();
    hc_level_t lvl = HC_LEVEL_FATAL;
    run_full(s, 0u, L_CLIFF_FL, true, 1000u, 1995u);
    assert_false(safety_cliff_fault(s, 2u, 1995u, &lvl));
    assert_int_equal(lvl, HC_LEVEL_NONE);
    step_full(s, 0u, L_CLIFF_FL, true, 2000u);
    assert_true(safety_cliff_fault(s, 2u, 2000u, &lvl));
    assert_int_equal(lvl, HC_LEVEL_ERROR);
    assert_false(safety_cliff_fault(s, 3u, 2000u, NULL));
    step(s, 0u, 2005u); /* valid again */
    assert_false(safety_cliff_fault(s, 2u, 2005u, &lvl));
    assert_int_equal(lvl, HC_LEVEL_NONE);

    /* Ignored: reads "not triggered", no inhibit, listed at WARN. */
    s = fresh();
    g_cfg.safety[2].ignored = true;
    run_full(s, 0u, L_CLIFF_FL, true, 1000u, 2500u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    assert_int_equal(safety_restrict(s, 2500u), 0u);
    assert_true(safety_cliff_fault(s, 2u, 2500u, &lvl));
    assert_int_equal(lvl, HC_LEVEL_WARN);
    run(s, 0u, 2505u, 3000u); /* measuring again: still visible while ignored */
    assert_true(safety_cliff_fault(s, 2u, 3000u, &lvl));
    assert_int_equal(lvl, HC_LEVEL_WARN);
    /* Override removed while blinded: triggered at once, ERROR after 1 s. */
    g_cfg.safety[2].ignored = false;
    run_full(s, 0u, L_CLIFF_FL, true, 3005u, 3995u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFBu);
    assert_int_equal(safety_restrict(s, 3995u), FWD);
    assert_false(safety_cliff_fault(s, 2u, 3995u, &lvl));
    step_full(s, 0u, L_CLIFF_FL, true, 4005u);
    assert_true(safety_cliff_fault(s, 2u, 4005u, &lvl));
    assert_int_equal(lvl, HC_LEVEL_ERROR);
}

static void test_SI_12_ignored_bumper_reads_not_triggered(void **state)
{
    (void)state;
    safety_t *s = fresh();
    g_cfg.safety[1].ignored = true;
    run(s, L_BUMPER_R, 1000u, 1100u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    assert_int_equal(safety_restrict(s, 1100u), 0u);
    assert_false(safety_cliff_fault(s, 1u, 1100u, NULL)); /* a bumper is no cliff */
}

static void test_SI_12_sensor_board_lost(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_BUMPER_L, 900u, 995u); /* left bumper pressed, asserted 910 */
    assert_false(safety_sensor_board_down(s));
    step_full(s, 0u, 0u, false, 1000u);
    assert_true(safety_sensor_board_down(s));
    /* Every cliff triggered (~0x3C), the bumper keeps its last state. */
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFC2u);
    assert_int_equal(safety_restrict(s, 1000u), BOTH);
    run_full(s, 0u, 0u, false, 1005u, 1995u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFC2u);
    assert_false(safety_cliff_fault(s, 4u, 1995u, NULL));
    step_full(s, 0u, 0u, false, 2000u);
    for (uint8_t id = 2u; id <= 5u; id++) {
        hc_level_t lvl = HC_LEVEL_NONE;
        assert_true(safety_cliff_fault(s, id, 2000u, &lvl));
        assert_int_equal(lvl, HC_LEVEL_ERROR);
    }
    /* Board back with floor and bumper free: cliffs release after 100 ms,
     * the bumper after 50 ms. */
    step(s, 0u, 2005u);
    assert_false(safety_sensor_board_down(s));
    assert_false(safety_cliff_fault(s, 2u, 2005u, NULL));
    run(s, 0u, 2010u, 2050u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFC2u);
    step(s, 0u, 2055u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFC3u);
    run(s, 0u, 2060u, 2100u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFC3u);
    step(s, 0u, 2105u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
}

static void test_SI_12_invalid_switch_line_holds_state(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, L_ESTOP, 1000u);
    /* E-stop line cannot measure for 1 s: no release progress. */
    run_full(s, 0u, L_ESTOP, true, 1005u, 2000u);
    assert_true(safety_estop(s));
    run(s, 0u, 2005u, 2500u);
    assert_true(safety_estop(s));
    step(s, 0u, 2505u);
    assert_false(safety_estop(s));
}

/* ---- SI-13 stuck bumper -------------------------------------------------- */

static void test_SI_13_stuck_bumper_after_10s(void **state)
{
    (void)state;
    safety_t *s = fresh();
    step(s, 0u, 995u);
    run(s, L_BUMPER_R, 1000u, 10995u); /* first active reading 1000 */
    assert_false(safety_bumper_stuck(s, 1u, 10995u));
    step(s, L_BUMPER_R, 11000u);
    assert_true(safety_bumper_stuck(s, 1u, 11000u));
    assert_false(safety_bumper_stuck(s, 0u, 11000u));
    assert_int_equal(safety_restrict(s, 11000u), FWD); /* inhibit continues */
    run(s, 0u, 11005u, 11050u);
    assert_true(safety_bumper_stuck(s, 1u, 11050u));
    step(s, 0u, 11055u); /* released: 50 ms after 11005 */
    assert_false(safety_bumper_stuck(s, 1u, 11055u));
}

/* ---- SI-14 counters ------------------------------------------------------ */

static void test_SI_14_counters(void **state)
{
    (void)state;
    safety_t *s = fresh();
    uint32_t last = 7u;
    assert_int_equal(safety_assertions(s, 0u, &last), 0u);
    assert_int_equal(last, 0u);
    run(s, L_BUMPER_L, 1000u, 1100u);     /* assertion at 1010 */
    run(s, 0u, 1105u, 1200u);             /* released 1155 */
    step(s, L_BUMPER_L, 1205u);           /* a bounce: not counted */
    run(s, 0u, 1210u, 1300u);
    run(s, L_BUMPER_L, 1305u, 1400u);     /* assertion at 1315 */
    assert_int_equal(safety_assertions(s, 0u, &last), 2u);
    assert_int_equal(last, 1315u);
    step_full(s, 0u, L_CLIFF_RL, true, 1405u); /* blinded cliff counts */
    assert_int_equal(safety_assertions(s, 4u, &last), 1u);
    assert_int_equal(last, 1405u);
    step(s, L_ESTOP, 1410u);
    assert_int_equal(safety_input_assertions(s, SAFETY_INPUT_ESTOP, &last), 1u);
    assert_int_equal(last, 1410u);
    run(s, L_DROP_R | L_BRAKE, 1415u, 1435u); /* both at 1435 */
    assert_int_equal(safety_input_assertions(s, SAFETY_INPUT_WHEEL_DROP_RIGHT, &last), 1u);
    assert_int_equal(last, 1435u);
    assert_int_equal(safety_input_assertions(s, SAFETY_INPUT_BRAKE, &last), 1u);
    assert_int_equal(last, 1435u);
    assert_int_equal(safety_input_assertions(s, SAFETY_INPUT_WHEEL_DROP_LEFT, NULL), 0u);
    /* An ignored sensor is still counted for the service interface. */
    g_cfg.safety[3].ignored = true;
    step(s, L_CLIFF_FR, 1440u);
    assert_int_equal(safety_assertions(s, 3u, NULL), 1u);
    /* Saturation (white box). */
    assert_int_equal(s->sensors[1].id, 1);
    s->sensors[1].assertions = UINT32_MAX;
    run(s, L_BUMPER_R, 1445u, 1460u);
    assert_int_equal(safety_assertions(s, 1u, &last), UINT32_MAX);
    assert_int_equal(last, 1455u);
    /* The counters belong to the configured sensor: a slot given another
     * id starts again, and the old id is no longer counted anywhere. */
    g_cfg.safety[0].id = 9u;
    safety_configure(s, &g_cfg);
    assert_int_equal(safety_assertions(s, 0u, &last), 0u);
    assert_int_equal(last, 0u);
    assert_int_equal(safety_assertions(s, 9u, NULL), 0u);
    run(s, 0u, 1465u, 1600u);
    run(s, L_BUMPER_L, 1605u, 1700u); /* assertion at 1615 */
    assert_int_equal(safety_assertions(s, 9u, &last), 1u);
    assert_int_equal(last, 1615u);
    assert_int_equal(safety_assertions(s, 0u, NULL), 0u);
    /* the others kept theirs */
    assert_int_equal(safety_assertions(s, 4u, NULL), 1u);
}

/* ---- TM-2 clock wrap ----------------------------------------------------- */

static void test_TM_2_debounce_hold_and_fault_across_clock_wrap(void **state)
{
    (void)state;
    safety_t *s = fresh();
    /* E-stop at 0xFFFFFF00, inactive from 0xFFFFFF05: released at
     * 0xFFFFFF05 + 500 = 0x000000F9. */
    step(s, L_ESTOP, 0xFFFFFF00u);
    run(s, 0u, 0xFFFFFF05u, 0x000000F4u);
    assert_true(safety_estop(s));
    step(s, 0u, 0x000000F9u);
    assert_false(safety_estop(s));
    safety_on_motion_cmd(s, true, 0x000000F9u);
    assert_int_equal(safety_restrict(s, 0x000000F9u), 0u);

    /* Wheel drop from 0xFFFFFE00: asserted 0xFFFFFE14; inactive from
     * 0xFFFFFF04: released 0xFFFFFFCC, hold to 0xFFFFFFCC + 1000 = 0x3B4. */
    s = fresh();
    run(s, L_DROP_L, 0xFFFFFE00u, 0xFFFFFE0Fu);
    assert_false(safety_wheel_drop(s));
    step(s, L_DROP_L, 0xFFFFFE14u);
    assert_true(safety_wheel_drop(s));
    run(s, L_DROP_L, 0xFFFFFE19u, 0xFFFFFEFFu);
    run(s, 0u, 0xFFFFFF04u, 0xFFFFFFC7u);
    assert_true(safety_wheel_drop(s));
    step(s, 0u, 0xFFFFFFCCu);
    assert_false(safety_wheel_drop(s));
    run(s, 0u, 0xFFFFFFD1u, 0x000003AFu);
    assert_int_equal(safety_restrict(s, 0x000003AFu), BOTH);
    step(s, 0u, 0x000003B4u);
    assert_int_equal(safety_restrict(s, 0x000003B4u), 0u);

    /* Blinded cliff from 0xFFFFFE00: fault at 0xFFFFFE00 + 1000 = 0x1E8. */
    s = fresh();
    run_full(s, 0u, L_CLIFF_RR, true, 0xFFFFFE00u, 0x000001E3u);
    assert_false(safety_cliff_fault(s, 5u, 0x000001E3u, NULL));
    step_full(s, 0u, L_CLIFF_RR, true, 0x000001E8u);
    assert_true(safety_cliff_fault(s, 5u, 0x000001E8u, NULL));
}

static void test_TM_2_hold_does_not_return_after_full_clock_cycle(void **state)
{
    (void)state;
    safety_t *s = fresh();
    run(s, L_BUMPER_L, 1000u, 1095u);
    run(s, 0u, 1100u, 1150u); /* released 1150, hold to 1450 */
    /* Sparse readings over a whole u32 cycle (49.7 days): 1250 comes back
     * 100 ms "after" 1150 modulo 2^32, but the hold ended long ago. */
    step(s, 0u, 1150u + 0x80000000u);
    step(s, 0u, 1250u);
    assert_int_equal(safety_restrict(s, 1250u), 0u);
}

/* ---- bad configuration (untrusted: skipped, never asserted) -------------- */

static void test_bad_config_ignored_without_crash(void **state)
{
    (void)state;
    safety_t *s = fresh();
    g_cfg.safety[0].id = 40u;    /* id out of range */
    g_cfg.safety[1].input = 200u; /* line out of range */
    g_cfg.safety[2].kind = 7u;   /* unknown kind */
    g_cfg.safety[3].blocks = 9u; /* unknown blocks: fails safe to both */
    g_cfg.safety[3].x_mm = -150; /* AUTO would give backward only */
    g_cfg.safety[4].blocks = SAFETY_BLOCKS_BACKWARD;
    g_cfg.safety[5].blocks = SAFETY_BLOCKS_BACKWARD;
    for (unsigned i = 6u; i < SB_SAFETY_SENSORS_MAX; i++) {
        g_cfg.safety[i].id = 99u;
    }
    g_cfg.safety_num = 255u; /* more than the array holds */
    g_cfg.estop_input = SETTINGS_NO_INPUT;
    g_cfg.brake_input = 40u;
    g_cfg.wheel_drop_input[0] = SETTINGS_NO_INPUT;
    g_cfg.wheel_drop_input[1] = 32u;
    safety_init(s, &g_cfg);
    run_full(s, ALL_ONES, 0u, true, 1000u, 2000u);
    /* Only ids 3, 4, 5 are real: ~0x38. */
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFC7u);
    assert_int_equal(safety_restrict(s, 2000u), BOTH);
    assert_false(safety_estop(s));
    assert_false(safety_brake(s));
    assert_false(safety_wheel_drop(s));
    uint32_t last = 5u;
    assert_int_equal(safety_assertions(s, 40u, &last), 0u);
    assert_int_equal(last, 0u);
    assert_int_equal(safety_assertions(s, 255u, NULL), 0u);
    assert_int_equal(safety_input_assertions(s, (safety_input_t)9, NULL), 0u);
    assert_false(safety_bumper_stuck(s, 200u, 2000u));
    assert_false(safety_cliff_fault(s, 77u, 2000u, NULL));

    /* Fixing the entry at run time picks it up on the next update. */
    g_cfg.safety[0].id = 0u;
    run_full(s, ALL_ONES, 0u, true, 2005u, 2015u);
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFC6u);
}

/* ---- cached configuration (safety_configure / safety_sample) ------------- */

static void sample(safety_t *s, uint32_t active, uint32_t now_ms)
{
    safety_in_t in = {active, 0u, true, now_ms};
    safety_sample(s, &in);
}

static void test_cache_sample_uses_configure_not_cfg(void **state)
{
    (void)state;
    safety_t *s = fresh();
    /* Left bumper moved to line 7: safety_sample still reads line 0 ... */
    g_cfg.safety[0].input = 7u;
    for (uint32_t t = 1000u; t <= 1010u; t += 5u) {
        sample(s, L_BUMPER_L, t);
    }
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFEu);
    assert_int_equal(safety_restrict(s, 1010u), FWD);
    /* ... until safety_configure(): the slot restarts on its new line. */
    safety_configure(s, &g_cfg);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    sample(s, L_BUMPER_L, 1015u);
    assert_int_equal(safety_restrict(s, 1015u), 0u);
    for (uint32_t t = 1020u; t <= 1030u; t += 5u) {
        sample(s, 1u << 7, t);
    }
    assert_int_equal(safety_bumper_bitmap(s), 0xFFFFFFFEu);
    /* An override takes effect at once, without a restart of the slot. */
    g_cfg.safety[0].ignored = true;
    safety_configure(s, &g_cfg);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    assert_int_equal(safety_restrict(s, 1030u), 0u);
    g_cfg.safety[0].ignored = false;
    safety_configure(s, &g_cfg);
    assert_int_equal(safety_restrict(s, 1030u), FWD);
    /* A sensor dropped from the list stops inhibiting. */
    g_cfg.safety_num = 0u;
    safety_configure(s, &g_cfg);
    assert_int_equal(safety_restrict(s, 1030u), 0u);
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    /* An e-stop line removed from the settings is not read any more. */
    g_cfg.estop_input = SETTINGS_NO_INPUT;
    safety_configure(s, &g_cfg);
    sample(s, L_ESTOP, 1035u);
    assert_false(safety_estop(s));
}

/* The quiet shortcut: back to all-inactive after a press, a hold and a
 * blinded cliff, the module answers exactly as before; queries made while
 * quiet still see an ignored cliff. */
static void test_cache_quiet_after_activity(void **state)
{
    (void)state;
    safety_t *s = fresh();
    g_cfg.safety[3].ignored = true;
    safety_configure(s, &g_cfg);
    for (uint32_t t = 1000u; t <= 1010u; t += 5u) {
        sample(s, L_BUMPER_R, t);
    }
    assert_int_equal(safety_restrict(s, 1010u), FWD);
    /* released at 1065 (50 ms after the first inactive reading at 1015) */
    for (uint32_t t = 1015u; t <= 1065u; t += 5u) {
        sample(s, 0u, t);
    }
    assert_int_equal(safety_bumper_bitmap(s), ALL_ONES);
    assert_int_equal(safety_restrict(s, 1360u), FWD); /* SI-7 hold, 300 ms */
    for (uint32_t t = 1070u; t <= 1365u; t += 5u) {
        sample(s, 0u, t);
    }
    assert_int_equal(safety_restrict(s, 1365u), 0u);
    safety_in_t blind = {0u, L_CLIFF_FL, true, 1370u};
    safety_sample(s, &blind);
    assert_int_equal(safety_restrict(s, 1370u), FWD);
    /* released at 1475 (100 ms after 1375, the first valid floor reading),
     * then the 500 ms cliff hold */
    for (uint32_t t = 1375u; t <= 1970u; t += 5u) {
        sample(s, 0u, t);
    }
    assert_int_equal(safety_restrict(s, 1970u), FWD);
    sample(s, 0u, 1975u);
    assert_int_equal(safety_restrict(s, 1975u), 0u);
    hc_level_t lvl = HC_LEVEL_NONE;
    assert_false(safety_cliff_fault(s, 2u, 1975u, &lvl));
    assert_true(safety_cliff_fault(s, 3u, 1975u, &lvl));
    assert_int_equal(lvl, HC_LEVEL_WARN);
    assert_false(safety_bumper_stuck(s, 1u, 1975u));
    uint32_t last = 0;
    assert_int_equal(safety_assertions(s, 1u, &last), 1u);
    assert_int_equal(last, 1010u);
    assert_int_equal(safety_assertions(s, 2u, &last), 1u);
    assert_int_equal(last, 1370u);
    assert_false(safety_quiet(s)); /* cliff 3 is ignored */
    g_cfg.safety[3].ignored = false;
    safety_configure(s, &g_cfg);
    assert_true(safety_quiet(s));
    /* and a new press from quiet asserts on the same schedule */
    sample(s, L_BUMPER_L, 1980u);
    assert_false(safety_quiet(s)); /* a debounce is timing */
    sample(s, L_BUMPER_L, 1985u);
    assert_int_equal(safety_restrict(s, 1985u), 0u);
    sample(s, L_BUMPER_L, 1990u);
    assert_int_equal(safety_restrict(s, 1990u), FWD);
}

/* safety_slot_health() answers, slot by slot, as safety_bumper_stuck() and
 * safety_cliff_fault() do by id (ids unique, CF-2): through presses, a
 * stuck bumper, blinded and faulted cliffs, an ignored cliff, the board
 * lost, and back to quiet. */
static void check_slots_match_ids(const safety_t *s, uint32_t now_ms)
{
    unsigned valid = 0;
    for (unsigned i = 0; i < SB_SAFETY_SENSORS_MAX; i++) {
        safety_health_t r = safety_slot_health(s, i, now_ms);
        if (i >= safety_slot_count(s) || i >= g_cfg.safety_num) {
            assert_int_equal(r.id, SAFETY_IDS_MAX);
            continue;
        }
        const settings_safety_t *c = &g_cfg.safety[i];
        assert_int_equal(r.id, c->id);
        assert_int_equal(r.cliff, c->kind == (uint8_t)SAFETY_KIND_CLIFF);
        valid++;
        if (r.cliff) {
            hc_level_t lvl = HC_LEVEL_FATAL;
            bool f = safety_cliff_fault(s, c->id, now_ms, &lvl);
            assert_int_equal(r.level, (uint8_t)lvl);
            assert_int_equal(f, r.level != (uint8_t)HC_LEVEL_NONE);
        } else {
            bool f = safety_bumper_stuck(s, c->id, now_ms);
            assert_int_equal(r.level, f ? (uint8_t)HC_LEVEL_WARN : (uint8_t)HC_LEVEL_NONE);
        }
    }
    assert_int_equal(valid, g_cfg.safety_num);
}

static void test_slot_health_matches_id_queries(void **state)
{
    (void)state;
    safety_t *s = fresh();
    g_cfg.safety[5].ignored = true; /* a rear cliff overridden */
    uint32_t t = 1000u;
    check_slots_match_ids(s, t);
    for (; t < 1100u; t += 5u) { /* bumper L pressed, cliff FL blinded */
        step_full(s, L_BUMPER_L, L_CLIFF_FL, true, t);
        check_slots_match_ids(s, t);
    }
    for (; t < 12500u; t += 5u) { /* ... long enough to be stuck / faulted */
        step_full(s, L_BUMPER_L | L_CLIFF_RL, L_CLIFF_FL, true, t);
        if (t % 500u == 0u) {
            check_slots_match_ids(s, t);
        }
    }
    check_slots_match_ids(s, t);
    for (; t < 13000u; t += 5u) { /* the board lost */
        step_full(s, 0u, 0u, false, t);
        check_slots_match_ids(s, t);
    }
    for (; t < 16000u; t += 5u) { /* back to quiet */
        step(s, 0u, t);
        if (t % 100u == 0u) {
            check_slots_match_ids(s, t);
        }
    }
    check_slots_match_ids(s, t);
    assert_int_equal(safety_slot_health(s, 255u, t).id, SAFETY_IDS_MAX);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_MS_1_disabled_until_first_update),
        cmocka_unit_test(test_SI_2_bumper_asserts_after_10ms_stable),
        cmocka_unit_test(test_SI_2_bumper_bounce_does_not_assert),
        cmocka_unit_test(test_SI_2_bumper_release_after_50ms_stable),
        cmocka_unit_test(test_SI_2_cliff_asserts_on_first_drop_reading),
        cmocka_unit_test(test_SI_2_cliff_release_needs_100ms_and_two_floor_readings),
        cmocka_unit_test(test_SI_2_wheel_drop_asserts_20ms_releases_200ms),
        cmocka_unit_test(test_SI_2_estop_immediate_release_500ms),
        cmocka_unit_test(test_SI_2_brake_asserts_20ms_releases_500ms),
        cmocka_unit_test(test_SI_3_bitmap_active_low_unused_ones),
        cmocka_unit_test(test_SI_3_hold_does_not_affect_report),
        cmocka_unit_test(test_SI_4_rear_cliff_blocks_backward),
        cmocka_unit_test(test_SI_4_x_zero_blocks_forward),
        cmocka_unit_test(test_SI_4_blocks_override),
        cmocka_unit_test(test_SI_5_forward_blocked_reverse_allowed),
        cmocka_unit_test(test_SI_7_bumper_hold_300ms_restarts_on_reassert),
        cmocka_unit_test(test_SI_7_cliff_hold_500ms),
        cmocka_unit_test(test_SI_9_wheel_drop_blocks_both),
        cmocka_unit_test(test_SI_10_estop_needs_release_and_zero_command),
        cmocka_unit_test(test_SI_10_bounce_restarts_500ms),
        cmocka_unit_test(test_SI_10_watchdog_expiry_also_rearms),
        cmocka_unit_test(test_SI_11_brake_release_disables),
        cmocka_unit_test(test_SI_11_estop_and_brake_both_must_release),
        cmocka_unit_test(test_SI_12_blinded_cliff_reads_triggered_and_inhibits),
        cmocka_unit_test(test_SI_12_cliff_fault_after_1s_warn_if_ignored),
        cmocka_unit_test(test_SI_12_ignored_bumper_reads_not_triggered),
        cmocka_unit_test(test_SI_12_sensor_board_lost),
        cmocka_unit_test(test_SI_12_invalid_switch_line_holds_state),
        cmocka_unit_test(test_SI_13_stuck_bumper_after_10s),
        cmocka_unit_test(test_SI_14_counters),
        cmocka_unit_test(test_TM_2_debounce_hold_and_fault_across_clock_wrap),
        cmocka_unit_test(test_TM_2_hold_does_not_return_after_full_clock_cycle),
        cmocka_unit_test(test_bad_config_ignored_without_crash),
        cmocka_unit_test(test_cache_sample_uses_configure_not_cfg),
        cmocka_unit_test(test_cache_quiet_after_activity),
        cmocka_unit_test(test_slot_health_matches_id_queries),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
