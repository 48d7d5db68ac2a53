/* SPDX-License-Identifier: MIT */
#include "slambase/core.h"

#include <stddef.h>
#include <string.h>

static void odom_cfg_from(const settings_t *s, odom_cfg_t *oc)
{
    memset(oc, 0, sizeof(*oc));
    oc->um_per_count_q16[0] = s->um_per_count_q16[0];
    oc->um_per_count_q16[1] = s->um_per_count_q16[1];
    oc->half_track_mm_q16 = (int32_t)((uint32_t)s->track_mm << 15); /* track/2 in Q16 */
    oc->wheel_max_mm_s = s->wheel_max_mm_s;
    oc->tick_ms = SB_CONTROL_PERIOD_MS;
    oc->counter_bits = 32u;
}

void core_init(core_t *c, const settings_t *cfg, const uint32_t serial[3], const uint32_t enc[2],
               bool watchdog_reset, bool safe_limits, uint32_t now_ms)
{
    memset(c, 0, sizeof(*c));
    c->cfg = cfg;
    memcpy(c->serial, serial, sizeof(c->serial));
    frame_rx_init(&c->rx, c->rx_buf, sizeof(c->rx_buf), cfg->byte_timeout_ms);
    health_init_zeroed(&c->health, cfg->latch_expiry_s, cfg->health_fatal_level == 3u);
    bq_init(&c->bq, cfg->basecmd_expiry_ms);
    kin_limits_t lim = {cfg->v_max_mm_s,       cfg->w_max_mrad_s,  cfg->wheel_max_mm_s,
                        cfg->accel_mm_s2,      cfg->decel_mm_s2,   cfg->quick_decel_mm_s2,
                        cfg->ang_accel_mrad_s2};
    if (safe_limits) {
        lim.v_max_mm_s = SB_MIN(lim.v_max_mm_s, CORE_SAFE_V_MM_S);
        lim.w_max_mrad_s = SB_MIN(lim.w_max_mrad_s, CORE_SAFE_W_MRAD_S);
    }
    motion_init(&c->motion, &lim, (int32_t)((uint32_t)cfg->track_mm << 15), cfg->cmd_timeout_ms,
                cfg->liveness_timeout_ms, SB_CONTROL_PERIOD_MS);
    odom_cfg_t oc;
    odom_cfg_from(cfg, &oc);
    odom_init(&c->odom, &oc, enc[0], enc[1], now_ms);
    power_init_zeroed(&c->power, cfg->battery_table_mv, cfg->battery_r_int_mohm, cfg->extended_power_bits,
               50u);
    /* *c is zeroed above: sensors_init() and buttons_init() (a memset each)
     * have nothing left to do, and safety_init() is its configure step. */
    safety_configure(&c->safety, cfg);
    c->last_tick_ms = now_ms;
    if (watchdog_reset) {
        health_set(&c->health, HEALTH_WATCHDOG_RESET, 0, true, HC_LEVEL_NONE, now_ms);
        health_set(&c->health, HEALTH_WATCHDOG_RESET, 0, false, HC_LEVEL_NONE, now_ms);
    }
}

size_t core_service(core_t *c, uint32_t now_ms, uint8_t *out, size_t cap)
{
    frame_rx_poll(&c->rx, now_ms);
    if (out == NULL) {
        cap = 0;
    }
    const frame_t *f = frame_rx_peek(&c->rx);
    if (f != NULL) {
        /* Room for the largest answer first, so nothing is ever lost. */
        if (cap < FRAME_MAX_SIZE) {
            return 0;
        }
        size_t n = dispatch_frame(c, f, now_ms, out);
        uint32_t lat = now_ms - f->rx_ms; /* LK-1 */
        if (lat > c->link.max_latency_ms) {
            c->link.max_latency_ms = lat;
        }
        frame_rx_pop(&c->rx);
        return n;
    }
    if (cap < CORE_ERR_FRAME_ROOM) {
        return 0;
    }
    uint16_t code = frame_rx_take_error(&c->rx, now_ms);
    if (code == 0u) {
        return 0;
    }
    c->link.error_frames_sent++;
    c->link.answers_sent++;
    return frame_encode_error(out, cap, code);
}

/* HE-1: a sensor board silent for 500 ms counts as lost (SI-12). */
#define CORE_BOARD_SILENT_MS 500u

