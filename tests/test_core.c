/* SPDX-License-Identifier: MIT */
/* Core-level requirements through the whole firmware (app + stub HAL):
 * timing (TM-*), the hardware watchdog rule (MS-7), drive faults (MS-1 row
 * 4, HE-1 MOTION rows), temperature (HE-1, KI-4), link framing health
 * (LK-2). Expectations come from behaviour.md's numbers. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "fw_util.h"
#include "proto/frame.h"
#include "slambase/service.h"

static const uint8_t SETV_E7[] = {0x50, 0x0E, 0x00, 0xF8, 0x41, 0x33, 0x33, 0x00, 0x00, 0x00,
                                  0x00, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x67};

static int boot(void **state)
{
    (void)state;
    fw_boot(NULL);
    return 0;
}

static bool listed(health_cond_id_t id, uint8_t inst)
{
    return health_is_listed(&g_fw.core.health, id, inst);
}

static void test_TM_1_control_tick_every_10ms(void **state)
{
    (void)state;
    uint8_t out[64];
    (void)fw_xfer(SETV_E7, sizeof(SETV_E7), out, sizeof(out));
    /* While accelerating, the set-point changes once per 10 ms tick. */
    int32_t prev = hal_stub_drive_speed(HAL_WHEEL_RIGHT);
    int changes = 0;
    for (int ms = 0; ms < 100; ms++) {
        fw_run(1u);
        int32_t now = hal_stub_drive_speed(HAL_WHEEL_RIGHT);
        if (now != prev) {
            changes++;
        }
        prev = now;
    }
    assert_int_equal(changes, 10);
    assert_int_equal(g_fw.tick_overruns, 0);
}

static void test_TM_3_health_evaluated_every_100ms(void **state)
{
    (void)state;
    hal_drive_status_t st = {false, false, false, false, false};
    hal_stub_drive_status_set(HAL_WHEEL_RIGHT, &st);
    fw_run(100u); /* HE-3: listed within 200 ms of the cause */
    assert_true(listed(HEALTH_DRIVE_OFFLINE, 1));
}

static void test_MS_7_watchdog_kicked_only_while_tasks_run(void **state)
{
    (void)state;
    assert_int_equal(hal_stub_watchdog_timeout(), 100u); /* started before the loop */
    uint32_t k0 = hal_stub_watchdog_kicks();
    fw_run(50u);
    assert_true(hal_stub_watchdog_kicks() > k0);
    /* The control task last checked in 31 ms ago and is not due in this
     * pass: the refresh must be withheld (MS-7: both tasks within 30 ms). */
    g_fw.tick_checkin_ms = hal_time_ms() - 31u;
    g_fw.next_tick_ms = hal_time_ms() + 5u; /* tick not due in this pass */
    uint32_t k1 = hal_stub_watchdog_kicks();
    app_step(&g_fw);
    assert_int_equal(hal_stub_watchdog_kicks(), k1);
}

static void test_MS_7_watchdog_reset_raises_latched_warn(void **state)
{
    (void)state;
    static settings_t d;
    settings_defaults(&d);
    hal_stub_reset();
    hal_stub_watchdog_reset_flag(true);
    app_init(&g_fw, &d, 100u);
    assert_true(listed(HEALTH_WATCHDOG_RESET, 0));
    fw_run(1000u);
    assert_true(listed(HEALTH_WATCHDOG_RESET, 0)); /* latched */
}

static void test_MS_1_row4_drive_offline_stops_and_raises_fatal(void **state)
{
    (void)state;
    uint8_t out[64];
    (void)fw_xfer(SETV_E7, sizeof(SETV_E7), out, sizeof(out));
    fw_run(200u);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_RIGHT) > 0);
    hal_drive_status_t st = {false, false, false, false, false};
    hal_stub_drive_status_set(HAL_WHEEL_LEFT, &st);
    fw_run(10u);
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_LEFT), 0);
    fw_run(200u);
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_RIGHT), 0); /* QUICK */
    assert_true(listed(HEALTH_DRIVE_OFFLINE, 0));
    uint8_t flag = health_flag(&g_fw.core.health);
    assert_int_equal(flag & 0x04u, 0x04u); /* FATAL */
    /* Back online: the entry leaves, the robot stays stopped until a new
     * motion command. */
    st.online = true;
    hal_stub_drive_status_set(HAL_WHEEL_LEFT, &st);
    fw_run(200u);
    assert_false(listed(HEALTH_DRIVE_OFFLINE, 0));
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_RIGHT), 0);
}

