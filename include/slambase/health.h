/* SPDX-License-Identifier: MIT */
/* Health registry (behaviour.md §6): one catalogue, a list of at most 32
 * entries in order of first raise, snapshots for GET_ERROR, clearing that
 * ignores the level byte. Pure logic: time is given. */
#ifndef SLAMBASE_HEALTH_H
#define SLAMBASE_HEALTH_H

#include <stddef.h>

#include "proto/health_code.h"
#include "proto/msg.h"
#include "slambase/sb_config.h"

/* X(name, component, kind, default level, latched, instances, message)
 * Messages with a '#' get the instance number in decimal in its place;
 * two-instance wheel entries use "Left"/"Right" texts instead (HE-1). */
#define HEALTH_CATALOGUE(X)                                                              \
    X(EMERGENCY_STOP, HC_COMP_SYSTEM, 0x01u, HC_LEVEL_ERROR, false, 1u, "Emergency stop")  \
    X(TEMPERATURE_HIGH, HC_COMP_SYSTEM, 0x02u, HC_LEVEL_WARN, false, 1u, "Temperature high") \
    X(TEMPERATURE_LOW, HC_COMP_SYSTEM, 0x03u, HC_LEVEL_WARN, false, 1u, "Temperature low") \
    X(BRAKE_RELEASED, HC_COMP_SYSTEM, 0x07u, HC_LEVEL_ERROR, false, 1u, "Brake released")  \
    X(CORE_LINK_LOST, HC_COMP_SYSTEM, 0x80u, HC_LEVEL_WARN, true, 1u, "Core link lost")    \
    X(CONFIG_DEFAULTS, HC_COMP_SYSTEM, 0x81u, HC_LEVEL_WARN, false, 1u,                    \
      "Config invalid, using defaults")                                                  \
    X(WATCHDOG_RESET, HC_COMP_SYSTEM, 0x82u, HC_LEVEL_WARN, true, 1u, "Watchdog reset")    \
    X(LINK_ERRORS, HC_COMP_SYSTEM, 0x83u, HC_LEVEL_WARN, false, 1u, "Link framing errors") \
    X(BATTERY_MONITOR, HC_COMP_POWER, 0x00u, HC_LEVEL_ERROR, false, 1u,                    \
      "Battery monitor fault")                                                           \
    X(BATTERY_LOW, HC_COMP_POWER, 0x01u, HC_LEVEL_WARN, false, 1u, "Battery low")          \
    X(OVER_CURRENT, HC_COMP_POWER, 0x02u, HC_LEVEL_ERROR, false, 1u, "Over-current")       \
    X(DRIVE_OFFLINE, HC_COMP_MOTION, 0x00u, HC_LEVEL_FATAL, false, 2u, "* drive offline")  \
    X(MOTOR_ALARM, HC_COMP_MOTION, 0x01u, HC_LEVEL_ERROR, false, 2u, "* motor alarm")      \
    X(ENCODER_FAULT, HC_COMP_MOTION, 0x02u, HC_LEVEL_ERROR, false, 2u, "* encoder fault")  \
    X(SENSOR_BOARD, HC_COMP_SENSOR, 0x00u, HC_LEVEL_ERROR, false, 8u, "Sensor board offline") \
    X(BUMPER_STUCK, HC_COMP_SENSOR, 0x01u, HC_LEVEL_WARN, false, 32u, "Bumper # stuck")    \
    X(CLIFF_FAULT, HC_COMP_SENSOR, 0x02u, HC_LEVEL_ERROR, false, 32u, "Cliff sensor # fault") \
    X(RANGE_FAULT, HC_COMP_SENSOR, 0x03u, HC_LEVEL_WARN, false, 16u, "Range sensor # fault")

#define HEALTH_ENUM(name, comp, kind, lvl, latched, inst, text) HEALTH_##name,
typedef enum { HEALTH_CATALOGUE(HEALTH_ENUM) HEALTH_CATALOGUE_COUNT } health_cond_id_t;
#undef HEALTH_ENUM

/* The first two bytes of a tracked condition, and a GET_ERROR snapshot
 * entry (a copy of them: the code is made from it on demand, health_code()
 * depends only on cat, instance, level and the fixed fatal_level_3). */
#define HEALTH_COND_HEAD                                                   \
    uint8_t cat : 5;      /* health_cond_id_t */                            \
    bool cause : 1;       /* cause present now */                           \
    bool raised : 1;      /* occurrence counted and not cleared/ended */    \
    bool listed : 1;      /* in the list */                                 \
    uint8_t instance : 5;                                                   \
    uint8_t level : 3;    /* hc_level_t, current */

/* One tracked condition. Bit fields keep the table small (48 entries). */
typedef struct {
    HEALTH_COND_HEAD
    uint16_t count;       /* occurrences, saturating (HE-10) */
    uint32_t first_ms;
    uint32_t last_ms;
} health_cond_t;

