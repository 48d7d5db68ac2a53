/* SPDX-License-Identifier: MIT */
/* Motion command path and safety chain tests (behaviour.md §2, §3, SI-5).
 * Pure logic with literal times, tick 10 ms, configuration defaults (§10):
 * v_max 500 mm/s, w_max 2000 mrad/s, wheel_max 800 mm/s, accel 1000,
 * decel 1500, quick 3000 mm/s^2, ang_accel 4000 mrad/s^2, cmd timeout
 * 500 ms, liveness 1000 ms, R = 118 mm.
 *
 * Hand-computed constants (mm/s Q16 = mm/s * 65536):
 *   accel step  1000 mm/s^2 * 10 ms = 10 mm/s  = 655360
 *   decel step  1500 mm/s^2 * 10 ms = 15 mm/s  = 983040
 *   ang step    4000 mrad/s^2 * 10 ms = 0.04 rad/s = 2621.44 -> 2621 (floor)
 *   vx 0x3333 m/s Q16 = 13107 * 1000 = 13107000 (199.997 mm/s)
 *   v_max 500 mm/s = 32768000; w_max 2 rad/s = 131072
 *   R = 118 << 16 = 7733248
 *
 * No spec deviation was found here; a test that finds one must assert the
 * spec and be marked "SPEC DEVIATION" (style.md §10). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "proto/sb_defs.h"
#include "slambase/kin.h"
#include "slambase/motion.h"

#define R118_Q16 (118 * 65536)
#define ACC_STEP 655360
#define DEC_STEP 983040
#define VX_0_2 0x3333
#define V_0_2 13107000
#define WRAP_MS 0xFFFFFFF0u
#define NOMASK 0u

static motion_t g_m;

static motion_t *fresh(void)
{
    const kin_limits_t lim = {500, 2000, 800, 1000, 1500, 3000, 4000};
    motion_init(&g_m, &lim, R118_Q16, 500u, 1000u, 10u);
    return &g_m;
}

static int32_t g_w[2];

/* One tick; the wheel set-points land in g_w. */
static bool tick(motion_t *m, uint8_t mask, uint32_t now_ms)
{
    g_w[0] = 0x7EADBEEF;
    g_w[1] = 0x7EADBEEF;
    return motion_tick(m, mask, now_ms, g_w);
}

static void assert_wheels(int32_t left, int32_t right)
{
    assert_int_equal(g_w[0], left);
    assert_int_equal(g_w[1], right);
}

/* Command 0.2 m/s at t0, tick every 10 ms to t0 + 200: at full target. */
static void run_to_0_2(motion_t *m, uint32_t t0)
{
    motion_cmd_velocity(m, VX_0_2, 0, 0, t0);
    for (uint32_t k = 1; k <= 20u; k++) {
        (void)tick(m, NOMASK, t0 + 10u * k);
    }
    assert_wheels(V_0_2, V_0_2);
}

/* ---- MS-3 power-up ------------------------------------------------------- */

static void test_MS_3_zero_until_first_command(void **state)
{
    (void)state;
    motion_t *m = fresh();
    for (uint32_t t = 10u; t <= 3000u; t += 10u) {
        if (t % 100u == 0u) {
            motion_link_frame(m, t); /* frames of other kinds */
        }
        (void)tick(m, NOMASK, t);
        assert_wheels(0, 0);
    }
    assert_int_equal(m->v_mm_s_q16, 0);
    assert_int_equal(m->w_rad_s_q16, 0);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 3000u);
    (void)tick(m, NOMASK, 3010u);
    assert_wheels(ACC_STEP, ACC_STEP);
}

/* ---- KI-7 ramps ---------------------------------------------------------- */

static void test_KI_7_ramp_10_mm_s_per_tick(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_cmd_velocity(m, VX_0_2, 0, 0, 0u);
    for (int32_t k = 1; k <= 19; k++) {
        (void)tick(m, NOMASK, (uint32_t)k * 10u);
        assert_wheels(ACC_STEP * k, ACC_STEP * k);
    }
    /* Tick 20 would be 13107200 > 13107000: lands on the target. */
    (void)tick(m, NOMASK, 200u);
    assert_wheels(V_0_2, V_0_2);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 200u);
    for (uint32_t t = 210u; t <= 600u; t += 10u) {
        (void)tick(m, NOMASK, t);
        assert_wheels(V_0_2, V_0_2);
    }
}

