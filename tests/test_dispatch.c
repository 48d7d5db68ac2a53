/* SPDX-License-Identifier: MIT */
/* Dispatcher behaviour through the whole firmware (app + stub HAL):
 * health answers byte-exact against frames.tsv rows, the level-encoding
 * option, validation order and "no side effect" of short requests (§8),
 * SEND_EVENT reactions, base commands, sensors. Expected bytes are the
 * rows' hex, copied here with their ids. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "fw_util.h"
#include "proto/frame.h"

static const uint8_t GET_HEALTH[] = {0x50, 0x03, 0x00, 0xF8, 0x90, 0x01, 0x3A};        /* E19 */
static const uint8_t GET_ERROR0[] = {0x50, 0x04, 0x00, 0xF8, 0x90, 0x02, 0x00, 0x3E};  /* E21 */
static const uint8_t POLL[] = {0x50, 0x02, 0x00, 0xF8, 0x50, 0xFA};                     /* E26 */
static const uint8_t SETV_E7[] = {0x50, 0x0E, 0x00, 0xF8, 0x41, 0x33, 0x33, 0x00, 0x00, 0x00,
                                  0x00, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x67};
static const uint8_t SETV_SHORT[] = {0x50, 0x0A, 0x00, 0xF8, 0x41, 0x33, 0x33, 0x00,
                                     0x00, 0x00, 0x00, 0x00, 0x00, 0xE3}; /* X_SETV_SHORT */
static const uint8_t SETM_SHORT[] = {0x50, 0x0A, 0x00, 0xF8, 0x40, 0x64, 0x00, 0x00,
                                     0x00, 0x64, 0x00, 0x00, 0x00, 0xE2}; /* X_SETMOTOR_SHORT */
static const uint8_t STATUS[] = {0x50, 0x02, 0x00, 0xF8, 0x30, 0x9A};
static const uint8_t ERR_8001[] = {0x50, 0x03, 0x00, 0x03, 0x01, 0x80, 0xD1};
static const uint8_t E11[] = {0x50, 0x01, 0x00, 0x02, 0x53};

static int boot(void **state)
{
    (void)state;
    fw_boot(NULL);
    return 0;
}

static void raise_now(health_cond_id_t id, uint8_t inst, hc_level_t lvl)
{
    health_set(&g_fw.core.health, id, inst, true, lvl, hal_time_ms());
}

static void expect_xfer(const uint8_t *req, size_t n, const uint8_t *want, size_t wn)
{
    uint8_t out[600];
    size_t got = fw_xfer(req, n, out, sizeof(out));
    assert_int_equal(got, wn);
    assert_memory_equal(out, want, wn);
}

static void test_V_ERR_FATAL4_right_drive_offline(void **state)
{
    (void)state;
    raise_now(HEALTH_DRIVE_OFFLINE, 1, HC_LEVEL_NONE);
    /* health_flag FATAL (bit 2), one entry */
    expect_xfer(GET_HEALTH, sizeof(GET_HEALTH), FW_HEX(0x50, 0x03, 0x00, 0x02, 0x04, 0x01, 0x54));
    static const uint8_t V_ERR_FATAL4[] = {
        0x50, 0x25, 0x00, 0x02, 0x01, 0x00, 0x03, 0x04, 0x52, 0x69, 0x67, 0x68, 0x74, 0x20,
        0x64, 0x72, 0x69, 0x76, 0x65, 0x20, 0x6F, 0x66, 0x66, 0x6C, 0x69, 0x6E, 0x65, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x3C};
    expect_xfer(GET_ERROR0, sizeof(GET_ERROR0), V_ERR_FATAL4, sizeof(V_ERR_FATAL4));
}

static void test_V_ERR_FATAL3_with_fatal_level_3(void **state)
{
    (void)state;
    settings_t s;
    settings_defaults(&s);
    s.health_fatal_level = 3u;
    fw_boot(&s);
    raise_now(HEALTH_DRIVE_OFFLINE, 1, HC_LEVEL_NONE);
    uint8_t out[64];
    (void)fw_xfer(GET_HEALTH, sizeof(GET_HEALTH), out, sizeof(out));
    static const uint8_t V_ERR_FATAL3[] = {
        0x50, 0x25, 0x00, 0x02, 0x01, 0x00, 0x03, 0x03, 0x52, 0x69, 0x67, 0x68, 0x74, 0x20,
        0x64, 0x72, 0x69, 0x76, 0x65, 0x20, 0x6F, 0x66, 0x66, 0x6C, 0x69, 0x6E, 0x65, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x3B};
    expect_xfer(GET_ERROR0, sizeof(GET_ERROR0), V_ERR_FATAL3, sizeof(V_ERR_FATAL3));
}