void core_sample_inputs(core_t *c, uint32_t inputs, uint32_t invalid, bool board_ok,
                        uint32_t now_ms)
{
    if (!board_ok && !c->board_down) {
        c->board_down_since_ms = now_ms;
    }
    c->board_down = !board_ok;
    safety_in_t si = {inputs, invalid,
                      !(c->board_down &&
                        sb_elapsed(now_ms, c->board_down_since_ms, CORE_BOARD_SILENT_MS)),
                      now_ms};
    /* c->cfg is fixed from core_init() on (CF-4: settings change at a
     * restart), so the configuration safety_init() cached stays valid. */
    safety_sample(&c->safety, &si);
    /* BQ-1: buttons post base commands. */
    uint8_t codes[SETTINGS_BUTTONS_MAX];
    size_t n = buttons_update(&c->buttons, c->cfg, inputs, now_ms, codes);
    for (size_t i = 0; i < n; i++) {
        if (bq_post(&c->bq, codes[i], NULL, 0, now_ms) == SB_OK) {
            c->button_posts++;
        }
    }
}

void core_tick(core_t *c, const core_inputs_t *in, uint32_t now_ms, core_outputs_t *out)
{
    sensors_update(&c->sensors, in->range_mm_q16, in->probes, now_ms);
    power_update(&c->power, &in->power, now_ms);

    /* SI-10: "the motion watchdog has expired": no accepted motion command
     * for cmd_timeout, whether or not a stop discarded the last one. */
    if (!c->motion.ever_cmd ||
        sb_elapsed(now_ms, c->motion.last_cmd_ms, c->motion.cmd_timeout_ms)) {
        safety_on_watchdog_expired(&c->safety, now_ms);
    }
    uint8_t restrict_mask = safety_restrict(&c->safety, now_ms);
    /* MS-1 row 4: a drive offline or faulted. */
    if (!in->drive_online[0] || in->drive_fault[0]) {
        restrict_mask |= MOTION_FAULT_LEFT;
    }
    if (!in->drive_online[1] || in->drive_fault[1]) {
        restrict_mask |= MOTION_FAULT_RIGHT;
    }
    bool link_lost = motion_tick(&c->motion, restrict_mask, now_ms, out->wheel_mm_s_q16);
    if (link_lost) {
        c->link_lost_cause = true;
        if (!motion_fw_update_active(&c->motion)) {
            health_set(&c->health, HEALTH_CORE_LINK_LOST, 0, true, HC_LEVEL_NONE, now_ms);
        }
    }

    const odom_tick_in_t oin = {
        .count = {in->enc[0], in->enc[1]},
        .now_ms = now_ms,
        .cmd_mm_s = {out->wheel_mm_s_q16[0] / 65536, out->wheel_mm_s_q16[1] / 65536},
        .drive_current = {in->drive_current[0], in->drive_current[1]},
        .drive_encoder_fault = {in->drive_encoder_fault[0], in->drive_encoder_fault[1]},
        .drive_stall = {in->drive_stall[0], in->drive_stall[1]},
        .wheel_drop = safety_wheel_drop(&c->safety),
    };
    odom_tick(&c->odom, &oin);
    c->last_tick_ms = now_ms;
    c->ticked = true;

    bq_expire(&c->bq, now_ms);
    if (c->lidar_fault && sb_elapsed(now_ms, c->lidar_fault_ms, 10000u)) {
        c->lidar_fault = false;
    }
    out->drive_enable = c->motion.drive_enable;
    out->ncmd_low = bq_ncmd_low(&c->bq, now_ms);
    out->sweep = c->sweep_on;
    out->vacuum = c->vacuum_on;
    out->led_fault = c->lidar_fault;
    out->led_wait = !c->core_ready;
}

static uint32_t link_error_total(const core_t *c)
{
    const frame_rx_stats_t *st = &c->rx.stats;
    return st->bytes_discarded + st->size_overflows + st->checksum_fails + st->truncations +
           c->link.rx_overruns;
}

/* LK-2 / HE-1: > 20 framing errors per second for 5 s raises LINK_ERRORS;
 * it clears after 10 s without. */
