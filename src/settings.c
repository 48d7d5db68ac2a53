/* SPDX-License-Identifier: MIT */
#include "slambase/settings.h"

#include <string.h>

#define Q8(mm) ((int32_t)(mm) * 256)
#define Q8_DEG(deg) ((uint32_t)(deg) * 256u)

/* The reference's 4 sonars and 2 bumpers (protocol.md E-CONF). Angles are
 * counter-clockwise from +x in [0, 360): -45 deg is 315. */
static const msg_pose_t k_range_sensors[4] = {
    {Q8(170), Q8(0), Q8(60), Q8_DEG(0)},
    {Q8(120), Q8(-120), Q8(60), Q8_DEG(315)},
    {Q8(120), Q8(120), Q8(60), Q8_DEG(45)},
    {Q8(85), Q8(147), Q8(60), Q8_DEG(75)},
};
static const msg_pose_t k_bumpers[2] = {
    {Q8(120), Q8(120), Q8(50), Q8_DEG(45)},
    {Q8(120), Q8(-120), Q8(50), Q8_DEG(315)},
};
/* Default safety sensors: id 0 left bumper, 1 right bumper, 2..5 cliffs
 * (protocol.md §9.7). Input line i carries sensor id i by default. The x
 * values match the default blob (tools/gen_default_blob.py). */
static const settings_safety_t k_safety[6] = {
    {0, SAFETY_KIND_BUMPER, 0, 120, SAFETY_BLOCKS_AUTO, false},
    {1, SAFETY_KIND_BUMPER, 1, 120, SAFETY_BLOCKS_AUTO, false},
    {2, SAFETY_KIND_CLIFF, 2, 150, SAFETY_BLOCKS_AUTO, false},
    {3, SAFETY_KIND_CLIFF, 3, 150, SAFETY_BLOCKS_AUTO, false},
    {4, SAFETY_KIND_CLIFF, 4, -150, SAFETY_BLOCKS_AUTO, false},
    {5, SAFETY_KIND_CLIFF, 5, -150, SAFETY_BLOCKS_AUTO, false},
};

void settings_defaults(settings_t *s)
{
    memset(s, 0, sizeof(*s));
    memcpy(s->model, "base", 5);
    s->hw_version = 0x0100u;
    s->track_mm = 236u;
    /* 156.4945 um per count in Q16: 156.4945 * 65536 = 10256023.6 -> 10256024 */
    s->um_per_count_q16[0] = 10256024u;
    s->um_per_count_q16[1] = 10256024u;
    s->base_type = 0u;
    s->radius_mm = 180u;
    s->range_sensor_num = (uint8_t)SB_ARRAY_LEN(k_range_sensors);
    memcpy(s->range_sensors, k_range_sensors, sizeof(k_range_sensors));
    s->bumper_num = (uint8_t)SB_ARRAY_LEN(k_bumpers);
    memcpy(s->bumpers, k_bumpers, sizeof(k_bumpers));
    s->safety_num = (uint8_t)SB_ARRAY_LEN(k_safety);
    memcpy(s->safety, k_safety, sizeof(k_safety));
    /* Default lines after the six safety sensors (0..5). */
    s->estop_input = 8u;
    s->brake_input = 9u;
    s->wheel_drop_input[0] = 10u;
    s->wheel_drop_input[1] = 11u;
    /* Home button -> GO_HOME; a 5 s press of the service button -> RESET_WIFI (BQ-1). */
    s->button_num = 2u;
    s->buttons[0] = (settings_button_t){12u, MSG_BASECMD_GO_HOME, 0u, 0u};
    s->buttons[1] = (settings_button_t){13u, MSG_BASECMD_GET_INFO, MSG_BASECMD_RESET_WIFI, 5000u};
    s->v_max_mm_s = 500;
    s->w_max_mrad_s = 2000;
    s->wheel_max_mm_s = 800;
    s->accel_mm_s2 = 1000;
    s->decel_mm_s2 = 1500;
    s->quick_decel_mm_s2 = 3000;
    s->ang_accel_mrad_s2 = 4000;
    s->cmd_timeout_ms = 500u;
    s->liveness_timeout_ms = 1000u;
    s->baud = 115200u;
    s->byte_timeout_ms = 20u;
    s->session_gap_ms = 5000u;
    s->legacy_lengths = false;
    s->health_fatal_level = 4u;
    s->extended_power_bits = false;
    for (unsigned i = 0; i < 11u; i++) {
        s->battery_table_mv[i] = (uint16_t)(12000u + 480u * i); /* 12.0 V .. 16.8 V */
    }
    s->battery_warn_pct = 30u;
    s->battery_error_pct = 10u;
    s->battery_r_int_mohm = 100u;
    s->battery_overcurrent_ma = 10000u;
    s->basecmd_expiry_ms = 10000u;
    s->home_beacons = 3u;
    s->home_probes = 3u;
    s->uwb_enabled = false;
    s->latch_expiry_s = 600u;
    s->blob = settings_default_blob;
    s->blob_len = settings_default_blob_len;
}