static void test_KI_7_sign_reversal_decelerates_through_zero(void **state)
{
    (void)state;
    motion_t *m = fresh();
    run_to_0_2(m, 0u);
    motion_cmd_velocity(m, -VX_0_2, 0, 0, 200u);
    /* 13 decel steps: 13107000 - 13 * 983040 = 327480, then 0. */
    for (int32_t k = 1; k <= 13; k++) {
        (void)tick(m, NOMASK, 200u + 10u * (uint32_t)k);
        assert_wheels(V_0_2 - DEC_STEP * k, V_0_2 - DEC_STEP * k);
    }
    (void)tick(m, NOMASK, 340u);
    assert_wheels(0, 0);
    (void)tick(m, NOMASK, 350u); /* then accelerate backwards */
    assert_wheels(-ACC_STEP, -ACC_STEP);
}

static void test_KI_7_angular_ramp_and_wheels(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_cmd_velocity(m, VX_0_2, 0, 0x8000, 0u); /* 0.5 rad/s */
    (void)tick(m, NOMASK, 10u);
    /* v 655360, w 2621: wR = floor((2621 * 7733248 + 32768) / 65536)
     * = 2621 * 118 = 309278. vl = 346082, vr = 964638. */
    assert_int_equal(m->w_rad_s_q16, 2621);
    assert_wheels(655360 - 309278, 655360 + 309278);
    for (uint32_t k = 2; k <= 12u; k++) {
        (void)tick(m, NOMASK, 10u * k);
    }
    assert_int_equal(m->w_rad_s_q16, 12 * 2621); /* 31452 */
    (void)tick(m, NOMASK, 130u);
    assert_int_equal(m->w_rad_s_q16, 0x8000);
}

/* ---- MS-2 motion-command watchdog ---------------------------------------- */

static void test_MS_2_watchdog_drops_target_at_500ms_not_499(void **state)
{
    (void)state;
    motion_t *m = fresh();
    run_to_0_2(m, 0u);
    for (uint32_t t = 210u; t <= 490u; t += 10u) {
        (void)tick(m, NOMASK, t);
        assert_wheels(V_0_2, V_0_2);
    }
    (void)tick(m, NOMASK, 499u);
    assert_wheels(V_0_2, V_0_2);
    assert_int_equal(m->wd_expiries, 0);
    /* Expired: RAMP at 1500 mm/s^2, 15 mm/s per tick. */
    (void)tick(m, NOMASK, 500u);
    assert_wheels(V_0_2 - DEC_STEP, V_0_2 - DEC_STEP);
    assert_int_equal(m->wd_expiries, 1);
    for (int32_t k = 2; k <= 13; k++) {
        (void)tick(m, NOMASK, 500u + 10u * (uint32_t)(k - 1));
        assert_wheels(V_0_2 - DEC_STEP * k, V_0_2 - DEC_STEP * k);
    }
    (void)tick(m, NOMASK, 630u);
    assert_wheels(0, 0);
    (void)tick(m, NOMASK, 2000u);
    assert_wheels(0, 0);
    assert_int_equal(m->wd_expiries, 1);
    /* The next command accelerates through the normal ramp. */
    motion_cmd_velocity(m, VX_0_2, 0, 0, 2005u);
    (void)tick(m, NOMASK, 2010u);
    assert_wheels(ACC_STEP, ACC_STEP);
}

static void test_MS_2_watchdog_fed_only_by_motion(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_link_frame(m, 0u);
    run_to_0_2(m, 0u);
    /* Sensor polls, SYNC, events...: valid frames every 10 ms. */
    for (uint32_t t = 210u; t <= 490u; t += 10u) {
        motion_link_frame(m, t);
        (void)tick(m, NOMASK, t);
    }
    motion_link_frame(m, 500u);
    assert_false(tick(m, NOMASK, 500u)); /* no liveness loss either */
    assert_wheels(V_0_2 - DEC_STEP, V_0_2 - DEC_STEP);
    assert_int_equal(m->wd_expiries, 1);
    /* SET_BASE_MOTOR feeds it too: 200/200 mm/s keeps the target. */
    motion_t *m2 = fresh();
    motion_cmd_wheels(m2, 200, 200, 0u);
    for (uint32_t t = 10u; t <= 890u; t += 10u) {
        if (t == 400u) {
            motion_cmd_wheels(m2, 200, 200, t);
        }
        (void)tick(m2, NOMASK, t);
    }
    assert_wheels(200 * 65536, 200 * 65536);
    (void)tick(m2, NOMASK, 900u);
    assert_wheels(200 * 65536 - DEC_STEP, 200 * 65536 - DEC_STEP);
}