static void test_V_ERR_ESTOP_and_V_HEALTH_2(void **state)
{
    (void)state;
    raise_now(HEALTH_EMERGENCY_STOP, 0, HC_LEVEL_NONE);
    raise_now(HEALTH_BUMPER_STUCK, 0, HC_LEVEL_NONE); /* a WARN */
    static const uint8_t V_HEALTH_2[] = {0x50, 0x03, 0x00, 0x02, 0x03, 0x02, 0x50};
    expect_xfer(GET_HEALTH, sizeof(GET_HEALTH), V_HEALTH_2, sizeof(V_HEALTH_2));
    static const uint8_t V_ERR_ESTOP[] = {
        0x50, 0x25, 0x00, 0x02, 0x00, 0x01, 0x01, 0x02, 0x45, 0x6D, 0x65, 0x72, 0x67, 0x65,
        0x6E, 0x63, 0x79, 0x20, 0x73, 0x74, 0x6F, 0x70, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x04};
    expect_xfer(GET_ERROR0, sizeof(GET_ERROR0), V_ERR_ESTOP, sizeof(V_ERR_ESTOP));
    /* X_GETERR_ID5: id 5 with 2 entries -> OPERATION_FAIL */
    expect_xfer(FW_HEX(0x50, 0x04, 0x00, 0xF8, 0x90, 0x02, 0x05, 0x3B),
                FW_HEX(0x50, 0x03, 0x00, 0x03, 0x02, 0x80, 0xD2));
}

static void test_HE_13_error_prompts_poll_V_POLL_HEALTH(void **state)
{
    (void)state;
    raise_now(HEALTH_EMERGENCY_STOP, 0, HC_LEVEL_NONE);
    fw_run(120u); /* one health evaluation */
    static const uint8_t V_POLL_HEALTH[] = {0x50, 0x03, 0x00, 0x02, 0x90, 0x00, 0xC1};
    expect_xfer(POLL, sizeof(POLL), V_POLL_HEALTH, sizeof(V_POLL_HEALTH));
    assert_true(hal_stub_output(HAL_OUT_NCMD)); /* BQ-7: nCMD low while queued */
}

static void test_V_CLR_WITHLEVEL_clears_battery_low(void **state)
{
    (void)state;
    hal_power_t p = {true, 13000u, 0, 20u, false, false, false, false}; /* 20 % -> WARN */
    hal_stub_power_set(&p);
    fw_run(120u);
    static const uint8_t E20[] = {0x50, 0x03, 0x00, 0x02, 0x01, 0x01, 0x51}; /* WARN, 1 */
    expect_xfer(GET_HEALTH, sizeof(GET_HEALTH), E20, sizeof(E20));
    /* V_CLR_WITHLEVEL (level byte 1) matches; the cause persists, so the
     * entry comes back at the next evaluation (HE-7). */
    expect_xfer(FW_HEX(0x50, 0x07, 0x00, 0xF8, 0x90, 0x03, 0x00, 0x01, 0x02, 0x01, 0x3E), E11,
                sizeof(E11));
    assert_false(health_is_listed(&g_fw.core.health, HEALTH_BATTERY_LOW, 0));
    fw_run(120u);
    assert_true(health_is_listed(&g_fw.core.health, HEALTH_BATTERY_LOW, 0));
    /* E23 (level byte 0) after the battery recovers: removed for good. */
    p.soc_pct = 80u;
    hal_stub_power_set(&p);
    fw_run(120u);
    expect_xfer(FW_HEX(0x50, 0x07, 0x00, 0xF8, 0x90, 0x03, 0x00, 0x01, 0x02, 0x00, 0x3F), E11,
                sizeof(E11));
    static const uint8_t V_HEALTH_OK[] = {0x50, 0x03, 0x00, 0x02, 0x00, 0x00, 0x51};
    expect_xfer(GET_HEALTH, sizeof(GET_HEALTH), V_HEALTH_OK, sizeof(V_HEALTH_OK));
}