static void test_HE_1_motor_alarm_error(void **state)
{
    (void)state;
    hal_drive_status_t st = {true, true, false, false, false};
    hal_stub_drive_status_set(HAL_WHEEL_RIGHT, &st);
    fw_run(120u);
    assert_true(listed(HEALTH_MOTOR_ALARM, 1));
    assert_false(listed(HEALTH_DRIVE_OFFLINE, 1));
}

static void test_HE_1_temperature_thresholds_and_KI_4_halving(void **state)
{
    (void)state;
    hal_stub_temperature_set(695);
    fw_run(120u);
    assert_false(listed(HEALTH_TEMPERATURE_HIGH, 0));
    hal_stub_temperature_set(700); /* 70.0 degC: WARN */
    fw_run(120u);
    assert_true(listed(HEALTH_TEMPERATURE_HIGH, 0));
    assert_int_equal(health_flag(&g_fw.core.health), 0x01);
    hal_stub_temperature_set(800); /* ERROR */
    fw_run(120u);
    assert_int_equal(health_flag(&g_fw.core.health) & 0x02u, 0x02u);
    /* KI-4: v_max 500 halved to 250 mm/s: vx 1.0 m/s -> 250 mm/s target. */
    static const uint8_t setv_1ms[] = {0x50, 0x0E, 0x00, 0xF8, 0x41, 0x00, 0x00, 0x01, 0x00, 0x00,
                                       0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xE6};
    uint8_t out[64];
    (void)fw_xfer(setv_1ms, sizeof(setv_1ms), out, sizeof(out));
    assert_int_equal(g_fw.core.motion.v_target_mm_s_q16, 250 * 65536);
    hal_stub_temperature_set(760); /* still ERROR: clears only 5 degC lower (<= 75.0) */
    fw_run(120u);
    assert_int_equal(health_flag(&g_fw.core.health) & 0x02u, 0x02u);
    hal_stub_temperature_set(750); /* WARN */
    fw_run(120u);
    assert_int_equal(health_flag(&g_fw.core.health), 0x01);
    hal_stub_temperature_set(650); /* cleared at 65.0 */
    fw_run(120u);
    assert_false(listed(HEALTH_TEMPERATURE_HIGH, 0));
    hal_stub_temperature_set(-100); /* -10.0 degC: LOW */
    fw_run(120u);
    assert_true(listed(HEALTH_TEMPERATURE_LOW, 0));
    hal_stub_temperature_set(-60);
    fw_run(120u);
    assert_true(listed(HEALTH_TEMPERATURE_LOW, 0));
    hal_stub_temperature_set(-50);
    fw_run(120u);
    assert_false(listed(HEALTH_TEMPERATURE_LOW, 0));
}

static void test_LK_2_framing_errors_raise_after_5s_clear_after_10s(void **state)
{
    (void)state;
    /* 30 garbage bytes per second (> 20) for 6 s. */
    for (int s = 0; s < 60; s++) {
        for (int k = 0; k < 3; k++) {
            uint8_t b = 0x77;
            fw_send(&b, 1u);
        }
        fw_run(100u);
        if (s == 45) {
            assert_false(listed(HEALTH_LINK_ERRORS, 0)); /* 4.5 s: not yet */
        }
    }
    assert_true(listed(HEALTH_LINK_ERRORS, 0));
    fw_run(9000u);
    assert_true(listed(HEALTH_LINK_ERRORS, 0));
    fw_run(1500u);
    assert_false(listed(HEALTH_LINK_ERRORS, 0));
}


static const uint8_t SETV_STOP[] = {0x50, 0x0E, 0x00, 0xF8, 0x41, 0x00, 0x00, 0x00, 0x00, 0x00,
                                    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xE7};

static void keep_driving(uint32_t ms)
{
    uint8_t out[64];
    for (uint32_t t = 0; t < ms; t += 100u) {
        (void)fw_xfer(SETV_E7, sizeof(SETV_E7), out, sizeof(out)); /* 30 ms */
        fw_run(70u);
    }
}