static void test_MS_2_zero_target_expiry_not_counted(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_cmd_velocity(m, 0, 0, 0, 0u);
    for (uint32_t t = 10u; t <= 1000u; t += 10u) {
        (void)tick(m, NOMASK, t);
    }
    assert_int_equal(m->wd_expiries, 0);
}

static void test_MS_2_watchdog_across_clock_wrap(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_cmd_velocity(m, VX_0_2, 0, 0, WRAP_MS);
    uint32_t t = WRAP_MS;
    for (uint32_t k = 1; k <= 49u; k++) {
        t = WRAP_MS + 10u * k; /* wraps after k = 1 */
        (void)tick(m, NOMASK, t);
    }
    assert_wheels(V_0_2, V_0_2);
    /* 0xFFFFFFF0 + 499 = 0x000001E3, + 500 = 0x000001E4. */
    (void)tick(m, NOMASK, 0x000001E3u);
    assert_wheels(V_0_2, V_0_2);
    (void)tick(m, NOMASK, 0x000001E4u);
    assert_wheels(V_0_2 - DEC_STEP, V_0_2 - DEC_STEP);
}

/* ---- MS-4 link liveness -------------------------------------------------- */

static void test_MS_4_liveness_expires_once_after_1000ms(void **state)
{
    (void)state;
    motion_t *m = fresh();
    /* Not armed before the first valid frame. */
    for (uint32_t t = 10u; t <= 5000u; t += 10u) {
        assert_false(tick(m, NOMASK, t));
    }
    motion_link_frame(m, 6000u);
    for (uint32_t t = 6010u; t <= 6990u; t += 10u) {
        assert_false(tick(m, NOMASK, t));
    }
    assert_false(tick(m, NOMASK, 6999u));
    assert_true(tick(m, NOMASK, 7000u));
    assert_int_equal(m->link_expiries, 1);
    /* Disarmed: not again until a new frame. */
    for (uint32_t t = 7010u; t <= 20000u; t += 10u) {
        assert_false(tick(m, NOMASK, t));
    }
    motion_link_frame(m, 20005u);
    assert_false(tick(m, NOMASK, 21004u));
    assert_true(tick(m, NOMASK, 21005u));
    assert_false(tick(m, NOMASK, 21015u));
    assert_int_equal(m->link_expiries, 2);
}

static void test_MS_4_liveness_expiry_ramps_and_discards_command(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_link_frame(m, 0u);
    /* Motion commands every 100 ms keep the watchdog fed (pure-logic
     * decoupling: no motion_link_frame after t = 0). */
    for (uint32_t t = 0u; t <= 990u; t += 10u) {
        if (t % 100u == 0u) {
            motion_cmd_velocity(m, VX_0_2, 0, 0, t);
        }
        if (t > 0u) {
            assert_false(tick(m, NOMASK, t));
        }
    }
    assert_wheels(V_0_2, V_0_2);
    assert_true(tick(m, NOMASK, 1000u));
    assert_wheels(V_0_2 - DEC_STEP, V_0_2 - DEC_STEP);
    (void)tick(m, NOMASK, 1010u);
    assert_wheels(V_0_2 - 2 * DEC_STEP, V_0_2 - 2 * DEC_STEP);
    /* A link frame alone does not restore the discarded command. */
    motion_link_frame(m, 1015u);
    (void)tick(m, NOMASK, 1020u);
    assert_wheels(V_0_2 - 3 * DEC_STEP, V_0_2 - 3 * DEC_STEP);
    /* The next motion command releases it: accelerate again. */
    motion_cmd_velocity(m, VX_0_2, 0, 0, 1025u);
    (void)tick(m, NOMASK, 1030u);
    assert_wheels(V_0_2 - 3 * DEC_STEP + ACC_STEP, V_0_2 - 3 * DEC_STEP + ACC_STEP);
}