static void test_V_POLL_ANCHOR(void **state)
{
    (void)state;
    static const uint8_t data[] = {0x12, 0x07, 0x00, 0x80, 0xC4, 0x09, 0x00, 0x00, 0xE2,
                                   0xFF, 0xFF, 0x5A, 0x00, 0x0C, 0x00, 0x00, 0x2C, 0x03,
                                   0x00, 0x40, 0x2D, 0x00, 0x00, 0x37, 0x00};
    assert_int_equal(bq_post(&g_fw.core.bq, MSG_BASECMD_GET_AUXILIARY_ANCHOR, data, sizeof(data),
                             hal_time_ms()),
                     SB_OK);
    static const uint8_t V_POLL_ANCHOR[] = {
        0x50, 0x1B, 0x00, 0x02, 0xB0, 0x12, 0x07, 0x00, 0x80, 0xC4, 0x09, 0x00, 0x00, 0xE2, 0xFF,
        0xFF, 0x5A, 0x00, 0x0C, 0x00, 0x00, 0x2C, 0x03, 0x00, 0x40, 0x2D, 0x00, 0x00, 0x37, 0x00,
        0x60};
    expect_xfer(POLL, sizeof(POLL), V_POLL_ANCHOR, sizeof(V_POLL_ANCHOR));
}

static void test_V_STATUS_IDLE_and_V_SENSOR(void **state)
{
    (void)state;
    hal_power_t p = {true, 15000u, 0, 64u, false, false, false, false};
    hal_stub_power_set(&p);
    hal_stub_range_set(0, 500u << 16);
    hal_stub_range_set(2, (uint32_t)(1234.5 * 65536.0));
    hal_stub_range_set(3, (uint32_t)(300.25 * 65536.0));
    fw_run(20u);
    expect_xfer(STATUS, sizeof(STATUS), FW_HEX(0x50, 0x03, 0x00, 0x02, 0x40, 0x00, 0x11));
    static const uint8_t V_SENSOR[] = {
        0x50, 0x41, 0x00, 0x02, 0x00, 0x00, 0xF4, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0xD2,
        0x04, 0x00, 0x40, 0x2C, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xDD};
    expect_xfer(FW_HEX(0x50, 0x02, 0x00, 0xF8, 0x32, 0x98), V_SENSOR, sizeof(V_SENSOR));
    /* §9.6: a reading older than 200 ms reads 0. */
    for (unsigned k = 0; k < 4u; k++) {
        hal_stub_range_set(k, 0);
    }
    fw_run(210u);
    uint8_t out[128];
    size_t n = fw_xfer(FW_HEX(0x50, 0x02, 0x00, 0xF8, 0x32, 0x98), out, sizeof(out));
    assert_int_equal(n, 69u);
    for (size_t i = 4; i < 68u; i++) {
        assert_int_equal(out[i], 0);
    }
}

static void test_8_short_setv_has_no_side_effect(void **state)
{
    (void)state;
    uint8_t out[64];
    (void)fw_xfer(SETV_E7, sizeof(SETV_E7), out, sizeof(out));
    fw_run(200u);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_RIGHT) > 0);
    /* Short requests from t = 230 ms on: BAD_CMD, and the watchdog is not fed. */
    for (int i = 0; i < 5; i++) {
        expect_xfer(SETV_SHORT, sizeof(SETV_SHORT), ERR_8001, sizeof(ERR_8001));
        expect_xfer(SETM_SHORT, sizeof(SETM_SHORT), ERR_8001, sizeof(ERR_8001));
    }
    /* 230 + 300 = 530 ms after the last valid command: expired (MS-2). */
    assert_false(g_fw.core.motion.have_cmd);
    fw_run(400u); /* ramped down */
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_LEFT), 0);
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_RIGHT), 0);
}

static void test_MS_2_status_polling_does_not_feed_watchdog(void **state)
{
    (void)state;
    uint8_t out[64];
    (void)fw_xfer(SETV_E7, sizeof(SETV_E7), out, sizeof(out));
    for (int i = 0; i < 16; i++) { /* 16 x 30 ms of polling, ECHO included */
        (void)fw_xfer(STATUS, sizeof(STATUS), out, sizeof(out));
        (void)fw_xfer(FW_HEX(0x10, 0x03, 0x01, 0xAA, 0x55, 0xED), out, sizeof(out));
    }
    assert_false(g_fw.core.motion.have_cmd);
    assert_true(g_fw.core.motion.link_armed); /* liveness kept alive (MS-4) */
}

static void test_MS_5_core_disconnect_stops(void **state)
{
    (void)state;
    uint8_t out[64];
    (void)fw_xfer(SETV_E7, sizeof(SETV_E7), out, sizeof(out));
    fw_run(100u);
    expect_xfer(FW_HEX(0x50, 0x03, 0x00, 0xF8, 0x60, 0x65, 0xAE), E11, sizeof(E11));
    assert_false(g_fw.core.motion.have_cmd);
    fw_run(300u);
    assert_int_equal(hal_stub_drive_speed(HAL_WHEEL_RIGHT), 0);
}

