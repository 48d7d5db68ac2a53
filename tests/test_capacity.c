/* SPDX-License-Identifier: MIT */
/* The configuration at a board capacity below CF-5's 32 safety sensors
 * (built with SB_SAFETY_SENSORS_MAX=8, the STM32F4 board's value): up to
 * 8 sensors are accepted, a 9th is refused by the service path and by the
 * loader (CF-2), and nothing beyond the capacity is ever addressed.
 * Records are built here by hand from docs/configuration.md (header
 * "SBCF", u16 schema, u16 length, u32 sequence; entries u16 id, u8
 * element, u16 length, value; CRC-32 over header and body). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "config_util.h"
#include "slambase/config.h"
#include "slambase/health.h"

#if SB_SAFETY_SENSORS_MAX != 8u
#error "test_capacity is built with SB_SAFETY_SENSORS_MAX=8"
#endif

/* Record ids of docs/configuration.md. */
#define ID_SENSOR_NUM 40u
#define ID_SENSOR_ID 41u
#define ID_SENSOR_KIND 42u
#define ID_SENSOR_INPUT 43u

static config_image_t g_img;
static uint8_t g_rec[256];
static size_t g_n;

static void put(uint8_t b)
{
    g_rec[g_n++] = b;
}

static void put_le(uint32_t v, unsigned n)
{
    for (unsigned i = 0; i < n; i++) {
        put((uint8_t)(v >> (8u * i)));
    }
}

static void rec_begin(uint32_t seq)
{
    g_n = 0;
    put_le(0x46434253u, 4u); /* "SBCF" */
    put_le(2u, 2u);          /* schema 2 */
    put_le(0u, 2u);          /* length, patched by rec_end */
    put_le(seq, 4u);
}

static void rec_u8(unsigned id, unsigned elem, uint8_t v)
{
    put_le(id, 2u);
    put((uint8_t)elem);
    put_le(1u, 2u);
    put(v);
}

static size_t rec_end(void)
{
    size_t body = g_n - 12u;
    g_rec[6] = (uint8_t)body;
    g_rec[7] = (uint8_t)(body >> 8);
    put_le(config_crc32(g_rec, g_n), 4u);
    return g_n;
}

static void test_CF_1_crc_used_by_the_records_here(void **state)
{
    (void)state;
    assert_int_equal(config_crc32((const uint8_t *)"123456789", 9u), 0xCBF43926u);
}

static void test_capacity_service_accepts_8_refuses_9(void **state)
{
    (void)state;
    const char *why = NULL;
    config_image_defaults(&g_img);
    assert_int_equal(g_img.s.safety_num, 6); /* CF-5 defaults: 2 bumpers, 4 cliffs */
    assert_int_equal(config_set_text(&g_img, "safety.sensor_num", "9", &why), SB_ERR_RANGE);
    assert_string_equal(why, "out of range");
    assert_int_equal(config_set_text(&g_img, "safety.sensor.8.id", "8", &why), SB_ERR_NOTFOUND);
    /* element 7 exists */
    assert_int_equal(config_set_text(&g_img, "safety.sensor.6.id", "6", &why), SB_OK);
    assert_int_equal(config_set_text(&g_img, "safety.sensor.6.input", "6", &why), SB_OK);
    assert_int_equal(config_set_text(&g_img, "safety.sensor.7.id", "7", &why), SB_OK);
    assert_int_equal(config_set_text(&g_img, "safety.sensor.7.input", "7", &why), SB_OK);
    assert_int_equal(config_set_text(&g_img, "safety.sensor_num", "8", &why), SB_OK);
    assert_int_equal(config_validate(&g_img.s, &why), SB_OK);
    assert_int_equal(g_img.s.safety_num, 8);
    assert_int_equal(g_img.s.safety[7].id, 7);
    assert_int_equal(g_img.s.safety[7].input, 7);
}