static void test_MS_4_liveness_across_clock_wrap(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_link_frame(m, WRAP_MS);
    /* 0xFFFFFFF0 + 999 = 0x000003D7, + 1000 = 0x000003D8. */
    assert_false(tick(m, NOMASK, 0xFFFFFFFFu));
    assert_false(tick(m, NOMASK, 0x00000005u));
    assert_false(tick(m, NOMASK, 0x000003D7u));
    assert_true(tick(m, NOMASK, 0x000003D8u));
}

/* ---- MS-5 CORE_DISCONNECT ------------------------------------------------ */

static void test_MS_5_stop_event_discards_command_and_ramps(void **state)
{
    (void)state;
    motion_t *m = fresh();
    run_to_0_2(m, 0u);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 250u); /* fresh command */
    motion_stop_event(m, false, 255u);
    assert_false(motion_fw_update_active(m));
    (void)tick(m, NOMASK, 260u);
    assert_wheels(V_0_2 - DEC_STEP, V_0_2 - DEC_STEP);
    motion_link_frame(m, 265u); /* not a motion command */
    (void)tick(m, NOMASK, 270u);
    assert_wheels(V_0_2 - 2 * DEC_STEP, V_0_2 - 2 * DEC_STEP);
    assert_int_equal(m->wd_expiries, 0); /* not a watchdog expiry */
    motion_cmd_velocity(m, VX_0_2, 0, 0, 275u);
    (void)tick(m, NOMASK, 280u);
    assert_wheels(V_0_2 - 2 * DEC_STEP + ACC_STEP, V_0_2 - 2 * DEC_STEP + ACC_STEP);
}

/* ---- MS-6 FIRMWARE_UPDATE ------------------------------------------------ */

static void test_MS_6_fw_update_mode_enter_and_end(void **state)
{
    (void)state;
    motion_t *m = fresh();
    run_to_0_2(m, 0u);
    motion_stop_event(m, true, 205u);
    assert_true(motion_fw_update_active(m));
    (void)tick(m, NOMASK, 210u);
    assert_wheels(V_0_2 - DEC_STEP, V_0_2 - DEC_STEP);
    motion_fw_update_end(m); /* FIRMWARE_UPDATE_OK / SYSTEM_UP_OK */
    assert_false(motion_fw_update_active(m));
    (void)tick(m, NOMASK, 220u);
    assert_false(motion_fw_update_active(m));
}

static void test_MS_6_fw_update_mode_ends_after_15_min(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_stop_event(m, true, 1000u);
    (void)tick(m, NOMASK, 1000u + 899999u);
    assert_true(motion_fw_update_active(m));
    (void)tick(m, NOMASK, 1000u + 900000u);
    assert_false(motion_fw_update_active(m));
    /* Across the wrap: 0xFFFFFFF0 + 900000 = 899984. */
    motion_t *w = fresh();
    motion_stop_event(w, true, WRAP_MS);
    (void)tick(w, NOMASK, 10u);
    assert_true(motion_fw_update_active(w));
    (void)tick(w, NOMASK, 899983u);
    assert_true(motion_fw_update_active(w));
    (void)tick(w, NOMASK, 899984u);
    assert_false(motion_fw_update_active(w));
}

static void test_MS_6_watchdog_and_link_stop_still_apply(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_link_frame(m, 0u);
    motion_stop_event(m, true, 0u);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 10u);
    for (uint32_t t = 10u; t <= 500u; t += 10u) {
        assert_false(tick(m, NOMASK, t));
    }
    assert_wheels(V_0_2, V_0_2); /* reached at t = 200 */
    (void)tick(m, NOMASK, 510u); /* 500 ms after the command */
    assert_wheels(V_0_2 - DEC_STEP, V_0_2 - DEC_STEP);
    for (uint32_t t = 520u; t <= 990u; t += 10u) {
        assert_false(tick(m, NOMASK, t));
    }
    /* Liveness still expires and stops (the caller suppresses the health
     * entry while motion_fw_update_active). */
    assert_true(tick(m, NOMASK, 1000u));
    assert_true(motion_fw_update_active(m));
}

