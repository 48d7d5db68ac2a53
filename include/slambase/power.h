/* SPDX-License-Identifier: MIT */
/* Battery percentage and power_status bits (behaviour.md §7, protocol.md §9.4).
 *
 * Loop context only (not ISR safe). No heap, no floating point, no clock: every
 * function that needs time takes now_ms (u32, wraps every 49.7 days; all
 * comparisons are wrap-safe, TM-2). power_update() is meant to run every
 * control tick (10 ms, TM-1); the query functions at the 100 ms health
 * evaluation (TM-3). Every call is O(1) except power_boot() (O(n)) and the
 * table look-up (11 points). */
#ifndef SLAMBASE_POWER_H
#define SLAMBASE_POWER_H

#include "proto/sb_defs.h"

#define POWER_TABLE_POINTS 11u
#define POWER_PCT_NONE 0xFFu         /* "no value": soc_pct absent, nothing to save */
#define POWER_BOOT_SAMPLES_MIN 8u    /* PW-2 */
#define POWER_BOOT_WINDOW_MS 100u    /* PW-2: the samples lie within 100 ms */
#define POWER_BOOT_SAMPLES_MAX 65536u /* power_boot()'s n: its mean is 32-bit */
#define POWER_FALLBACK_PCT 50u       /* PW-2: nothing saved, nothing measured */
#define POWER_TAU_MS 10000u          /* PW-3 */
#define POWER_STEP_MIN_PCT 2u        /* PW-5 dead band */
#define POWER_STEP_PERIOD_MS 10000u  /* PW-5 */
#define POWER_JUMP_MIN_PCT 10u       /* PW-5 battery swap */
#define POWER_JUMP_AFTER_MS 60000u   /* PW-5 */
#define POWER_EMPTY_AFTER_MS 10000u  /* PW-6 */
#define POWER_MONITOR_FAULT_MS 2000u /* HE-1 02 00 00 */
#define POWER_OVERCURRENT_MS 500u    /* HE-1 02 02 00 */
#define POWER_OVERCURRENT_DEFAULT_MA 10000u /* battery.overcurrent_ma default */
#define POWER_DOCK_BEACON_HOLD_MS 260u      /* PW-8 DOCK_DETECTED */

/* One sample of the power inputs. Zero-initialised = invalid measurement with
 * every signal absent (soc_pct must be set to POWER_PCT_NONE when there is no
 * fuel gauge; a zeroed soc_pct reads as "gauge says 0 %", but only if valid). */
typedef struct {
    bool valid;           /* the measurement (ADC or gauge) answered */
    uint16_t voltage_mv;  /* battery terminal voltage */
    int32_t current_ma;   /* positive = discharge, negative = charge; 0 if not measured */
    uint8_t soc_pct;      /* fuel gauge 0..100, POWER_PCT_NONE = no gauge; else invalid */
    bool dc_present;      /* DC jack input above its threshold (raw) */
    bool dock_power;      /* dock-contact voltage present (raw) */
    bool dock_contact;    /* dock contacts touching (raw) */
    bool charger_active;  /* charger reports it is charging (raw) */
    bool dock_beacon;     /* a dock beacon decoded in this sample; held 260 ms here */
    bool charge_done;     /* charger signals termination (PW-6); false = absent */
    bool dock_negotiating; /* a charge start was requested from the dock (PW-8 0x20) */
} power_in_t;

/* Caller-owned state. Treat every field as private: use the functions. */
typedef struct {
    uint16_t table_mv[POWER_TABLE_POINTS]; /* PW-4: 0, 10, ..., 100 % */
    uint16_t r_int_mohm;
    bool extended_bits;
    uint8_t pct;  /* reported percentage, never a placeholder 0 (PW-2) */
    uint8_t bits; /* power_status */
    bool have_sample; /* pct comes from a measurement (gauge or estimate) */

    /* PW-3 filter on V_oc: value = filt_mv + filt_rem / POWER_TAU_MS, exactly. */
    bool filt_ready;
    uint16_t filt_mv;
    int32_t filt_rem; /* carried remainder, |filt_rem| < POWER_TAU_MS (mV * ms) */
    uint32_t filt_last_ms;
    /* PW-2 start-up accumulation when power_boot() found no (or was not given)
     * valid samples: 8 valid samples within 100 ms initialise the filter. */
    uint8_t acc_n;
    uint32_t acc_sum_mv;
    uint32_t acc_first_ms;

    /* PW-5 / PW-6 */
    uint32_t move_last_ms; /* last change of pct */
    bool jump_timing;
    uint32_t jump_since_ms;
    bool empty_timing;
    uint32_t empty_since_ms;

    /* Monitor fault (HE-1 02 00 00) */
    bool boot_fault;  /* power_boot() found no valid measurement */
    bool t_ref_set;   /* valid_last_ms holds a reference time */
    bool stale;       /* no valid sample for >= 2 s, latched until the next one */
    uint32_t valid_last_ms;

    /* Over-current (HE-1 02 02 00) */
    uint32_t oc_limit_ma;
    bool oc_timing;
    uint32_t oc_since_ms;

    /* PW-8 */
    /* Debounced CHARGING, DC_CONNECTED, ON_DOCK: bit k of power_status */
    uint8_t deb_on;                  /* bit k: debounced state */
    uint8_t deb_timing;              /* bit k: a change of state is being timed */
    uint32_t deb_since_ms[3];        /* start of that timing */
    bool chg_prev_active;
    bool beacon_recent;
    uint32_t beacon_last_ms;
} power_t;