static void test_SI_10_estop_disables_until_release_and_zero_command(void **state)
{
    (void)state;
    keep_driving(300u);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_RIGHT) > 0);
    hal_stub_inputs_set(1u << 8); /* default e-stop line */
    fw_run(10u);
    assert_false(hal_stub_drive_enabled()); /* DISABLE */
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_RIGHT), 0);
    fw_run(100u);
    assert_true(health_is_listed(&g_fw.core.health, HEALTH_EMERGENCY_STOP, 0));
    keep_driving(300u); /* the Core keeps commanding motion */
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_RIGHT), 0);
    hal_stub_inputs_set(0);
    keep_driving(700u); /* released > 500 ms, but only non-zero commands */
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_RIGHT), 0);
    assert_false(health_is_listed(&g_fw.core.health, HEALTH_EMERGENCY_STOP, 0));
    uint8_t out[64];
    (void)fw_xfer(SETV_STOP, sizeof(SETV_STOP), out, sizeof(out)); /* the zero command */
    keep_driving(300u);
    assert_true(hal_stub_drive_enabled());
    assert_true(hal_stub_drive_speed(HAL_WHEEL_RIGHT) > 0); /* ramps from zero */
}

static void test_SI_5_front_cliff_stops_and_inhibits_forward(void **state)
{
    (void)state;
    keep_driving(400u);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_LEFT) > 0);
    hal_stub_inputs_set(1u << 2); /* cliff id 2, x = 150 mm (front) */
    keep_driving(300u);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_LEFT) <= 0);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_RIGHT) <= 0);
    uint8_t out[64];
    size_t n = fw_xfer((const uint8_t[]){0x50, 0x02, 0x00, 0xF8, 0x33, 0x99}, 6u, out, sizeof(out));
    assert_int_equal(n, 9u);
    assert_int_equal(out[4], 0xFBu); /* bit 2 = 0: triggered, active-low */
}

static void test_OD_10_wheel_drop_reports_traction_lost(void **state)
{
    (void)state;
    hal_stub_inputs_set(1u << 10); /* left wheel drop */
    fw_run(50u);
    uint8_t out[64];
    size_t n = fw_xfer((const uint8_t[]){0x50, 0x02, 0x00, 0xF8, 0x31, 0x9B}, 6u, out, sizeof(out));
    assert_int_equal(n, 14u);
    assert_int_equal(out[12], 0x04u); /* TRACTION_LOST */
}

static void set_battery_mv(uint16_t mv)
{
    hal_power_t p = {true, mv, 0, 0xFFu, false, false, false, false, false, false};
    hal_stub_power_set(&p);
}

static uint8_t battery_level_byte(void)
{
    msg_health_ans_t h;
    health_get_health(&g_fw.core.health, hal_time_ms(), &h);
    for (uint8_t i = 0; i < h.error_count; i++) {
        msg_error_ans_t e;
        if (health_get_error(&g_fw.core.health, i, hal_time_ms(), &e) == SB_OK &&
            (e.error_code & 0x00FFFFFFu) == 0x00020100u) {
            return (uint8_t)(e.error_code >> 24);
        }
    }
    return 0;
}

/* PW-5/PW-7: a drain crosses 30 % and 10 % without flapping, despite
 * +-40 mV of noise on every sample. */
static void test_PW_7_battery_drain_crosses_thresholds_without_flapping(void **state)
{
    (void)state;
    static settings_t d;
    settings_defaults(&d);
    hal_stub_reset();
    set_battery_mv(16000); /* 83 % on 12.0..16.8 V, measured at boot (PW-2) */
    app_init(&g_fw, &d, 100u);
    assert_int_equal(power_pct(&g_fw.core.power), 83);
    unsigned changes = 0;
    uint8_t last = 0;
    uint32_t t_warn = 0;
    uint32_t t_error = 0;
    /* 13.3 V = 27 %: WARN; then 12.35 V = 7 %: ERROR */
    for (uint32_t s = 0; s < 400u; s++) {
        uint16_t base = s < 200u ? 13300u : 12350u;
        for (uint32_t k = 0; k < 100u; k++) {
            set_battery_mv((uint16_t)(base + ((k & 1u) != 0u ? 40u : 0u) - 20u));
            fw_run(10u);
        }
        uint8_t lvl = battery_level_byte();
        if (lvl != last) {
            changes++;
            if (lvl == 1u && t_warn == 0u) {
                t_warn = s;
            }
            if (lvl == 2u && t_error == 0u) {
                t_error = s;
            }
        }
        last = lvl;
    }
    assert_int_equal(changes, 2);       /* none -> WARN -> ERROR, no flapping */
    assert_true(t_warn > 0u && t_warn < 200u);
    assert_true(t_error >= 200u);
    assert_int_equal(last, 2u);
    uint8_t pct = power_pct(&g_fw.core.power);
    assert_true(pct >= 6u && pct <= 8u);
}

