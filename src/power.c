/* SPDX-License-Identifier: MIT */
/* Battery percentage and power_status bits (behaviour.md §7). */
#include "slambase/power.h"

#include "proto/msg.h"

#include <string.h>

#define DC_ON_MS 100u
#define DC_OFF_MS 200u
#define DOCK_ON_MS 200u
#define DOCK_OFF_MS 100u
#define CHG_ON_MS 2000u
#define CHG_OFF_MS 2000u
#define CHG_ON_MA 50
#define CHG_OFF_MA 20

static uint8_t clamp_fallback_pct(uint8_t pct)
{
    /* PW-6: without a measurement neither end point is known. */
    if (pct == POWER_PCT_NONE) {
        return POWER_FALLBACK_PCT;
    }
    if (pct < 1u) {
        return 1u;
    }
    return pct > 99u ? 99u : pct;
}

void power_init(power_t *p, const uint16_t table_mv[POWER_TABLE_POINTS], uint16_t r_int_mohm,
                bool extended_bits, uint8_t initial_pct)
{
    SB_ASSERT(p != NULL && table_mv != NULL);
    memset(p, 0, sizeof(*p));
    power_init_zeroed(p, table_mv, r_int_mohm, extended_bits, initial_pct);
}

void power_init_zeroed(power_t *p, const uint16_t table_mv[POWER_TABLE_POINTS],
                       uint16_t r_int_mohm, bool extended_bits, uint8_t initial_pct)
{
    memcpy(p->table_mv, table_mv, sizeof(p->table_mv));
    p->r_int_mohm = r_int_mohm;
    p->extended_bits = extended_bits;
    p->pct = clamp_fallback_pct(initial_pct);
    p->oc_limit_ma = POWER_OVERCURRENT_DEFAULT_MA;
}

uint8_t power_pct_from_mv(const uint16_t table_mv[POWER_TABLE_POINTS], uint32_t mv)
{
    if (mv <= table_mv[0]) {
        return 0u;
    }
    if (mv >= table_mv[POWER_TABLE_POINTS - 1u]) {
        return 100u;
    }
    /* The first segment that ends above mv: it starts at or below mv (the
     * one before ended there, or it is the first), whatever the table, and
     * one exists before the last point, which is above mv. */
    unsigned i = 0;
    while (mv >= table_mv[i + 1u]) {
        i++;
    }
    uint32_t lo = table_mv[i];
    uint32_t span = table_mv[i + 1u] - lo;
    /* 10 points per segment, rounded to nearest (half up) */
    uint32_t frac = ((mv - lo) * 10u + span / 2u) / span;
    return (uint8_t)(i * 10u + frac);
}

uint16_t power_voc_mv(uint16_t voltage_mv, int32_t current_ma, uint16_t r_int_mohm)
{
    /* mA * mOhm = uV (one UMULL), rounded half away from zero to mV. A drop
     * of 65536 mV or more clamps to the same end either way, so it stops
     * there and the rest is 32-bit. */
    uint32_t mag_ma = current_ma >= 0 ? (uint32_t)current_ma : 0u - (uint32_t)current_ma;
    uint64_t mag_uv = (uint64_t)mag_ma * r_int_mohm;
    int32_t drop_mv = mag_uv >= 65536000u ? 65536 : (int32_t)(((uint32_t)mag_uv + 500u) / 1000u);
    int32_t voc = (int32_t)voltage_mv + (current_ma >= 0 ? drop_mv : -drop_mv);
    if (voc < 0) {
        voc = 0;
    }
    if (voc > (int32_t)UINT16_MAX) {
        voc = (int32_t)UINT16_MAX;
    }
    return (uint16_t)voc;
}

/* An ADC reading outside half the 0 % point .. 1.5 x the 100 % point cannot
 * come from a live pack (the board would be off): treat it as out of range. */
static bool voltage_plausible(const power_t *p, uint16_t mv)
{
    uint32_t lo = (uint32_t)p->table_mv[0] / 2u;
    uint32_t hi = (uint32_t)p->table_mv[POWER_TABLE_POINTS - 1u] * 3u / 2u;
    return mv > 0u && mv >= lo && mv <= hi;
}

static bool gauge_valid(const power_in_t *in)
{
    return in->valid && in->soc_pct <= 100u;
}

/* The voltage may feed the filter: plausible, and the gauge (if any) in range. */
static bool voltage_ok(const power_t *p, const power_in_t *in)
{
    return in->valid && voltage_plausible(p, in->voltage_mv) &&
           (in->soc_pct == POWER_PCT_NONE || in->soc_pct <= 100u);
}

static uint16_t sample_voc_mv(const power_t *p, const power_in_t *in)
{
    return power_voc_mv(in->voltage_mv, in->current_ma, p->r_int_mohm);
}

