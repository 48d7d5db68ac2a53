/* SPDX-License-Identifier: MIT */
/* Safety sensors and motion inhibit (behaviour.md §5 SI-1..SI-14, MS-1 rows
 * 2, 3, 5, 6): debounce of bumpers, cliffs, wheel drops, e-stop and brake
 * release; the GET_BASE_BUMPER_DATA bitmap; the per-tick MOTION_* restriction
 * mask with hold times and the e-stop restart rule; the conditions the
 * 100 ms health evaluation reads; the service counters.
 *
 * Pure logic: no HAL, no clock, no heap. Time is a u32 ms parameter and every
 * comparison is wrap-safe (TM-2). All functions run in the cooperative loop
 * (never in an ISR); every call is O(SB_SAFETY_SENSORS_MAX) at most, and
 * the per-sample and per-tick calls are O(1) while nothing is active.
 *
 * Blocked-direction stops: the mask only says which wheel directions are
 * blocked; motion_tick() already zeroes a blocked wheel in the same tick
 * (faster than a QUICK ramp, SI-5/SI-9) and makes the ramp state follow the
 * clamp (SI-8), so no separate QUICK flag is needed. */
#ifndef SLAMBASE_SAFETY_H
#define SLAMBASE_SAFETY_H

#include "proto/health_code.h"
#include "proto/sb_defs.h"
#include "slambase/settings.h"

/* SI-2 debounce table, ms. */
#define SAFETY_BUMPER_ASSERT_MS 10u
#define SAFETY_BUMPER_RELEASE_MS 50u
#define SAFETY_CLIFF_ASSERT_MS 0u          /* first drop reading */
#define SAFETY_CLIFF_RELEASE_MS 100u
#define SAFETY_CLIFF_RELEASE_READINGS 2u   /* consecutive floor readings */
#define SAFETY_WHEEL_DROP_ASSERT_MS 20u
#define SAFETY_WHEEL_DROP_RELEASE_MS 200u
#define SAFETY_ESTOP_ASSERT_MS 0u          /* immediately */
#define SAFETY_ESTOP_RELEASE_MS 500u
#define SAFETY_BRAKE_ASSERT_MS 20u
#define SAFETY_BRAKE_RELEASE_MS 500u
/* SI-7 hold times after the debounced release, ms. */
#define SAFETY_BUMPER_HOLD_MS 300u
#define SAFETY_CLIFF_HOLD_MS 500u
#define SAFETY_WHEEL_DROP_HOLD_MS 1000u
/* SI-12, SI-13 health thresholds, ms. */
#define SAFETY_CLIFF_FAULT_MS 1000u
#define SAFETY_BUMPER_STUCK_MS 10000u

#define SAFETY_IDS_MAX 32u /* bit positions of GET_BASE_BUMPER_DATA */

/* Inputs that are not bumpers or cliffs, for safety_input_assertions(). */
typedef enum {
    SAFETY_INPUT_ESTOP = 0,
    SAFETY_INPUT_BRAKE = 1,
    SAFETY_INPUT_WHEEL_DROP_LEFT = 2,
    SAFETY_INPUT_WHEEL_DROP_RIGHT = 3,
    SAFETY_INPUT_COUNT = 4
} safety_input_t;

/* Samples of one safety_update() call. */
typedef struct {
    uint32_t active;      /* bit i = digital line i active (polarity applied) */
    uint32_t invalid;     /* bit i = line i cannot measure: ambient-IR saturation,
                             ADC out of range, or no measurement cycle for 200 ms
                             (SI-12; the caller applies the 200 ms) */
    bool sensor_board_ok; /* false = the sensor board is lost (SI-12 last bullet);
                             the caller applies the HE-1 500 ms silence rule */
    uint32_t now_ms;
} safety_in_t;

/* One debounced input. Internal; exposed only so the caller can own it. */
#define SAFETY_DEB_ON 0x01u   /* debounced state */
#define SAFETY_DEB_CAND 0x02u /* a change of state is being timed */
#define SAFETY_DEB_HOLD 0x04u /* released, SI-7 hold still running */
typedef struct {
    uint8_t st;            /* SAFETY_DEB_* */
    uint8_t cand_n;        /* consecutive readings in the candidate run, saturating at
                              255 (above every rule's count) */
    uint32_t cand_ms;      /* first reading of the candidate run */
    uint32_t t_ms;         /* while on: first active reading of the run that asserted
                              (a cliff that cannot measure: since when, see below);
                              while holding (never on): time of the debounced release */
} safety_deb_t;