/* ---- KI-4 body limits ---------------------------------------------------- */

static void test_KI_4_clamp_to_500_mm_s_and_2_rad_s(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_cmd_velocity(m, 0x10000, 0, 0x30000, 0u); /* 1.0 m/s, 3 rad/s */
    assert_int_equal(m->v_target_mm_s_q16, 32768000);
    assert_int_equal(m->w_target_rad_s_q16, 131072);
    motion_cmd_velocity(m, -0x10000, 0, -0x30000, 0u);
    assert_int_equal(m->v_target_mm_s_q16, -32768000);
    assert_int_equal(m->w_target_rad_s_q16, -131072);
    /* Applied speed never exceeds 500 mm/s: 50 accel ticks reach it. */
    motion_t *m2 = fresh();
    for (uint32_t t = 0u; t <= 800u; t += 10u) {
        if (t % 100u == 0u) {
            motion_cmd_velocity(m2, 0x10000, 0, 0, t);
        }
        if (t > 0u) {
            (void)tick(m2, NOMASK, t);
            assert_true(g_w[0] <= 32768000 && g_w[1] <= 32768000);
        }
    }
    assert_wheels(32768000, 32768000);
    /* Saturating input: INT32_MAX m/s Q16 still clamps to 500 mm/s. */
    motion_cmd_velocity(m2, INT32_MAX, 0, INT32_MIN, 900u);
    assert_int_equal(m2->v_target_mm_s_q16, 32768000);
    assert_int_equal(m2->w_target_rad_s_q16, -131072);
}

/* ---- KI-3 vy ------------------------------------------------------------- */

static void test_KI_3_vy_ignored_and_counted(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_cmd_velocity(m, VX_0_2, 0x8000, 0, 0u);
    assert_int_equal(m->vy_ignored, 1);
    assert_int_equal(m->v_target_mm_s_q16, V_0_2);
    assert_int_equal(m->w_target_rad_s_q16, 0);
    (void)tick(m, NOMASK, 10u);
    assert_wheels(ACC_STEP, ACC_STEP); /* no lateral or turning effect */
    motion_cmd_velocity(m, 0, -1, 0, 20u);
    assert_int_equal(m->vy_ignored, 2);
    assert_int_equal(m->v_target_mm_s_q16, 0);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 30u);
    assert_int_equal(m->vy_ignored, 2);
}

/* ---- SI-5 / SI-6 / SI-8 inhibit clamp ------------------------------------ */

static void test_SI_5_forward_inhibit_quick_stop_reverse_allowed(void **state)
{
    (void)state;
    motion_t *m = fresh();
    run_to_0_2(m, 0u);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 205u);
    /* QUICK (§2.1): 3000 mm/s^2 x 10 ms = 30 mm/s = 1966080 per tick,
     * bypassing the 1500 mm/s^2 ramp; 13107000 / 1966080 -> 7 ticks. */
    int32_t w = V_0_2;
    uint32_t t = 210u;
    for (int k = 1; k <= 6; k++, t += 10u) {
        (void)tick(m, MOTION_INHIBIT_FORWARD, t);
        w -= 1966080;
        assert_wheels(w, w);
    }
    (void)tick(m, MOTION_INHIBIT_FORWARD, t);
    assert_wheels(0, 0);
    assert_int_equal(m->v_mm_s_q16, 0); /* ramp state follows the clamp */
    t += 10u;
    (void)tick(m, MOTION_INHIBIT_FORWARD, t);
    assert_wheels(0, 0);
    /* SI-8: lifted -> ramps from zero, never steps to the command. */
    motion_cmd_velocity(m, VX_0_2, 0, 0, t);
    t += 10u;
    (void)tick(m, NOMASK, t);
    assert_wheels(ACC_STEP, ACC_STEP);

    /* Reverse under a forward inhibit: allowed, normal ramp. */
    motion_t *r = fresh();
    motion_cmd_velocity(r, -VX_0_2, 0, 0, 0u);
    for (int32_t k = 1; k <= 19; k++) {
        (void)tick(r, MOTION_INHIBIT_FORWARD, 10u * (uint32_t)k);
        assert_wheels(-ACC_STEP * k, -ACC_STEP * k);
    }
    (void)tick(r, MOTION_INHIBIT_FORWARD, 200u);
    assert_wheels(-V_0_2, -V_0_2);
}