static void filter_set(power_t *p, uint16_t mv, uint32_t now_ms)
{
    p->filt_ready = true;
    p->filt_mv = mv;
    p->filt_rem = 0;
    p->filt_last_ms = now_ms;
    p->acc_n = 0;
}

SB_STATIC_ASSERT(65536ull * POWER_TAU_MS <= (unsigned long long)INT32_MAX,
                 "filter_step works in 32 bits");

/* PW-3: forward-Euler first-order low-pass, y += (x - y) * dt / tau, with the
 * division remainder carried so that y reaches x exactly (no stuck offset). */
static void filter_step(power_t *p, uint16_t x_mv, uint32_t now_ms)
{
    uint32_t dt_ms = (uint32_t)(now_ms - p->filt_last_ms);
    p->filt_last_ms = now_ms;
    if (dt_ms > POWER_TAU_MS) {
        dt_ms = POWER_TAU_MS; /* after a long gap the sample simply wins */
    }
    /* |err| <= 65535, dt <= tau, |rem| < tau: |num| < 65536 * tau fits 32 bits. */
    int32_t err_mv = (int32_t)x_mv - (int32_t)p->filt_mv;
    int32_t num = err_mv * (int32_t)dt_ms + p->filt_rem;
    int32_t step_mv = num / (int32_t)POWER_TAU_MS; /* truncates toward zero */
    p->filt_rem = num - step_mv * (int32_t)POWER_TAU_MS;
    p->filt_mv = (uint16_t)((int32_t)p->filt_mv + step_mv); /* |step| <= |err|: no overshoot */
}

/* PW-2: 8 valid samples within 100 ms initialise the filter (and the report). */
static bool accumulate(power_t *p, uint16_t voc_mv, uint32_t now_ms)
{
    if (p->acc_n == 0u || sb_elapsed(now_ms, p->acc_first_ms, POWER_BOOT_WINDOW_MS)) {
        p->acc_n = 0u;
        p->acc_sum_mv = 0u;
        p->acc_first_ms = now_ms;
    }
    p->acc_sum_mv += voc_mv;
    p->acc_n++;
    if (p->acc_n < POWER_BOOT_SAMPLES_MIN) {
        return false;
    }
    uint32_t mean = (p->acc_sum_mv + p->acc_n / 2u) / p->acc_n;
    filter_set(p, (uint16_t)mean, now_ms);
    return true;
}

static void report_set(power_t *p, uint8_t pct, uint32_t now_ms)
{
    if (pct != p->pct) {
        p->move_last_ms = now_ms;
    }
    p->pct = pct;
    p->have_sample = true;
    p->jump_timing = false;
}

/* The filtered estimate as a report (start-up, PW-5 target): never 0
 * without the 10 s of PW-6. */
static uint8_t est_pct(const power_t *p)
{
    uint8_t est = power_pct_from_mv(p->table_mv, p->filt_mv);
    return est == 0u ? 1u : est;
}

bool power_boot(power_t *p, const power_in_t samples[], size_t n, uint8_t saved_pct,
                uint32_t now_ms)
{
    /* n <= 65536: the sum of the u16 values plus n / 2 fits 32 bits. */
    SB_ASSERT(p != NULL && (samples != NULL || n == 0u) && n <= POWER_BOOT_SAMPLES_MAX);
    uint32_t sum_mv = 0;
    uint32_t n_v = 0;
    const power_in_t *gauge = NULL;
    for (size_t i = 0; i < n; i++) {
        const power_in_t *s = &samples[i];
        if (gauge_valid(s)) {
            gauge = s;
        }
        if (voltage_ok(p, s)) {
            sum_mv += sample_voc_mv(p, s);
            n_v++;
        }
    }
    p->move_last_ms = now_ms;
    p->t_ref_set = true;
    p->valid_last_ms = now_ms;
    p->stale = false;
    if (n_v >= POWER_BOOT_SAMPLES_MIN) {
        filter_set(p, (uint16_t)((sum_mv + n_v / 2u) / n_v), now_ms);
    }
    if (gauge != NULL) {
        p->pct = gauge->soc_pct;
    } else if (p->filt_ready) {
        p->pct = est_pct(p);
    } else {
        p->pct = clamp_fallback_pct(saved_pct);
        p->have_sample = false;
        p->boot_fault = true;
        return false;
    }
    p->have_sample = true;
    p->boot_fault = false;
    return true;
}

/* PW-8 debounce times, ms: raw must hold its new value for on (rising) /
 * off (falling). Indexed like power_t.deb. */