static void test_MS_4_link_loss_raises_core_link_lost(void **state)
{
    (void)state;
    uint8_t out[64];
    (void)fw_xfer(STATUS, sizeof(STATUS), out, sizeof(out));
    fw_run(1100u);
    assert_true(health_is_listed(&g_fw.core.health, HEALTH_CORE_LINK_LOST, 0));
    /* latched: stays after the link returns */
    (void)fw_xfer(STATUS, sizeof(STATUS), out, sizeof(out));
    fw_run(200u);
    assert_true(health_is_listed(&g_fw.core.health, HEALTH_CORE_LINK_LOST, 0));
}

static void test_EV_2_sweep_vacuum_and_ready_outputs(void **state)
{
    (void)state;
    expect_xfer(FW_HEX(0x50, 0x03, 0x00, 0xF8, 0x60, 0x80, 0x4B), E11, sizeof(E11));
    expect_xfer(FW_HEX(0x50, 0x03, 0x00, 0xF8, 0x60, 0x82, 0x49), E11, sizeof(E11));
    assert_true(hal_stub_output(HAL_OUT_SWEEP));
    assert_true(hal_stub_output(HAL_OUT_VACUUM));
    expect_xfer(FW_HEX(0x50, 0x03, 0x00, 0xF8, 0x60, 0x81, 0x4A), E11, sizeof(E11));
    expect_xfer(FW_HEX(0x50, 0x03, 0x00, 0xF8, 0x60, 0x83, 0x48), E11, sizeof(E11));
    assert_false(hal_stub_output(HAL_OUT_SWEEP));
    assert_false(hal_stub_output(HAL_OUT_VACUUM));
    assert_true(hal_stub_output(HAL_OUT_LED_WAIT)); /* Core not ready yet */
    expect_xfer(FW_HEX(0x50, 0x03, 0x00, 0xF8, 0x60, 0x63, 0xA8), E11, sizeof(E11)); /* E28 */
    assert_false(hal_stub_output(HAL_OUT_LED_WAIT));
}

static void test_SI_5_bumper_blocks_forward_allows_reverse(void **state)
{
    (void)state;
    uint8_t out[64];
    hal_stub_inputs_set(1u << 0); /* left bumper (front) */
    (void)fw_xfer(SETV_E7, sizeof(SETV_E7), out, sizeof(out));
    fw_run(100u);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_LEFT) <= 0);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_RIGHT) <= 0);
    /* V_SETV_REV: -0.1 m/s, -1.0 rad/s: reverse stays allowed. */
    (void)fw_xfer(FW_HEX(0x50, 0x0E, 0x00, 0xF8, 0x41, 0x66, 0xE6, 0xFF, 0xFF, 0x00, 0x00, 0x00,
                         0x00, 0x00, 0x00, 0xFF, 0xFF, 0x67),
                  out, sizeof(out));
    fw_run(100u);
    assert_true(hal_stub_drive_speed(HAL_WHEEL_LEFT) < 0 || hal_stub_drive_speed(HAL_WHEEL_RIGHT) < 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_V_ERR_FATAL4_right_drive_offline, boot),
        cmocka_unit_test_setup(test_V_ERR_FATAL3_with_fatal_level_3, boot),
        cmocka_unit_test_setup(test_V_ERR_ESTOP_and_V_HEALTH_2, boot),
        cmocka_unit_test_setup(test_HE_13_error_prompts_poll_V_POLL_HEALTH, boot),
        cmocka_unit_test_setup(test_V_CLR_WITHLEVEL_clears_battery_low, boot),
        cmocka_unit_test_setup(test_V_POLL_ANCHOR, boot),
        cmocka_unit_test_setup(test_V_STATUS_IDLE_and_V_SENSOR, boot),
        cmocka_unit_test_setup(test_8_short_setv_has_no_side_effect, boot),
        cmocka_unit_test_setup(test_MS_2_status_polling_does_not_feed_watchdog, boot),
        cmocka_unit_test_setup(test_MS_5_core_disconnect_stops, boot),
        cmocka_unit_test_setup(test_MS_4_link_loss_raises_core_link_lost, boot),
        cmocka_unit_test_setup(test_EV_2_sweep_vacuum_and_ready_outputs, boot),
        cmocka_unit_test_setup(test_SI_5_bumper_blocks_forward_allows_reverse, boot),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