/* Flags of one cached sensor slot. */
#define SAFETY_SF_VALID 0x01u   /* id < 32, input < 32 and kind known */
#define SAFETY_SF_IGNORED 0x02u /* SI-12 service override */
#define SAFETY_SF_CLIFF 0x04u   /* kind: cliff (else bumper) */
#define SAFETY_SF_INVALID 0x08u /* cannot measure now (SI-12) */
#define SAFETY_SF_FAULT 0x10u   /* invalid for >= SAFETY_CLIFF_FAULT_MS */
#define SAFETY_SF_STUCK 0x20u   /* pressed for >= SAFETY_BUMPER_STUCK_MS */

/* One configured bumper or cliff (cfg->safety[i]), as cached at the last
 * safety_configure(). A slot without SAFETY_SF_VALID is all zero. A cliff
 * that cannot measure is always debounced-on (it reads as a drop, asserted
 * at once), and its assertion time is never read: while SAFETY_SF_INVALID,
 * deb.t_ms holds the time since which it cannot measure (SI-12). */
typedef struct {
    uint8_t flags;         /* SAFETY_SF_* */
    uint8_t id;
    uint8_t input;
    uint8_t block_mask;    /* MOTION_INHIBIT_FORWARD / _BACKWARD (SI-4) */
    safety_deb_t deb;
    uint32_t assertions;   /* SI-14: debounced assertions of this sensor, saturating */
    uint32_t last_ms;      /* SI-14: time of the last one */
} safety_sensor_t;

typedef struct {
    bool started;          /* safety_update() has run at least once */
    bool need_rearm;       /* SI-10/SI-11 restart condition not yet met */
    bool board_down;
    bool busy;             /* a sample with every line inactive and valid would change
                              some state (a debounce, hold or sensor flag is set) */
    uint8_t n_slots;       /* sensors[] beyond this index are all invalid */
    uint8_t input_line[SAFETY_INPUT_COUNT]; /* cached cfg lines, >= 32 = not fitted */
    uint32_t lines;        /* every line a valid sensor or fitted input reads */
    uint32_t ignored_cliff_ids; /* bit id: a valid cliff with that id is ignored */
    safety_sensor_t sensors[SB_SAFETY_SENSORS_MAX];
    safety_deb_t input[SAFETY_INPUT_COUNT]; /* e-stop, brake, wheel drops */
    uint32_t rearm_ms;     /* last time the restart condition was met */
    /* SI-14: debounced assertions, saturating, with the last assertion time */
    uint32_t input_assertions[SAFETY_INPUT_COUNT];
    uint32_t input_last_ms[SAFETY_INPUT_COUNT];
} safety_t;

/* Resets s (caller-owned) to "nothing asserted, no restart pending" and
 * caches cfg (not kept). Until the first safety_update() the module knows
 * nothing: safety_restrict() then answers MOTION_DISABLE. */
void safety_init(safety_t *s, const settings_t *cfg);

/* One sampling step; call every 5 ms or faster (SI-1), in time order.
 * Applies the SI-2 debounce (a "reading" is one call), SI-12 fail-safe
 * (a cliff line that is invalid, or any cliff while the board is lost, is a
 * "drop" reading; an invalid bumper, wheel-drop, e-stop or brake line gives
 * no information: its debounced state is held and any running debounce
 * restarts), SI-7 hold bookkeeping and the SI-14 counters. cfg is re-read on
 * every call; entries with id >= 32, input >= 32 or an unknown kind are
 * skipped, an unknown `blocks` value blocks both directions. */
void safety_update(safety_t *s, const settings_t *cfg, const safety_in_t *in);

/* Re-reads cfg (not kept) into the cache that safety_sample() uses, with the
 * rules of safety_update(): a changed id, kind or input line restarts that
 * slot; `ignored` and the blocked direction take effect at once. Call it
 * whenever the settings change. O(SB_SAFETY_SENSORS_MAX). */
void safety_configure(safety_t *s, const settings_t *cfg);

/* safety_update() on the configuration cached by the last safety_init() or
 * safety_configure(), for a caller whose settings only change through
 * safety_configure(). O(configured sensors); a sample with every monitored
 * line inactive and valid while nothing is asserted, timed or held costs
 * O(1). */
void safety_sample(safety_t *s, const safety_in_t *in);

/* GET_BASE_BUMPER_DATA (SI-3, protocol.md §9.7): bit id = 0 while that
 * sensor is debounced-triggered (a cliff that cannot measure is triggered),
 * 1 otherwise; unused and `ignored` ids read 1. Hold times do not apply. */
uint32_t safety_bumper_bitmap(const safety_t *s);