static bool eval_link_errors(core_t *c, uint32_t now_ms)
{
    uint32_t total = link_error_total(c);
    unsigned idx = c->link_err_idx;
    uint32_t old = c->link_err_hist[idx];
    c->link_err_hist[idx] = total;
    c->link_err_idx = (uint8_t)(idx + 1u < CORE_LINK_ERR_WINDOW ? idx + 1u : 0u);
    bool high = (uint32_t)(total - old) > 20u;
    if (high != c->link_err_high) {
        c->link_err_since_ms = now_ms; /* the high or the low run starts */
    }
    c->link_err_high = high;
    if (sb_elapsed(now_ms, c->link_err_since_ms, high ? 5000u : 10000u)) {
        c->link_err_active = high;
    }
    return c->link_err_active;
}

/* Two levels with hysteresis: ERROR from v >= err_at, WARN from v >=
 * warn_at, each held down to band below its threshold once reached. */
#if defined(__GNUC__) || defined(__clang__)
#define CORE_NOINLINE __attribute__((noinline)) /* shared, not worth a copy per caller */
#else
#define CORE_NOINLINE
#endif

static CORE_NOINLINE hc_level_t eval_two_level(int32_t v, int32_t err_at, int32_t warn_at, int32_t band,
                                 hc_level_t prev)
{
    if (v >= err_at - (prev == HC_LEVEL_ERROR ? band : 0)) {
        return HC_LEVEL_ERROR;
    }
    if (v >= warn_at - (prev != HC_LEVEL_NONE ? band : 0)) {
        return HC_LEVEL_WARN;
    }
    return HC_LEVEL_NONE;
}

/* HE-1: >= 70 degC WARN, >= 80 degC ERROR, each clearing 5 degC lower
 * (> 65.0 / > 75.0 degC hold); <= -10 degC WARN, clearing at -5 degC.
 * KI-4 halves the limits at ERROR. */
static void eval_temperature(core_t *c, int16_t t_dc)
{
    hc_level_t h = HC_LEVEL_NONE;
    bool low = false;
    if (t_dc != CORE_TEMP_NONE) {
        h = eval_two_level(t_dc, 800, 700, 49, c->temp_high);
        low = eval_two_level(-(int32_t)t_dc, INT32_MAX, 100, 49,
                             c->temp_low ? HC_LEVEL_WARN : HC_LEVEL_NONE) != HC_LEVEL_NONE;
    }
    c->temp_high = h;
    c->temp_low = low;
    motion_set_derate(&c->motion, h == HC_LEVEL_ERROR);
}

/* PW-7 with its hysteresis: WARN <= warn_pct, cleared >= warn + 3;
 * ERROR <= error_pct, cleared >= error + 3. */
static hc_level_t eval_battery(core_t *c)
{
    hc_level_t lvl = eval_two_level(-(int32_t)power_pct(&c->power), -(int32_t)c->cfg->battery_error_pct,
                                    -(int32_t)c->cfg->battery_warn_pct, 2, c->batt_level);
    c->batt_level = lvl;
    return lvl;
}

/* The fixed reports of one evaluation, in the order they are made (it is
 * the order of first raise when several appear together, HE-3): catalogue
 * entry << 1 | instance. The bumpers and cliffs come after EVAL_SENSORS_AT. */
#define EVAL_ID(cat, inst) (uint8_t)(((unsigned)(cat) << 1) | (inst))
static const uint8_t k_eval_ids[] = {
    EVAL_ID(HEALTH_DRIVE_OFFLINE, 0u),  EVAL_ID(HEALTH_MOTOR_ALARM, 0u),
    EVAL_ID(HEALTH_DRIVE_OFFLINE, 1u),  EVAL_ID(HEALTH_MOTOR_ALARM, 1u),
    EVAL_ID(HEALTH_TEMPERATURE_HIGH, 0u), EVAL_ID(HEALTH_TEMPERATURE_LOW, 0u),
    EVAL_ID(HEALTH_BATTERY_MONITOR, 0u), EVAL_ID(HEALTH_OVER_CURRENT, 0u),
    EVAL_ID(HEALTH_EMERGENCY_STOP, 0u), EVAL_ID(HEALTH_BRAKE_RELEASED, 0u),
    EVAL_ID(HEALTH_SENSOR_BOARD, 0u),
    /* EVAL_SENSORS_AT */
    EVAL_ID(HEALTH_LINK_ERRORS, 0u),    EVAL_ID(HEALTH_ENCODER_FAULT, 0u),
    EVAL_ID(HEALTH_ENCODER_FAULT, 1u),  EVAL_ID(HEALTH_BATTERY_LOW, 0u),
};
#undef EVAL_ID
#define EVAL_SENSORS_AT 11u
#define EVAL_N SB_ARRAY_LEN(k_eval_ids)
/* A report's state: 0 inactive, else active at level (state & 7), where
 * EVAL_ON is active at the catalogue default. */
