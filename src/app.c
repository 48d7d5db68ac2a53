/* SPDX-License-Identifier: MIT */
/* Composition root: the only file that calls the HAL. */
#include "slambase/app.h"

#include "hal/hal.h"

#include <string.h>

static uint32_t enc_read(const app_t *a, hal_wheel_t w)
{
    uint32_t v = hal_encoder_count(w);
    /* KI-8: geom.invert_* applies at the HAL boundary, to counts and speeds. */
    return a->core.cfg.invert[w] ? (uint32_t)(0u - v) : v;
}

static void read_inputs(app_t *a)
{
    core_inputs_t *in = &a->in;
    in->enc[0] = enc_read(a, HAL_WHEEL_LEFT);
    in->enc[1] = enc_read(a, HAL_WHEEL_RIGHT);
    in->inputs = hal_input_read();
    hal_power_t p;
    hal_power_read(&p);
    in->power.valid = p.valid;
    in->power.voltage_mv = p.voltage_mv;
    in->power.current_ma = p.current_ma;
    in->power.soc_pct = p.soc_pct;
    in->power.dc_present = p.dc_present;
    in->power.dock_power = p.dock_power;
    in->power.dock_contact = p.dock_contact;
    in->power.charger_active = p.charger_active;
    for (unsigned k = 0; k < SB_RANGE_SENSORS_MAX && k < HAL_RANGE_SENSORS; k++) {
        in->range_mm_q16[k] = hal_range_read(k);
    }
    uint8_t any_beacon = 0;
    for (unsigned p_i = 0; p_i < MSG_PROBES_MAX && p_i < HAL_DOCK_PROBES; p_i++) {
        in->probes[p_i] = hal_dock_ir_read(p_i);
        any_beacon |= in->probes[p_i];
    }
    in->power.dock_beacon = any_beacon != 0u;
    in->inputs_invalid = hal_input_invalid();
    in->sensor_board_ok = hal_sensor_board_ok(0);
    in->temperature_dc = hal_temperature_dc();
    for (unsigned w = 0; w < 2u; w++) {
        hal_drive_status_t st;
        hal_drive_status((hal_wheel_t)w, &st);
        in->drive_online[w] = st.online;
        in->drive_fault[w] = st.fault;
        in->drive_current[w] = st.current;
        in->drive_encoder_fault[w] = st.encoder_fault;
        in->drive_stall[w] = st.stall;
    }
}

static void write_outputs(const app_t *a)
{
    const core_outputs_t *o = &a->out;
    for (unsigned w = 0; w < 2u; w++) {
        int32_t v = o->wheel_mm_s_q16[w];
        if (a->core.cfg.invert[w]) {
            v = (v == INT32_MIN) ? INT32_MAX : -v;
        }
        hal_drive_set_speed((hal_wheel_t)w, v); /* every tick, zeros included (MS-8) */
    }
    hal_drive_enable(o->drive_enable);
    hal_output_set(HAL_OUT_NCMD, o->ncmd_low);
    hal_output_set(HAL_OUT_SWEEP, o->sweep);
    hal_output_set(HAL_OUT_VACUUM, o->vacuum);
    hal_output_set(HAL_OUT_LED_FAULT, o->led_fault);
    hal_output_set(HAL_OUT_LED_WAIT, o->led_wait);
}

void app_init(app_t *a, const settings_t *cfg, uint32_t watchdog_ms)
{
    memset(a, 0, sizeof(*a));
    settings_t chosen;
    if (cfg != NULL) {
        chosen = *cfg;
    } else {
        settings_defaults(&chosen);
    }
    hal_watchdog_start(watchdog_ms);
    uint32_t now = hal_time_ms();
    uint32_t serial[3];
    hal_serial_number(serial);
    a->core.cfg = chosen; /* enc_read needs the invert flags */
    uint32_t enc[2] = {enc_read(a, HAL_WHEEL_LEFT), enc_read(a, HAL_WHEEL_RIGHT)};
    core_init(&a->core, &chosen, serial, enc, hal_watchdog_caused_reset(), now);
    /* PW-2: sample the battery before the UART is served. */
    read_inputs(a);
    power_update(&a->core.power, &a->in.power, now);
    a->next_tick_ms = now + SB_CONTROL_PERIOD_MS;
    a->next_health_ms = now + SB_HEALTH_PERIOD_MS;
    a->link_checkin_ms = now;
    a->tick_checkin_ms = now;
    /* MS-3: wheels held at zero from the start. */
    write_outputs(a);
}

static void link_in(app_t *a, uint32_t now)
{
    if (a->pend_off >= a->pend_len) {
        a->pend_off = 0;
        a->pend_len = (uint8_t)hal_uart_read(HAL_UART_CORE, a->rx_pend, sizeof(a->rx_pend));
    }
    if (a->pend_off < a->pend_len) {
        size_t taken = core_rx(&a->core, &a->rx_pend[a->pend_off],
                               (size_t)(a->pend_len - a->pend_off), now);
        a->pend_off = (uint8_t)(a->pend_off + taken);
    }
}

static void link_out(app_t *a)
{
    const uint8_t *p = NULL;
    size_t n = core_tx_peek(&a->core, &p);
    if (n > 0u) {
        size_t w = hal_uart_write(HAL_UART_CORE, p, n);
        core_tx_consume(&a->core, w);
    }
}

void app_step(app_t *a)
{
    uint32_t now = hal_time_ms();
    a->passes++;
    link_in(a, now);
    core_service(&a->core, now);
    link_out(a);
    a->link_checkin_ms = now;

    if ((int32_t)(now - a->next_tick_ms) >= 0) {
        if ((uint32_t)(now - a->next_tick_ms) >= SB_CONTROL_PERIOD_MS) {
            a->tick_overruns++; /* late by a whole period: resynchronise */
            a->next_tick_ms = now;
        }
        a->next_tick_ms += SB_CONTROL_PERIOD_MS;
        read_inputs(a);
        core_tick(&a->core, &a->in, now, &a->out);
        write_outputs(a);
        a->tick_checkin_ms = now;
    }
    if ((int32_t)(now - a->next_health_ms) >= 0) {
        a->next_health_ms = now + SB_HEALTH_PERIOD_MS;
        a->core.link.rx_overruns = hal_uart_rx_overruns(HAL_UART_CORE);
        core_health_eval(&a->core, &a->in, now);
    }
    /* MS-7: refresh only when both tasks checked in within 30 ms. */
    if (!sb_elapsed(now, a->tick_checkin_ms, APP_CHECKIN_MAX_MS + 1u) &&
        !sb_elapsed(now, a->link_checkin_ms, APP_CHECKIN_MAX_MS + 1u)) {
        hal_watchdog_kick();
    }
}
