/* SPDX-License-Identifier: MIT */
#include "slambase/power.h"

#include "proto/msg.h"

#include <string.h>

void power_init(power_t *p, const uint16_t table_mv[11], uint16_t r_int_mohm, bool extended_bits,
                uint8_t initial_pct)
{
    memset(p, 0, sizeof(*p));
    memcpy(p->table_mv, table_mv, sizeof(p->table_mv));
    p->r_int_mohm = r_int_mohm;
    p->extended_bits = extended_bits;
    p->pct = initial_pct > 100u ? 100u : initial_pct;
}

uint8_t power_pct_from_mv(const uint16_t table_mv[11], uint32_t mv)
{
    if (mv <= table_mv[0]) {
        return 0u;
    }
    if (mv >= table_mv[10]) {
        return 100u;
    }
    for (unsigned i = 0; i < 10u; i++) {
        uint32_t lo = table_mv[i];
        uint32_t hi = table_mv[i + 1u];
        if (mv < hi) {
            /* 10 points per segment, rounded to nearest */
            uint32_t span = hi - lo;
            uint32_t frac = ((mv - lo) * 10u + span / 2u) / span;
            return (uint8_t)(i * 10u + frac);
        }
    }
    return 100u;
}

void power_update(power_t *p, const power_in_t *in, uint32_t now_ms)
{
    (void)now_ms;
    if (in->valid) {
        if (in->soc_pct <= 100u) {
            p->pct = in->soc_pct; /* PW-1: a fuel gauge wins */
        } else {
            /* PW-3: compensate for load, V_oc = V + I * R_int. */
            int64_t voc = (int64_t)in->voltage_mv +
                          ((int64_t)in->current_ma * (int64_t)p->r_int_mohm) / 1000;
            if (voc < 0) {
                voc = 0;
            }
            p->pct = power_pct_from_mv(p->table_mv, (uint32_t)voc);
        }
        p->have_sample = true;
    }
    uint8_t bits = 0;
    if (in->charger_active) {
        bits |= MSG_POWER_CHARGING;
    }
    if (in->dc_present) {
        bits |= MSG_POWER_DC_CONNECTED;
    }
    if (in->dock_power && in->dock_contact) {
        bits |= MSG_POWER_ON_DOCK; /* PW-9: contacts and power, never IR alone */
    }
    if (p->extended_bits) {
        if (in->dock_beacon) {
            bits |= MSG_POWER_DOCK_DETECTED;
        }
        if (in->dock_contact && !in->dock_power) {
            bits |= MSG_POWER_DOCK_CONTACTED;
        }
    }
    p->bits = bits;
}