static const uint16_t k_deb_ms[3][2] = {
    {CHG_ON_MS, CHG_OFF_MS},   /* MSG_POWER_CHARGING */
    {DC_ON_MS, DC_OFF_MS},     /* MSG_POWER_DC_CONNECTED */
    {DOCK_ON_MS, DOCK_OFF_MS}, /* MSG_POWER_ON_DOCK */
};
SB_STATIC_ASSERT(MSG_POWER_CHARGING == 1u && MSG_POWER_DC_CONNECTED == 2u &&
                     MSG_POWER_ON_DOCK == 4u,
                 "debounced input k is bit k of power_status");

static void bits_update(power_t *p, const power_in_t *in, bool current_ok, uint32_t now_ms)
{
    /* PW-8 CHARGING: asserted after 2 s of (charger active or >= 50 mA
     * charge); released when the charger goes inactive, or after 2 s below
     * 20 mA with the charger not active (an active charger is authoritative:
     * the current may be small in the CV tail, or not measured at all).
     * Charge current >= x mA is current_ma <= -x (no negation to overflow). */
    int32_t current_ma = current_ok ? in->current_ma : 0;
    bool chg_on = (p->deb_on & MSG_POWER_CHARGING) != 0u;
    unsigned raw; /* bit k: raw input k */
    if (chg_on && p->chg_prev_active && !in->charger_active) {
        p->deb_on &= (uint8_t)~MSG_POWER_CHARGING; /* released at once; any timing stops below */
        raw = 0u;
    } else {
        raw = (in->charger_active || current_ma <= (chg_on ? -CHG_OFF_MA : -CHG_ON_MA)) ? 1u : 0u;
    }
    p->chg_prev_active = in->charger_active;
    raw |= in->dc_present ? 2u : 0u;
    raw |= (in->dock_power && in->dock_contact) ? 4u : 0u; /* PW-9: powered contacts only */

    /* Debounce: raw must hold its new value for on (rising) / off (falling)
     * ms. Settled inputs (raw = state, nothing timed) need nothing. */
    unsigned on = p->deb_on;
    unsigned timing = p->deb_timing;
    if (((raw ^ on) | timing) != 0u) {
        for (unsigned k = 0; k < 3u; k++) {
            unsigned bit = 1u << k;
            if (((raw ^ on) & bit) == 0u) {
                timing &= ~bit; /* at its state: nothing to time */
            } else {
                if ((timing & bit) == 0u) {
                    timing |= bit;
                    p->deb_since_ms[k] = now_ms;
                }
                if (sb_elapsed(now_ms, p->deb_since_ms[k], k_deb_ms[k][(raw & bit) != 0u ? 0 : 1])) {
                    on ^= bit;
                    timing &= ~bit;
                }
            }
        }
        p->deb_on = (uint8_t)on;
        p->deb_timing = (uint8_t)timing;
    }
    uint8_t bits = p->deb_on;
    chg_on = (bits & MSG_POWER_CHARGING) != 0u;
    bool dock = (bits & MSG_POWER_ON_DOCK) != 0u;

    if (in->dock_beacon) {
        p->beacon_recent = true;
        p->beacon_last_ms = now_ms;
    } else if (p->beacon_recent && sb_elapsed(now_ms, p->beacon_last_ms, POWER_DOCK_BEACON_HOLD_MS)) {
        p->beacon_recent = false; /* latched off so a 49.7-day silence cannot wrap back */
    }

    if (p->extended_bits) {
        if (p->beacon_recent) {
            bits |= MSG_POWER_DOCK_DETECTED;
        }
        if (in->dock_contact && !dock) {
            bits |= MSG_POWER_DOCK_CONTACTED;
        }
        if (in->dock_negotiating && !chg_on) {
            bits |= MSG_POWER_DOCK_NEGOTIATING; /* §9.4: until charging has begun */
        }
    }
    p->bits = bits;
}