static void test_MS_1_row4_drive_fault_disables_it_quick_stops_other(void **state)
{
    (void)state;
    motion_t *m = fresh();
    run_to_0_2(m, 0u);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 205u);
    (void)tick(m, MOTION_FAULT_LEFT, 210u);
    assert_wheels(0, V_0_2 - 1966080); /* faulted drive 0, the other QUICK */
    assert_false(m->have_cmd);         /* the command is discarded */
    (void)tick(m, MOTION_FAULT_LEFT, 220u);
    assert_wheels(0, V_0_2 - 2 * 1966080);
    for (uint32_t t = 230u; t <= 300u; t += 10u) {
        (void)tick(m, MOTION_FAULT_LEFT, t);
    }
    assert_wheels(0, 0);
    /* Fault cleared: still stopped until a new motion command. */
    (void)tick(m, NOMASK, 310u);
    assert_wheels(0, 0);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 315u);
    (void)tick(m, NOMASK, 320u);
    assert_wheels(ACC_STEP, ACC_STEP);
}

static void test_MS_1_row5_quick_stops_both_wheels(void **state)
{
    (void)state;
    motion_t *m = fresh();
    run_to_0_2(m, 0u);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 205u);
    (void)tick(m, MOTION_QUICK, 210u);
    assert_wheels(V_0_2 - 1966080, V_0_2 - 1966080);
    assert_true(m->have_cmd); /* wheel drop blocks, it does not discard */
}

static void test_SI_5_pivot_keeps_backward_wheel(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_cmd_velocity(m, 0, 0, 0x8000, 0u); /* spin CCW 0.5 rad/s */
    (void)tick(m, MOTION_INHIBIT_FORWARD, 10u);
    /* w 2621 -> wR 309278: left -309278 allowed, right +309278 blocked. */
    assert_wheels(-309278, 0);
    motion_t *b = fresh();
    motion_cmd_velocity(b, 0, 0, 0x8000, 0u);
    (void)tick(b, MOTION_INHIBIT_BACKWARD, 10u);
    assert_wheels(0, 309278);
}

static void test_SI_5_backward_and_both_inhibits(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_cmd_velocity(m, -VX_0_2, 0, 0, 0u);
    (void)tick(m, MOTION_INHIBIT_BACKWARD, 10u);
    assert_wheels(0, 0);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 15u);
    (void)tick(m, MOTION_INHIBIT_BACKWARD, 20u);
    assert_wheels(ACC_STEP, ACC_STEP);
    (void)tick(m, MOTION_INHIBIT_FORWARD | MOTION_INHIBIT_BACKWARD, 30u);
    assert_wheels(0, 0);
}

static void test_SI_6_inhibited_command_feeds_watchdog(void **state)
{
    (void)state;
    motion_t *m = fresh();
    motion_cmd_velocity(m, VX_0_2, 0, 0, 0u);
    for (uint32_t t = 10u; t <= 590u; t += 10u) {
        if (t == 400u) {
            motion_cmd_velocity(m, VX_0_2, 0, 0, t); /* while inhibited */
        }
        (void)tick(m, MOTION_INHIBIT_FORWARD, t);
        assert_wheels(0, 0);
    }
    /* 200 ms after the last (inhibited) command: target still in force. */
    (void)tick(m, NOMASK, 600u);
    assert_wheels(ACC_STEP, ACC_STEP);
}

static void test_MS_1_disable_gives_zero_at_once(void **state)
{
    (void)state;
    motion_t *m = fresh();
    run_to_0_2(m, 0u);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 205u);
    (void)tick(m, MOTION_DISABLE, 210u);
    assert_wheels(0, 0);
    assert_int_equal(m->v_mm_s_q16, 0);
    /* Disable also wins over a command sent during it. */
    motion_cmd_velocity(m, VX_0_2, 0, 0, 215u);
    (void)tick(m, MOTION_DISABLE, 220u);
    assert_wheels(0, 0);
    /* Released: the stored command was discarded; a new one is needed. */
    (void)tick(m, NOMASK, 230u);
    assert_wheels(0, 0);
    motion_cmd_velocity(m, VX_0_2, 0, 0, 235u);
    (void)tick(m, NOMASK, 240u);
    assert_wheels(ACC_STEP, ACC_STEP);
}