static const uint8_t POLL[] = {0x50, 0x02, 0x00, 0xF8, 0x50, 0xFA};
static const uint8_t POLL_ACK[] = {0x50, 0x02, 0x00, 0xF8, 0x5F, 0xF5};

static void test_BQ_1_buttons_post_base_commands(void **state)
{
    (void)state;
    uint8_t out[64];
    hal_stub_inputs_set(1u << 12); /* home button */
    fw_run(60u);
    hal_stub_inputs_set(0);
    fw_run(60u);
    static const uint8_t E27[] = {0x50, 0x03, 0x00, 0x02, 0xA4, 0x00, 0xF5}; /* GO_HOME */
    size_t n = fw_xfer(POLL, sizeof(POLL), out, sizeof(out));
    assert_int_equal(n, sizeof(E27));
    assert_memory_equal(out, E27, n);
    (void)fw_xfer(POLL_ACK, sizeof(POLL_ACK), out, sizeof(out));
    /* service button, short press: GET_INFO (0x51) on release */
    hal_stub_inputs_set(1u << 13);
    fw_run(300u);
    hal_stub_inputs_set(0);
    fw_run(60u);
    n = fw_xfer(POLL, sizeof(POLL), out, sizeof(out));
    assert_int_equal(n, 7u);
    assert_int_equal(out[4], 0x51);
    (void)fw_xfer(POLL_ACK, sizeof(POLL_ACK), out, sizeof(out));
    /* held 5 s: RESET_WIFI (0x52), nothing more on release */
    hal_stub_inputs_set(1u << 13);
    fw_run(5100u);
    hal_stub_inputs_set(0);
    fw_run(60u);
    n = fw_xfer(POLL, sizeof(POLL), out, sizeof(out));
    assert_int_equal(out[4], 0x52);
    (void)fw_xfer(POLL_ACK, sizeof(POLL_ACK), out, sizeof(out));
    n = fw_xfer(POLL, sizeof(POLL), out, sizeof(out));
    assert_int_equal(n, 5u); /* empty: E11 */
}

static void test_BQ_1_host_tool_posts_through_service_link(void **state)
{
    (void)state;
    uint8_t req[16];
    uint8_t code = 0xA0; /* MOVE_FORWARD */
    size_t len = frame_encode(req, sizeof(req), true, SVC_CMD_POST_BASECMD, &code, 1u);
    hal_stub_svc_inject(req, len);
    fw_run(5u);
    uint8_t a[64];
    assert_int_equal(hal_stub_svc_drain(a, sizeof(a)), 5u);
    uint8_t out[64];
    size_t n = fw_xfer(POLL, sizeof(POLL), out, sizeof(out));
    assert_int_equal(n, 7u);
    assert_int_equal(out[4], 0xA0);
    code = 0xFF; /* reserved: refused */
    len = frame_encode(req, sizeof(req), true, SVC_CMD_POST_BASECMD, &code, 1u);
    hal_stub_svc_inject(req, len);
    fw_run(5u);
    assert_true(hal_stub_svc_drain(a, sizeof(a)) > 7u);
    assert_int_equal(a[3], 0x03);
}

static void test_MS_8_set_point_sent_every_tick_zeros_included(void **state)
{
    (void)state;
    uint32_t c0 = hal_stub_drive_set_calls();
    fw_run(100u); /* idle: 10 ticks */
    assert_int_equal(hal_stub_drive_set_calls() - c0, 20u); /* 2 wheels x 10 ticks */
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_LEFT), 0);
}

static void test_PW_10_docked_and_charging_do_not_inhibit(void **state)
{
    (void)state;
    hal_power_t p = {true, 16000u, -2000, 0xFFu, true, true, true, true, false, false};
    hal_stub_power_set(&p);
    fw_run(2500u);
    assert_int_equal(power_status_bits(&g_fw.core.power) & 0x07u, 0x07u);
    keep_driving(300u);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_RIGHT) > 0);
}