typedef struct {
    HEALTH_COND_HEAD
} health_snap_entry_t;
SB_STATIC_ASSERT(sizeof(health_snap_entry_t) == 2u &&
                     offsetof(health_cond_t, count) == sizeof(health_snap_entry_t),
                 "a snapshot entry is a condition's first two bytes");

/* Latched catalogue entries (one instance each): their cause-end times
 * (HE-9) live in health_t, not in every condition. */
#define HEALTH_COUNT_LATCHED(name, comp, kind, lvl, latched, inst, text) +((latched) ? 1 : 0) /* NOLINT(bugprone-macro-parentheses): a term of a sum */
enum { HEALTH_LATCHED_COUNT = 0 HEALTH_CATALOGUE(HEALTH_COUNT_LATCHED) };
#undef HEALTH_COUNT_LATCHED

typedef struct {
    /* settings (health_init) */
    uint32_t latch_expiry_ms;
    bool fatal_level_3;
    /* the tracked conditions */
    health_cond_t conds[SB_HEALTH_CONDS_MAX];
    uint8_t n_conds;
    uint32_t tracked_cats;  /* bit cat set: conds[] may hold an entry of that cat */
    uint32_t latch_end_ms[HEALTH_LATCHED_COUNT]; /* cause end of latched entry k (HE-9) */
    /* the list (HE-2, HE-3, HE-4) */
    uint8_t list[SB_HEALTH_LIST_MAX]; /* conds[] indices of the listed entries, in
                                         order of listing */
    uint8_t n_listed;
    uint32_t overflows;     /* HE-2 */
    bool prompt;            /* HE-13: newly raised ERROR/FATAL */
    /* the GET_ERROR snapshot (HE-5) */
    health_snap_entry_t snap[SB_HEALTH_LIST_MAX];
    uint8_t snap_count;
    bool snap_valid;
    uint32_t snap_ms;
} health_t;

void health_init(health_t *h, uint32_t latch_expiry_s, bool fatal_level_3);

/* health_init() on a *h that is all zero already (a zeroed owner). */
static inline void health_init_zeroed(health_t *h, uint32_t latch_expiry_s, bool fatal_level_3)
{
    h->latch_expiry_ms = latch_expiry_s * 1000u;
    h->fatal_level_3 = fatal_level_3;
}

/* Reports the state of one condition (called by the 100 ms evaluation, or
 * at once on an event). Level-triggered entries are listed while active
 * and leave when inactive; latched ones are raised on an inactive->active
 * edge and stay until cleared or latch expiry. level is the current level
 * (WARN/ERROR/FATAL; NONE means the catalogue default). instance must be
 * below the catalogue's instance count, else the call is ignored. */
void health_set(health_t *h, health_cond_id_t cat, uint8_t instance, bool active,
                hc_level_t level, uint32_t now_ms);

/* false: no condition of cat is tracked, so reporting one inactive
 * (health_set(..., false, ...)) changes nothing. O(1). */
bool health_may_track(const health_t *h, health_cond_id_t cat);

/* Periodic housekeeping: latch expiry (HE-9). */
void health_tick(health_t *h, uint32_t now_ms);

/* HE-12 health_flag over every active condition, listed or not. */
uint8_t health_flag(const health_t *h);

/* GET_HEALTH: takes the snapshot (HE-5) and fills flag and count. */
void health_get_health(health_t *h, uint32_t now_ms, msg_health_ans_t *out);

/* GET_ERROR: SB_ERR_RANGE when id >= snapshot count. Takes a new snapshot
 * first when none exists or it is older than 2 s. */
SB_NODISCARD sb_err_t health_get_error(health_t *h, uint8_t id, uint32_t now_ms,
                                       msg_error_ans_t *out);

/* CLR_ERROR: matches bits 23:0 (HE-7). SB_ERR_NOTFOUND when the code is
 * outside the catalogue; SB_OK otherwise, listed or not. */
SB_NODISCARD sb_err_t health_clear(health_t *h, uint32_t code, uint32_t now_ms);

/* True when code (bits 23:0) is a catalogue code. */
bool health_in_catalogue(uint32_t code);

/* Writes the fixed message of (cat, instance) into out (32 bytes, NUL-padded). */
void health_message(health_cond_id_t cat, uint8_t instance, char out[MSG_HEALTH_MSG_LEN]);

/* Code (with level byte) of (cat, instance) at a level. */
uint32_t health_code(const health_t *h, health_cond_id_t cat, uint8_t instance, hc_level_t level);

/* Listed entry count now. */
uint8_t health_listed_count(const health_t *h);

/* Is (cat, instance) listed? */
bool health_is_listed(const health_t *h, health_cond_id_t cat, uint8_t instance);

/* HE-13: returns and clears the "prompt the Core" flag. */
bool health_take_prompt(health_t *h);

#endif