static void test_capacity_record_with_8_sensors_loads(void **state)
{
    (void)state;
    rec_begin(5u);
    for (unsigned e = 6u; e < 8u; e++) {
        rec_u8(ID_SENSOR_ID, e, (uint8_t)e);
        rec_u8(ID_SENSOR_KIND, e, 0u); /* bumper */
        rec_u8(ID_SENSOR_INPUT, e, (uint8_t)e);
    }
    rec_u8(ID_SENSOR_NUM, 0u, 8u);
    size_t n = rec_end();
    config_load_result_t res;
    cfg_load(g_rec, n, NULL, 0, &g_img, &res);
    assert_true(res.valid);
    assert_int_equal(res.seq, 5u);
    assert_int_equal(g_img.s.safety_num, 8);
    assert_int_equal(g_img.s.safety[6].id, 6);
    assert_int_equal(g_img.s.safety[7].input, 7);
}

static void test_capacity_record_with_9_sensors_refused(void **state)
{
    (void)state;
    /* a count of 9: out of range at this capacity */
    rec_begin(6u);
    rec_u8(ID_SENSOR_NUM, 0u, 9u);
    size_t n = rec_end();
    config_load_result_t res;
    cfg_load(g_rec, n, NULL, 0, &g_img, &res);
    assert_false(res.valid);
    assert_int_equal(g_img.s.safety_num, 6); /* the default */

    /* an element beyond the capacity: a malformed entry, the slot invalid */
    rec_begin(7u);
    rec_u8(ID_SENSOR_ID, 8u, 8u);
    n = rec_end();
    cfg_load(g_rec, n, NULL, 0, &g_img, &res);
    assert_false(res.valid);
    assert_false(res.salvaged);
    assert_int_equal(g_img.s.safety_num, 6);
}

/* At capacity 8 the health table has 32 entries: every condition the
 * firmware can raise at once (18 + 8 = 26, sb_config.h) fits, listed, with
 * nothing counted as overflow. */
static void test_capacity_health_table_holds_every_reachable_condition(void **state)
{
    (void)state;
    assert_int_equal(SB_HEALTH_CONDS_MAX, 32);
    static health_t h;
    health_init(&h, 600u, false);
    static const health_cond_id_t singles[] = {
        HEALTH_EMERGENCY_STOP, HEALTH_TEMPERATURE_HIGH, HEALTH_TEMPERATURE_LOW,
        HEALTH_BRAKE_RELEASED, HEALTH_CORE_LINK_LOST,   HEALTH_CONFIG_DEFAULTS,
        HEALTH_WATCHDOG_RESET, HEALTH_LINK_ERRORS,      HEALTH_BATTERY_MONITOR,
        HEALTH_BATTERY_LOW,    HEALTH_OVER_CURRENT,     HEALTH_SENSOR_BOARD};
    uint32_t t = 1000u;
    for (size_t i = 0; i < sizeof(singles) / sizeof(singles[0]); i++) {
        health_set(&h, singles[i], 0, true, HC_LEVEL_NONE, t++);
    }
    for (uint8_t w = 0; w < 2u; w++) {
        health_set(&h, HEALTH_DRIVE_OFFLINE, w, true, HC_LEVEL_NONE, t++);
        health_set(&h, HEALTH_MOTOR_ALARM, w, true, HC_LEVEL_NONE, t++);
        health_set(&h, HEALTH_ENCODER_FAULT, w, true, HC_LEVEL_NONE, t++);
    }
    /* 8 sensors with unique ids, among them the highest id 31 */
    static const uint8_t ids[8] = {0, 1, 2, 3, 4, 5, 17, 31};
    for (unsigned i = 0; i < 8u; i++) {
        health_set(&h, i < 4u ? HEALTH_BUMPER_STUCK : HEALTH_CLIFF_FAULT, ids[i], true,
                   HC_LEVEL_NONE, t++);
    }
    assert_int_equal(health_listed_count(&h), 26);
    assert_int_equal(h.overflows, 0);
    assert_true(health_is_listed(&h, HEALTH_CLIFF_FAULT, 31));
    assert_true(health_is_listed(&h, HEALTH_EMERGENCY_STOP, 0));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_CF_1_crc_used_by_the_records_here),
        cmocka_unit_test(test_capacity_service_accepts_8_refuses_9),
        cmocka_unit_test(test_capacity_record_with_8_sensors_loads),
        cmocka_unit_test(test_capacity_record_with_9_sensors_refused),
        cmocka_unit_test(test_capacity_health_table_holds_every_reachable_condition),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