static void test_EV_3_events_do_not_feed_watchdog(void **state)
{
    (void)state;
    uint8_t out[64];
    (void)fw_xfer(SETV_E7, sizeof(SETV_E7), out, sizeof(out));
    uint32_t last = g_fw.core.motion.last_cmd_ms;
    static const uint8_t ev[] = {0x50, 0x03, 0x00, 0xF8, 0x60, 0x80, 0x4B}; /* START_SWEEP */
    for (int i = 0; i < 20; i++) {
        (void)fw_xfer(ev, sizeof(ev), out, sizeof(out));
    }
    assert_int_equal(g_fw.core.motion.last_cmd_ms, last);
    assert_false(g_fw.core.motion.have_cmd); /* expired after 500 ms */
}

static void test_TM_4_burst_of_1020_bytes_answered_without_loss(void **state)
{
    (void)state;
    static uint8_t burst[1020];
    for (size_t i = 0; i < 170u; i++) {
        memcpy(&burst[i * 6u], (const uint8_t[]){0x50, 0x02, 0x00, 0xF8, 0x30, 0x9A}, 6u);
    }
    assert_int_equal(hal_stub_rx_inject(burst, sizeof(burst)), sizeof(burst)); /* ring >= 1024 */
    fw_run(50u);
    static uint8_t out[2048];
    assert_int_equal(fw_recv(out, sizeof(out)), 170u * 7u);
}

static void test_SI_1_short_pulse_seen_at_200hz(void **state)
{
    (void)state;
    /* A bumper contact of 14 ms: longer than the 10 ms assert time, shorter
     * than two 10 ms control ticks; sampled every 5 ms it is still counted. */
    uint32_t before = safety_assertions(&g_fw.core.safety, 0, NULL);
    /* Start 1 ms after a sample: 10 ms sampling would then see the pulse at
     * +9 ms only (the +19 ms sample is after it), 5 ms sampling at +4, +9
     * and +14 ms. */
    while ((uint32_t)(g_fw.next_input_ms - hal_time_ms()) != APP_INPUT_PERIOD_MS) {
        fw_run(1u);
    }
    fw_run(1u);
    hal_stub_inputs_set(1u << 0);
    fw_run(14u);
    hal_stub_inputs_set(0);
    fw_run(100u);
    assert_int_equal(safety_assertions(&g_fw.core.safety, 0, NULL), before + 1u);
}

static void test_SI_8_release_ramps_from_zero(void **state)
{
    (void)state;
    hal_stub_inputs_set(1u << 0); /* front bumper */
    keep_driving(200u);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_RIGHT) <= 0);
    hal_stub_inputs_set(0);
    uint8_t out[64];
    (void)fw_xfer(SETV_E7, sizeof(SETV_E7), out, sizeof(out));
    fw_run(300u); /* 50 ms debounce + 300 ms hold */
    int32_t first = 0;
    for (int k = 0; k < 40 && first <= 0; k++) {
        fw_run(1u);
        first = hal_stub_drive_speed(HAL_WHEEL_LEFT);
    }
    /* the first non-zero set-point is one acceleration step (10 mm/s at
     * 1000 mm/s^2 in 10 ms) plus the turn share, never the command */
    assert_true(first > 0);
    assert_true(first <= 655360 + 2621 * 118);
}

static void test_HE_10_occurrence_counters(void **state)
{
    (void)state;
    health_set(&g_fw.core.health, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, 6000u);
    health_set(&g_fw.core.health, HEALTH_EMERGENCY_STOP, 0, false, HC_LEVEL_NONE, 6100u);
    health_set(&g_fw.core.health, HEALTH_EMERGENCY_STOP, 0, true, HC_LEVEL_NONE, 7000u);
    bool found = false;
    for (uint8_t i = 0; i < g_fw.core.health.n_conds; i++) {
        const health_cond_t *hc = &g_fw.core.health.conds[i];
        if (hc->cat == HEALTH_EMERGENCY_STOP) {
            assert_int_equal(hc->count, 2);
            assert_int_equal(hc->first_ms, 6000u);
            assert_int_equal(hc->last_ms, 7000u);
            found = true;
        }
    }
    assert_true(found);
}