#define EVAL_ON 8u
SB_STATIC_ASSERT(EVAL_ON == 1u << 3, "eval_on shifts");
SB_STATIC_ASSERT(HEALTH_CATALOGUE_COUNT <= 128, "an entry and an instance bit fit a byte");

static uint8_t eval_on(bool active)
{
    return (uint8_t)((unsigned)active << 3); /* EVAL_ON or 0 */
}

/* SI-12, SI-13: each configured bumper (stuck) and cliff (fault), in the
 * order of the configuration (safety slot i is cfg->safety[i]). No
 * quiet-module shortcut: this runs at 100 ms, outside the control tick,
 * and an inactive report of an untracked condition returns at once in
 * health_set(). A bumper's level is its catalogue's (WARN). */
SB_STATIC_ASSERT(SAFETY_IDS_MAX == 32u, "an invalid slot's id is outside every instance range");
static void eval_sensors(core_t *c, uint32_t now_ms)
{
    unsigned n = safety_slot_count(&c->safety);
    for (unsigned i = 0; i < n; i++) {
        safety_health_t r = safety_slot_health(&c->safety, i, now_ms);
        /* id 32 (no sensor) is beyond both entries' instances: ignored */
        health_set(&c->health, r.cliff ? HEALTH_CLIFF_FAULT : HEALTH_BUMPER_STUCK, r.id,
                   r.level != (uint8_t)HC_LEVEL_NONE, (hc_level_t)r.level, now_ms);
    }
}

void core_health_eval(core_t *c, const core_inputs_t *in, uint32_t now_ms)
{
    health_tick(&c->health, now_ms);
    /* The states first (none of them depends on the health registry), then
     * the reports in their fixed order. */
    uint8_t st[EVAL_N];
    for (size_t w = 0; w < 2u; w++) {
        bool online = in->drive_online[w];
        st[2u * w] = eval_on(!online);
        st[2u * w + 1u] = eval_on(online && (in->drive_fault[w] || in->drive_stall[w]));
        st[12u + w] = eval_on(odom_encoder_fault(&c->odom, (unsigned)w));
    }
    eval_temperature(c, in->temperature_dc);
    st[4] = (uint8_t)c->temp_high; /* active exactly when not NONE */
    st[5] = eval_on(c->temp_low);
    /* Power (HE-1): monitor silent or out of range for 2 s; over-current. */
    st[6] = eval_on(power_monitor_fault(&c->power, now_ms));
    st[7] = eval_on(power_overcurrent(&c->power, c->cfg->battery_overcurrent_ma, now_ms));
    /* Safety sensors (SI-10..SI-13) */
    st[8] = eval_on(safety_estop(&c->safety));
    st[9] = eval_on(safety_brake(&c->safety));
    st[10] = eval_on(safety_sensor_board_down(&c->safety));
    st[11] = eval_on(eval_link_errors(c, now_ms));
    st[14] = (uint8_t)eval_battery(c);
    for (unsigned k = 0; k < EVAL_N; k++) {
        if (k == EVAL_SENSORS_AT) {
            eval_sensors(c, now_ms);
        }
        health_cond_id_t cat = (health_cond_id_t)(k_eval_ids[k] >> 1);
        health_set(&c->health, cat, (uint8_t)(k_eval_ids[k] & 1u), st[k] != 0u,
                   (hc_level_t)(st[k] & 7u), now_ms);
    }
    if (health_take_prompt(&c->health)) {
        /* HE-13: make the Core fetch health now. */
        if (bq_post(&c->bq, MSG_BASECMD_GET_HEALTH, NULL, 0, now_ms) != SB_OK) {
            c->health_prompts_dropped++; /* queue full (BQ-6) */
        }
    }
}