/* Resets *p. table_mv: strictly increasing mV for 0, 10, ..., 100 % (copied).
 * r_int_mohm: internal resistance for load compensation (0 = none).
 * extended_bits: compat.extended_power_bits (0x08/0x10/0x20).
 * initial_pct: what to report until a measurement exists (PW-2: the saved value
 * or 50); clamped to 1..99 since neither end point (PW-6) is known. */
void power_init(power_t *p, const uint16_t table_mv[POWER_TABLE_POINTS], uint16_t r_int_mohm,
                bool extended_bits, uint8_t initial_pct);
/* power_init() on a *p that is all zero already (a zeroed owner). */
void power_init_zeroed(power_t *p, const uint16_t table_mv[POWER_TABLE_POINTS],
                       uint16_t r_int_mohm, bool extended_bits, uint8_t initial_pct);

/* PW-2: start-up, after power_init() and before the UART is served.
 * samples[0..n): taken by the caller within the last 100 ms (POWER_BOOT_WINDOW_MS),
 * n <= POWER_BOOT_SAMPLES_MAX;
 * now_ms: time of the last one. saved_pct: the persisted value or POWER_PCT_NONE.
 * With >= 8 valid voltage samples the filter is set to their mean V_oc and the
 * report to its percentage; a valid fuel-gauge sample (the last one) sets the
 * report directly. Otherwise the report is saved_pct (clamped to 1..99), or 50
 * with none, and power_monitor_fault() is true until a valid sample arrives;
 * power_update() then initialises from its first 8 valid samples.
 * Returns true when the report comes from a measurement. */
bool power_boot(power_t *p, const power_in_t samples[], size_t n, uint8_t saved_pct,
                uint32_t now_ms);

/* PW-4: open-circuit voltage to percent through the 11-point table,
 * rounded to nearest (half up), clamped to 0..100. */
uint8_t power_pct_from_mv(const uint16_t table_mv[POWER_TABLE_POINTS], uint32_t mv);

/* PW-3: load compensation V_oc = V + I * R_int (I positive = discharge), rounded
 * to nearest mV and clamped to 0..65535. */
uint16_t power_voc_mv(uint16_t voltage_mv, int32_t current_ma, uint16_t r_int_mohm);

/* Takes one sample (every control tick, 10 ms): filter, reported value
 * (PW-1..PW-6), debounced power_status bits (PW-8, PW-9), fault timers. */
void power_update(power_t *p, const power_in_t *in, uint32_t now_ms);

/* GET_BASE_STATUS body byte 0: 0..100. */
static inline uint8_t power_pct(const power_t *p)
{
    return p->pct;
}
/* GET_BASE_STATUS body byte 1: bits 0xC0 always 0, 0x38 only if extended. */
static inline uint8_t power_status_bits(const power_t *p)
{
    return p->bits;
}

/* PW-3 filter output in mV (V_oc), 0 before the filter is initialised. */
uint16_t power_filtered_mv(const power_t *p);

/* HE-1 02 00 00 (POWER / CONTROLLER_DOWN): true while no valid measurement
 * exists (boot found none) or none arrived for >= 2 s. Evaluate every 100 ms. */
bool power_monitor_fault(const power_t *p, uint32_t now_ms);

/* HE-1 02 02 00: true when the discharge current has been >= limit_ma for
 * >= 500 ms. power_update() times the condition against the limit stored in *p
 * (POWER_OVERCURRENT_DEFAULT_MA after power_init()); passing a different limit
 * stores it and restarts the 500 ms window. Pass the configured limit on every
 * call (battery.overcurrent_ma). limit_ma 0 disables the check. */
bool power_overcurrent(power_t *p, uint32_t limit_ma, uint32_t now_ms);

/* Value to persist (every 5 min and at orderly shutdown, PW-2), or
 * POWER_PCT_NONE when the report is not from a measurement (do not save). */
uint8_t power_saved_pct(const power_t *p);

#endif