static void test_HE_11_every_message_printable_nul_padded(void **state)
{
    (void)state;
    for (unsigned cat = 0; cat < (unsigned)HEALTH_CATALOGUE_COUNT; cat++) {
        for (unsigned inst = 0; inst < 32u; inst++) {
            char m[MSG_HEALTH_MSG_LEN];
            memset(m, 0x55, sizeof(m));
            health_message((health_cond_id_t)cat, (uint8_t)inst, m);
            size_t len = strlen(m);
            assert_true(len >= 1u && len <= 31u);
            for (size_t i = 0; i < len; i++) {
                assert_true(m[i] >= 0x20 && m[i] <= 0x7E);
            }
            for (size_t i = len; i < sizeof(m); i++) {
                assert_int_equal(m[i], 0);
            }
        }
    }
}

static void test_EV_1_every_event_value_answered_empty(void **state)
{
    (void)state;
    uint8_t out[64];
    for (unsigned code = 0; code < 256u; code++) {
        uint8_t req[8] = {0x50, 0x03, 0x00, 0xF8, 0x60, (uint8_t)code, 0};
        req[6] = frame_xor(req, 6u);
        fw_send(req, 7u);
        size_t n = fw_recv(out, sizeof(out));
        assert_int_equal(n, 5u); /* E11, in the same pass */
        assert_memory_equal(out, ((const uint8_t[]){0x50, 0x01, 0x00, 0x02, 0x53}), 5u);
    }
}

/* HE-1 / SI-12 / SI-13 through the 100 ms evaluation: a bumper held for
 * 10 s is listed as stuck, a cliff that cannot measure for 1 s as faulted;
 * both leave again, and the quiet robot lists neither. */
static void test_HE_1_stuck_bumper_and_blind_cliff_listed(void **state)
{
    (void)state;
    fw_run(500u);
    assert_false(listed(HEALTH_BUMPER_STUCK, 0));
    assert_false(listed(HEALTH_CLIFF_FAULT, 3));
    hal_stub_inputs_set(1u << 0); /* left bumper, id 0 */
    fw_run(9800u);
    assert_false(listed(HEALTH_BUMPER_STUCK, 0));
    fw_run(400u);
    assert_true(listed(HEALTH_BUMPER_STUCK, 0));
    hal_stub_inputs_set(0);
    fw_run(200u);
    assert_false(listed(HEALTH_BUMPER_STUCK, 0));
    hal_stub_input_invalid_set(1u << 3); /* cliff id 3 blinded */
    fw_run(800u);
    assert_false(listed(HEALTH_CLIFF_FAULT, 3));
    fw_run(400u);
    assert_true(listed(HEALTH_CLIFF_FAULT, 3));
    hal_stub_input_invalid_set(0);
    fw_run(200u);
    assert_false(listed(HEALTH_CLIFF_FAULT, 3));
    assert_false(listed(HEALTH_BUMPER_STUCK, 0));
}

/* The modules cache what they derive from the settings: a change committed
 * over the service link and taken into effect by a restart (CF-4) is what
 * the safety chain then reads; before the restart nothing changes. */
static void test_CF_4_safety_settings_picked_up_at_restart(void **state)
{
    (void)state;
    hal_stub_reset();
    app_init(&g_fw, NULL, 100u);
    uint8_t a[600];
    /* binary SET (docs/service.md): u16 id 50 = safety.estop_input, element 0,
     * flags 0, u32 value 20 */
    static const uint8_t set_estop20[] = {50, 0, 0, 0, 20, 0, 0, 0};
    (void)fw_svc(SVC_CMD_CONFIG_SET, set_estop20, sizeof(set_estop20), a,
                  sizeof(a));
    assert_int_equal(a[3], FRAME_CMD_ANS);
    (void)fw_svc(SVC_CMD_CONFIG_COMMIT, NULL, 0u, a, sizeof(a));
    assert_int_equal(a[3], FRAME_CMD_ANS);
    hal_stub_inputs_set(1u << 20);
    fw_run(200u);
    assert_false(listed(HEALTH_EMERGENCY_STOP, 0)); /* still line 8 */
    hal_stub_inputs_set(0);
    (void)fw_svc(SVC_CMD_RESTART, NULL, 0u, a, sizeof(a));
    assert_int_equal(a[3], FRAME_CMD_ANS);
    fw_run(5u);
    assert_int_equal(g_fw.core.cfg->estop_input, 20);
    hal_stub_inputs_set(1u << 8);
    fw_run(200u);
    assert_false(listed(HEALTH_EMERGENCY_STOP, 0));
    hal_stub_inputs_set(1u << 20);
    fw_run(200u);
    assert_true(listed(HEALTH_EMERGENCY_STOP, 0));
    assert_false(hal_stub_drive_enabled());
}