/* Restriction mask for this control tick (MS-1 rows 2, 3, 5, 6):
 * - MOTION_INHIBIT_FORWARD / MOTION_INHIBIT_BACKWARD for every non-ignored
 *   bumper or cliff that is asserted or within its hold time (SI-4, SI-5,
 *   SI-7); x_mm >= 0 blocks forward, x_mm < 0 backward, `blocks` overrides;
 * - both for a wheel drop, asserted or within its 1000 ms hold (SI-9);
 * - MOTION_DISABLE while the e-stop or brake release is debounced-active and
 *   until the restart condition holds (SI-10, SI-11).
 * now_ms is the tick time (at or after the last safety_update()). */
uint8_t safety_restrict(const safety_t *s, uint32_t now_ms);

/* A well-formed SET_BASE_MOTOR / SET_V_AND_GET_DEADRECKON was accepted;
 * all_zero = every velocity component is 0. SI-10 item 2: an all-zero
 * command counts only once the e-stop and brake are both debounced-released
 * (inactive for 500 ms). */
void safety_on_motion_cmd(safety_t *s, bool all_zero, uint32_t now_ms);

/* The motion-command watchdog expired (MS-2). Counts for SI-10 item 2 under
 * the same rule. The caller MAY also call it on every tick while no motion
 * command is in force: with no command there is nothing stale to restart. */
void safety_on_watchdog_expired(safety_t *s, uint32_t now_ms);

/* Debounced state, hold times not applied. */
bool safety_wheel_drop(const safety_t *s); /* either wheel: TRACTION_LOST (SI-3) */
bool safety_estop(const safety_t *s);      /* SYSTEM / EMERGENCY_STOP cause (SI-10) */
bool safety_brake(const safety_t *s);      /* SYSTEM / BRAKE_RELEASED cause (SI-11) */

/* SENSOR / BUMPER_DOWN cause for bumper `id` (SI-13): a non-ignored bumper
 * that has been pressed (debounced state asserted) for >= 10 s, counted from
 * the first active reading of its press. Clears on the debounced release.
 * false for an unknown id. */
bool safety_bumper_stuck(const safety_t *s, uint8_t id, uint32_t now_ms);

/* SENSOR / CLIFF_DOWN cause for cliff `id` (SI-12): true once the sensor has
 * been unable to measure for >= 1 s, *level = HC_LEVEL_ERROR; clears on the
 * first valid reading. An `ignored` cliff is listed at HC_LEVEL_WARN for as
 * long as it is ignored, whether or not it can measure, so that the override
 * stays visible. level may be NULL; it is set to HC_LEVEL_NONE when false. */
bool safety_cliff_fault(const safety_t *s, uint8_t id, uint32_t now_ms, hc_level_t *level);

/* The SI-12 / SI-13 health condition of sensor slot i (cfg->safety[i] as
 * cached): id SAFETY_IDS_MAX for a slot without a valid sensor (or i >=
 * safety_slot_count()); else its id, whether it is a cliff, and the level:
 * HC_LEVEL_NONE when safety_bumper_stuck() / safety_cliff_fault() would
 * be false for that id, else the level they give (a stuck bumper:
 * HC_LEVEL_WARN). With unique ids (CF-2) the same answers by slot. */
typedef struct {
    uint8_t id;
    bool cliff;
    uint8_t level; /* hc_level_t */
} safety_health_t;
safety_health_t safety_slot_health(const safety_t *s, unsigned i, uint32_t now_ms);

/* Slots below this may hold a valid sensor. */
static inline unsigned safety_slot_count(const safety_t *s)
{
    return s->n_slots;
}

/* Nothing is asserted, timing, held, blinded or faulted and no cliff is
 * ignored: safety_bumper_stuck() and safety_cliff_fault() are false for
 * every id. O(1). */
bool safety_quiet(const safety_t *s);

/* SENSOR / CONTROLLER_DOWN cause: sensor_board_ok was false at the last update. */
bool safety_sensor_board_down(const safety_t *s);

/* SI-14: debounced assertions of sensor `id` (saturating; ignored ones
 * included) and, via last_ms (may be NULL), the time of the last one. The
 * counters belong to the configured sensor with that id (ids are unique,
 * CF-2) and restart when its slot changes id, kind or line. 0 and
 * *last_ms = 0 when never asserted or no sensor has that id. */
uint32_t safety_assertions(const safety_t *s, uint8_t id, uint32_t *last_ms);

/* SI-14 for the e-stop, brake release and wheel drops; same contract. */
uint32_t safety_input_assertions(const safety_t *s, safety_input_t which, uint32_t *last_ms);

#endif
