/* SPDX-License-Identifier: MIT */
/* Battery percentage and power_status bits (behaviour.md §7). */
#ifndef SLAMBASE_POWER_H
#define SLAMBASE_POWER_H

#include "proto/sb_defs.h"

typedef struct {
    bool valid;
    uint16_t voltage_mv;
    int32_t current_ma; /* positive = discharge */
    uint8_t soc_pct;    /* fuel gauge, 0xFF = none */
    bool dc_present;
    bool dock_power;
    bool dock_contact;
    bool charger_active;
    bool dock_beacon;   /* a dock beacon heard within 260 ms */
} power_in_t;

typedef struct {
    uint16_t table_mv[11]; /* PW-4: 0, 10, ..., 100 % */
    uint16_t r_int_mohm;
    bool extended_bits;
    uint8_t pct;        /* reported percentage, never a placeholder 0 (PW-2) */
    uint8_t bits;       /* power_status */
    bool have_sample;
} power_t;

/* initial_pct: the value to report until a valid sample arrives (PW-2:
 * last saved value or 50). */
void power_init(power_t *p, const uint16_t table_mv[11], uint16_t r_int_mohm, bool extended_bits,
                uint8_t initial_pct);

/* PW-4: open-circuit voltage to percent through the 11-point table,
 * rounded to nearest, clamped to 0..100. */
uint8_t power_pct_from_mv(const uint16_t table_mv[11], uint32_t mv);

/* Updates the reported state from one sample. */
void power_update(power_t *p, const power_in_t *in, uint32_t now_ms);

static inline uint8_t power_pct(const power_t *p)
{
    return p->pct;
}
static inline uint8_t power_status_bits(const power_t *p)
{
    return p->bits;
}

#endif