/* core_init reads the settings where they are (no copy: the firmware's
 * lie in flash), and safe_limits gives the KI-4 / CF-3 speed limits. */
static void test_core_init_settings_in_place_and_safe_limits(void **state)
{
    (void)state;
    static core_t c;
    static settings_t s;
    settings_defaults(&s);
    s.track_mm = 321;
    s.v_max_mm_s = 800;
    s.w_max_mrad_s = 250;
    const uint32_t serial[3] = {1u, 2u, 3u};
    const uint32_t enc[2] = {100u, 200u};
    memset(&c, 0x5A, sizeof(c));
    core_init(&c, &s, serial, enc, true, false, 1000u);
    assert_ptr_equal(c.cfg, &s);
    /* KI-4 body limits in Q16: 800 mm/s, 250 mrad/s = 0.25 rad/s */
    assert_int_equal(c.motion.body_lim[0].v_q16, 800u * 65536u);
    assert_int_equal(c.motion.body_lim[0].w_q16, 16384u);
    assert_int_equal(c.events.seen, 0u); /* everything else from zero */
    assert_int_equal(c.input.button_posts, 0u);
    assert_int_equal(c.serial[2], 3u);
    core_init(&c, &s, serial, enc, false, true, 1000u);
    assert_int_equal(c.motion.body_lim[0].v_q16, 300u * 65536u); /* min(800, 300) */
    assert_int_equal(c.motion.body_lim[0].w_q16, 16384u);         /* min(250, 1000) */
    assert_int_equal(s.v_max_mm_s, 800); /* the settings are not changed */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_TM_1_control_tick_every_10ms, boot),
        cmocka_unit_test_setup(test_TM_3_health_evaluated_every_100ms, boot),
        cmocka_unit_test_setup(test_MS_7_watchdog_kicked_only_while_tasks_run, boot),
        cmocka_unit_test_setup(test_MS_7_watchdog_reset_raises_latched_warn, boot),
        cmocka_unit_test_setup(test_MS_1_row4_drive_offline_stops_and_raises_fatal, boot),
        cmocka_unit_test_setup(test_HE_1_motor_alarm_error, boot),
        cmocka_unit_test_setup(test_HE_1_temperature_thresholds_and_KI_4_halving, boot),
        cmocka_unit_test_setup(test_LK_2_framing_errors_raise_after_5s_clear_after_10s, boot),
        cmocka_unit_test_setup(test_SI_10_estop_disables_until_release_and_zero_command, boot),
        cmocka_unit_test_setup(test_SI_5_front_cliff_stops_and_inhibits_forward, boot),
        cmocka_unit_test_setup(test_OD_10_wheel_drop_reports_traction_lost, boot),
        cmocka_unit_test(test_PW_7_battery_drain_crosses_thresholds_without_flapping),
        cmocka_unit_test_setup(test_BQ_1_buttons_post_base_commands, boot),
        cmocka_unit_test_setup(test_BQ_1_host_tool_posts_through_service_link, boot),
        cmocka_unit_test_setup(test_MS_8_set_point_sent_every_tick_zeros_included, boot),
        cmocka_unit_test_setup(test_PW_10_docked_and_charging_do_not_inhibit, boot),
        cmocka_unit_test_setup(test_EV_3_events_do_not_feed_watchdog, boot),
        cmocka_unit_test_setup(test_TM_4_burst_of_1020_bytes_answered_without_loss, boot),
        cmocka_unit_test_setup(test_SI_1_short_pulse_seen_at_200hz, boot),
        cmocka_unit_test_setup(test_SI_8_release_ramps_from_zero, boot),
        cmocka_unit_test_setup(test_HE_10_occurrence_counters, boot),
        cmocka_unit_test_setup(test_HE_11_every_message_printable_nul_padded, boot),
        cmocka_unit_test_setup(test_EV_1_every_event_value_answered_empty, boot),
        cmocka_unit_test_setup(test_HE_1_stuck_bumper_and_blind_cliff_listed, boot),
        cmocka_unit_test(test_CF_4_safety_settings_picked_up_at_restart),
        cmocka_unit_test(test_core_init_settings_in_place_and_safe_limits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
