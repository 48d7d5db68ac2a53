/* SPDX-License-Identifier: MIT */
#include "plant.h"

#include <math.h>
#include <string.h>

void plant_init(plant_t *p)
{
    memset(p, 0, sizeof(*p));
    p->counts_per_m = 6390.0;
    p->tau_s = 0.05;
    p->track_m = 0.236;
    p->battery_v = 15.6; /* 75 % on the default table */
    p->enabled = true;
}

void plant_step(plant_t *p, uint32_t now_ms)
{
    if (!p->have_last) {
        p->last_ms = now_ms;
        p->have_last = true;
        return;
    }
    double dt = (double)(uint32_t)(now_ms - p->last_ms) / 1000.0;
    p->last_ms = now_ms;
    if (dt <= 0.0) {
        return;
    }
    if (dt > 0.2) {
        dt = 0.2;
    }
    double a = 1.0 - exp(-dt / p->tau_s);
    double ds[2];
    for (int i = 0; i < 2; i++) {
        double target = p->enabled ? p->set_mm_s[i] : 0.0;
        double v0 = p->speed_mm_s[i];
        p->speed_mm_s[i] += (target - v0) * a;
        ds[i] = 0.5 * (v0 + p->speed_mm_s[i]) * dt / 1000.0;
        p->pos_m[i] += ds[i];
    }
    double d = 0.5 * (ds[0] + ds[1]);
    double dth = (ds[1] - ds[0]) / p->track_m;
    p->x_m += d * cos(p->th_rad + 0.5 * dth);
    p->y_m += d * sin(p->th_rad + 0.5 * dth);
    p->th_rad += dth;
}

static void pv_set_speed(void *ctx, hal_wheel_t w, int32_t mm_s_q16)
{
    plant_t *p = ctx;
    p->set_mm_s[w == HAL_WHEEL_RIGHT ? 1 : 0] = (double)mm_s_q16 / 65536.0;
}

static void pv_enable(void *ctx, bool on)
{
    ((plant_t *)ctx)->enabled = on;
}

static uint32_t pv_encoder(void *ctx, hal_wheel_t w)
{
    const plant_t *p = ctx;
    double c = floor(p->pos_m[w == HAL_WHEEL_RIGHT ? 1 : 0] * p->counts_per_m);
    return (uint32_t)(int64_t)c;
}

static uint32_t pv_inputs(void *ctx)
{
    return ((const plant_t *)ctx)->inputs;
}

static void pv_power(void *ctx, hal_power_t *out)
{
    const plant_t *p = ctx;
    out->valid = true;
    out->voltage_mv = (uint16_t)lround(p->battery_v * 1000.0);
    out->current_ma = 0;
    out->soc_pct = 0xFFu;
}

static void pv_output(void *ctx, hal_output_t out, bool on)
{
    plant_t *p = ctx;
    if ((unsigned)out < (unsigned)HAL_OUT_COUNT) {
        p->outputs[out] = on;
    }
}

hal_linux_provider_t plant_provider(plant_t *p)
{
    hal_linux_provider_t pr;
    memset(&pr, 0, sizeof(pr));
    pr.ctx = p;
    pr.set_speed = pv_set_speed;
    pr.enable = pv_enable;
    pr.encoder = pv_encoder;
    pr.inputs = pv_inputs;
    pr.power = pv_power;
    pr.output = pv_output;
    return pr;
}