/* PW-5 / PW-6 on the filtered estimate. */
static void report_update(power_t *p, const power_in_t *in, uint16_t voc_mv, uint32_t now_ms)
{
    /* PW-6: 0 % only after V <= the 0 % point for 10 s (load-compensated sample). */
    bool empty = false;
    if (voc_mv <= p->table_mv[0]) {
        if (!p->empty_timing) {
            p->empty_timing = true;
            p->empty_since_ms = now_ms;
        }
        empty = sb_elapsed(now_ms, p->empty_since_ms, POWER_EMPTY_AFTER_MS);
    } else {
        p->empty_timing = false;
    }
    if (in->charge_done) {
        report_set(p, 100u, now_ms); /* PW-6: termination is authoritative */
        return;
    }
    if (empty) {
        report_set(p, 0u, now_ms);
        return;
    }
    /* Rounded half up, so "estimate >= 99.5 %" is exactly target 100. */
    uint8_t target = est_pct(p); /* never 0 here either: that is PW-6's above */
    uint8_t r = p->pct;
    unsigned diff = target > r ? (unsigned)(target - r) : (unsigned)(r - target);

    if (diff >= POWER_JUMP_MIN_PCT) {
        if (!p->jump_timing) {
            p->jump_timing = true;
            p->jump_since_ms = now_ms;
        }
        if (sb_elapsed(now_ms, p->jump_since_ms, POWER_JUMP_AFTER_MS)) {
            report_set(p, target, now_ms); /* battery swap / recalibration */
            return;
        }
    } else {
        p->jump_timing = false;
    }

    /* The last step onto 100 % needs only one point, or PW-6's 99.5 % could
     * never be shown (the dead band would hold the report at 99). */
    unsigned need = (target == 100u) ? 1u : POWER_STEP_MIN_PCT;
    if (diff < need || !sb_elapsed(now_ms, p->move_last_ms, POWER_STEP_PERIOD_MS)) {
        return;
    }
    bool charging = (p->bits & MSG_POWER_CHARGING) != 0u;
    bool discharging = !charging && (p->bits & MSG_POWER_DC_CONNECTED) == 0u;
    if (target > r && !discharging) {
        p->pct = (uint8_t)(r + 1u);
        p->move_last_ms = now_ms;
    } else if (target < r && !charging) {
        p->pct = (uint8_t)(r - 1u);
        p->move_last_ms = now_ms;
    }
}

void power_update(power_t *p, const power_in_t *in, uint32_t now_ms)
{
    SB_ASSERT(p != NULL && in != NULL);
    bool v_ok = voltage_ok(p, in);
    bool gauge = gauge_valid(in);
    /* A valid measurement: the gauge answered in range, or there is no gauge
     * and the voltage is plausible. A gauge value 101..254 is invalid. */
    bool valid = gauge || (in->soc_pct == POWER_PCT_NONE && v_ok);

    /* Monitor fault timing (HE-1 02 00 00). */
    if (!p->t_ref_set) {
        p->t_ref_set = true;
        p->valid_last_ms = now_ms;
    }
    if (valid) {
        p->valid_last_ms = now_ms;
        p->stale = false;
        p->boot_fault = false;
    } else if (sb_elapsed(now_ms, p->valid_last_ms, POWER_MONITOR_FAULT_MS)) {
        p->stale = true;
    }

    /* Over-current (HE-1 02 02 00): discharge current, valid samples only. */
    if (valid && p->oc_limit_ma != 0u && in->current_ma > 0 &&
        (uint32_t)in->current_ma >= p->oc_limit_ma) {
        if (!p->oc_timing) {
            p->oc_timing = true;
            p->oc_since_ms = now_ms;
        }
    } else {
        p->oc_timing = false;
    }

    /* The bits first: the direction rules of PW-5 use them. */
    bits_update(p, in, valid, now_ms);

    uint16_t voc_mv = v_ok ? sample_voc_mv(p, in) : 0u;
    bool fresh = false;
    if (v_ok) {
        if (p->filt_ready) {
            filter_step(p, voc_mv, now_ms);
        } else {
            fresh = accumulate(p, voc_mv, now_ms);
        }
    }

    if (gauge) {
        report_set(p, in->soc_pct, now_ms); /* PW-1: a fuel gauge wins */
        p->empty_timing = false;
        return;
    }
    if (!v_ok) {
        p->empty_timing = false; /* never 0 % on a measurement we do not have */
        return;
    }
    if (fresh) {
        report_set(p, est_pct(p), now_ms); /* PW-2 late start (no valid boot samples) */
        return;
    }
    if (p->filt_ready) {
        report_update(p, in, voc_mv, now_ms);
    }
}

uint16_t power_filtered_mv(const power_t *p)
{
    return p->filt_ready ? p->filt_mv : 0u;
}

bool power_monitor_fault(const power_t *p, uint32_t now_ms)
{
    if (p->boot_fault || p->stale) {
        return true;
    }
    return p->t_ref_set && sb_elapsed(now_ms, p->valid_last_ms, POWER_MONITOR_FAULT_MS);
}

bool power_overcurrent(power_t *p, uint32_t limit_ma, uint32_t now_ms)
{
    if (limit_ma != p->oc_limit_ma) {
        p->oc_limit_ma = limit_ma;
        p->oc_timing = false;
        return false;
    }
    return p->oc_timing && sb_elapsed(now_ms, p->oc_since_ms, POWER_OVERCURRENT_MS);
}

uint8_t power_saved_pct(const power_t *p)
{
    return p->have_sample ? p->pct : POWER_PCT_NONE;
}