/* The steady-state shortcut (same v, w as the last tick: same wheels) must
 * give way to every change: a new target, a restriction, its release. */
static void test_steady_wheels_follow_changes(void **state)
{
    (void)state;
    motion_t *m = fresh();
    run_to_0_2(m, 1000u);
    (void)tick(m, NOMASK, 1210u);
    assert_wheels(V_0_2, V_0_2);
    /* turn: w ramps by 2621 (4000 mrad/s^2 * 10 ms) per tick, wheels by
     * w * R = 2621 * 118 = 309278 mm/s Q16 each side */
    motion_cmd_velocity(m, VX_0_2, 0, 65536, 1215u);
    (void)tick(m, NOMASK, 1220u);
    assert_wheels(V_0_2 - 309278, V_0_2 + 309278);
    /* forward inhibited: QUICK step 3000 mm/s^2 * 10 ms = 30 mm/s per tick */
    (void)tick(m, MOTION_INHIBIT_FORWARD, 1230u);
    int32_t q = 30 * 65536;
    assert_wheels(V_0_2 - 309278 - q, V_0_2 + 309278 - q);
    (void)tick(m, MOTION_INHIBIT_FORWARD, 1240u);
    assert_wheels(V_0_2 - 309278 - 2 * q, V_0_2 + 309278 - 2 * q);
    /* released: the ramp goes on from the applied (v, w) */
    (void)tick(m, NOMASK, 1250u);
    int32_t w[2];
    kin_inverse(m->v_mm_s_q16, m->w_rad_s_q16, R118_Q16, w);
    assert_wheels(w[0], w[1]);
    assert_true(g_w[0] > V_0_2 - 309278 - 2 * q);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_MS_3_zero_until_first_command),
        cmocka_unit_test(test_KI_7_ramp_10_mm_s_per_tick),
        cmocka_unit_test(test_KI_7_sign_reversal_decelerates_through_zero),
        cmocka_unit_test(test_KI_7_angular_ramp_and_wheels),
        cmocka_unit_test(test_MS_2_watchdog_drops_target_at_500ms_not_499),
        cmocka_unit_test(test_MS_2_watchdog_fed_only_by_motion),
        cmocka_unit_test(test_MS_2_zero_target_expiry_not_counted),
        cmocka_unit_test(test_MS_2_watchdog_across_clock_wrap),
        cmocka_unit_test(test_MS_4_liveness_expires_once_after_1000ms),
        cmocka_unit_test(test_MS_4_liveness_expiry_ramps_and_discards_command),
        cmocka_unit_test(test_MS_4_liveness_across_clock_wrap),
        cmocka_unit_test(test_MS_5_stop_event_discards_command_and_ramps),
        cmocka_unit_test(test_MS_6_fw_update_mode_enter_and_end),
        cmocka_unit_test(test_MS_6_fw_update_mode_ends_after_15_min),
        cmocka_unit_test(test_MS_6_watchdog_and_link_stop_still_apply),
        cmocka_unit_test(test_KI_4_clamp_to_500_mm_s_and_2_rad_s),
        cmocka_unit_test(test_KI_3_vy_ignored_and_counted),
        cmocka_unit_test(test_SI_5_forward_inhibit_quick_stop_reverse_allowed),
        cmocka_unit_test(test_MS_1_row4_drive_fault_disables_it_quick_stops_other),
        cmocka_unit_test(test_MS_1_row5_quick_stops_both_wheels),
        cmocka_unit_test(test_SI_5_pivot_keeps_backward_wheel),
        cmocka_unit_test(test_SI_5_backward_and_both_inhibits),
        cmocka_unit_test(test_SI_6_inhibited_command_feeds_watchdog),
        cmocka_unit_test(test_MS_1_disable_gives_zero_at_once),
        cmocka_unit_test(test_steady_wheels_follow_changes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
