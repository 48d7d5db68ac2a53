/* SPDX-License-Identifier: MIT */
#include "slambase/safety.h"

#include "slambase/motion.h"

#include <string.h>

#define SAFETY_LINES 32u

typedef struct {
    uint32_t assert_ms;
    uint32_t release_ms;
    uint32_t release_readings; /* consecutive inactive readings needed */
} deb_rule_t;

static const deb_rule_t k_bumper_rule = {SAFETY_BUMPER_ASSERT_MS, SAFETY_BUMPER_RELEASE_MS, 1u};
static const deb_rule_t k_cliff_rule = {SAFETY_CLIFF_ASSERT_MS, SAFETY_CLIFF_RELEASE_MS,
                                        SAFETY_CLIFF_RELEASE_READINGS};
static const deb_rule_t k_wheel_drop_rule = {SAFETY_WHEEL_DROP_ASSERT_MS,
                                             SAFETY_WHEEL_DROP_RELEASE_MS, 1u};
static const deb_rule_t k_estop_rule = {SAFETY_ESTOP_ASSERT_MS, SAFETY_ESTOP_RELEASE_MS, 1u};
static const deb_rule_t k_brake_rule = {SAFETY_BRAKE_ASSERT_MS, SAFETY_BRAKE_RELEASE_MS, 1u};

static bool line_bit(uint32_t bits, uint8_t line)
{
    return line < SAFETY_LINES && ((bits >> line) & 1u) != 0u;
}

static void count(uint32_t *n, uint32_t *last_ms, uint32_t now_ms)
{
    if (*n != UINT32_MAX) {
        (*n)++;
    }
    *last_ms = now_ms;
}

/* One reading. Returns +1 on a debounced assertion, -1 on a release, else 0.
 * A reading equal to the debounced state cancels a running candidate, so a
 * change needs a stable run of the required length (SI-2). */
static int deb_step(safety_deb_t *d, const deb_rule_t *r, bool active, uint32_t now_ms)
{
    if (active == d->on) {
        d->cand = false;
        return 0;
    }
    if (!d->cand) {
        d->cand = true;
        d->cand_ms = now_ms;
        d->cand_n = 0;
    }
    if (d->cand_n != UINT32_MAX) {
        d->cand_n++;
    }
    if (active) {
        if (!sb_elapsed(now_ms, d->cand_ms, r->assert_ms)) {
            return 0;
        }
        d->on = true;
        d->cand = false;
        d->holding = false;
        d->on_since_ms = d->cand_ms;
        return 1;
    }
    if (!sb_elapsed(now_ms, d->cand_ms, r->release_ms) || d->cand_n < r->release_readings) {
        return 0;
    }
    d->on = false;
    d->cand = false;
    d->holding = true;
    d->release_ms = now_ms;
    return -1;
}

/* An input that cannot measure gives no information: hold the state and
 * make any change start over on valid readings. */
static void deb_no_reading(safety_deb_t *d)
{
    d->cand = false;
}

/* SI-7: ends a finished hold here, so safety_restrict() (const, and maybe
 * called rarely) never meets a hold older than the u32 wrap. */
static void deb_hold_tick(safety_deb_t *d, uint32_t hold_ms, uint32_t now_ms)
{
    if (d->holding && sb_elapsed(now_ms, d->release_ms, hold_ms)) {
        d->holding = false;
    }
}

static bool deb_inhibits(const safety_deb_t *d, uint32_t hold_ms, uint32_t now_ms)
{
    return d->on || (d->holding && !sb_elapsed(now_ms, d->release_ms, hold_ms));
}

static uint8_t block_mask_of(const settings_safety_t *c)
{
    switch (c->blocks) {
    case SAFETY_BLOCKS_AUTO:
        return c->x_mm >= 0 ? MOTION_INHIBIT_FORWARD : MOTION_INHIBIT_BACKWARD; /* SI-4 */
    case SAFETY_BLOCKS_FORWARD:
        return MOTION_INHIBIT_FORWARD;
    case SAFETY_BLOCKS_BACKWARD:
        return MOTION_INHIBIT_BACKWARD;
    default: /* BOTH, and an unknown value fails safe */
        return (uint8_t)(MOTION_INHIBIT_FORWARD | MOTION_INHIBIT_BACKWARD);
    }
}

/* Re-reads cfg->safety[i]; a changed id, kind or line restarts that slot. */
static void refresh_sensor(safety_sensor_t *ss, const settings_safety_t *c, bool present)
{
    bool valid = present && c->id < SAFETY_IDS_MAX && c->input < SAFETY_LINES &&
                 (c->kind == (uint8_t)SAFETY_KIND_BUMPER || c->kind == (uint8_t)SAFETY_KIND_CLIFF);
    if (!valid) {
        memset(ss, 0, sizeof(*ss));
        return;
    }
    if (!ss->valid || ss->id != c->id || ss->kind != c->kind || ss->input != c->input) {
        memset(ss, 0, sizeof(*ss));
        ss->valid = true;
        ss->id = c->id;
        ss->kind = c->kind;
        ss->input = c->input;
    }
    ss->ignored = c->ignored;
    ss->block_mask = block_mask_of(c);
}

static void refresh_config(safety_t *s, const settings_t *cfg)
{
    /* Bounded by the array, whatever safety_num says. */
    for (unsigned i = 0; i < SB_SAFETY_SENSORS_MAX; i++) {
        refresh_sensor(&s->sensors[i], &cfg->safety[i], i < (unsigned)cfg->safety_num);
    }
}

void safety_init(safety_t *s, const settings_t *cfg)
{
    SB_ASSERT(s != NULL && cfg != NULL);
    memset(s, 0, sizeof(*s));
    refresh_config(s, cfg);
}

static void update_sensor(safety_t *s, safety_sensor_t *ss, const safety_in_t *in)
{
    bool invalid = !in->sensor_board_ok || line_bit(in->invalid, ss->input);
    bool active = line_bit(in->active, ss->input);
    int edge;
    if (ss->kind == (uint8_t)SAFETY_KIND_CLIFF) {
        /* SI-12: a cliff that cannot measure counts as a drop. */
        edge = deb_step(&ss->deb, &k_cliff_rule, active || invalid, in->now_ms);
        deb_hold_tick(&ss->deb, SAFETY_CLIFF_HOLD_MS, in->now_ms);
    } else {
        if (invalid) {
            deb_no_reading(&ss->deb);
            edge = 0;
        } else {
            edge = deb_step(&ss->deb, &k_bumper_rule, active, in->now_ms);
        }
        deb_hold_tick(&ss->deb, SAFETY_BUMPER_HOLD_MS, in->now_ms);
    }
    if (edge > 0) {
        count(&s->id_assertions[ss->id], &s->id_last_ms[ss->id], in->now_ms);
    }

    if (ss->kind == (uint8_t)SAFETY_KIND_CLIFF) {
        if (!invalid) {
            ss->invalid = false;
            ss->fault = false;
        } else if (!ss->invalid) {
            ss->invalid = true;
            ss->invalid_since_ms = in->now_ms;
        } else if (sb_elapsed(in->now_ms, ss->invalid_since_ms, SAFETY_CLIFF_FAULT_MS)) {
            ss->fault = true; /* latched while invalid: survives the u32 wrap */
        }
    } else {
        if (!ss->deb.on) {
            ss->stuck = false;
        } else if (sb_elapsed(in->now_ms, ss->deb.on_since_ms, SAFETY_BUMPER_STUCK_MS)) {
            ss->stuck = true;
        }
    }
}

static void update_input(safety_t *s, safety_deb_t *d, const deb_rule_t *r, uint8_t line,
                         const safety_in_t *in, safety_input_t which)
{
    if (line >= SAFETY_LINES) { /* SETTINGS_NO_INPUT or out of range: not fitted */
        memset(d, 0, sizeof(*d));
        return;
    }
    if (line_bit(in->invalid, line)) {
        deb_no_reading(d);
        return;
    }
    if (deb_step(d, r, line_bit(in->active, line), in->now_ms) > 0) {
        count(&s->input_assertions[which], &s->input_last_ms[which], in->now_ms);
    }
}

void safety_update(safety_t *s, const settings_t *cfg, const safety_in_t *in)
{
    SB_ASSERT(s != NULL && cfg != NULL && in != NULL);
    refresh_config(s, cfg);
    for (unsigned i = 0; i < SB_SAFETY_SENSORS_MAX; i++) {
        if (s->sensors[i].valid) {
            update_sensor(s, &s->sensors[i], in);
        }
    }
    update_input(s, &s->estop, &k_estop_rule, cfg->estop_input, in, SAFETY_INPUT_ESTOP);
    update_input(s, &s->brake, &k_brake_rule, cfg->brake_input, in, SAFETY_INPUT_BRAKE);
    for (unsigned w = 0; w < 2u; w++) {
        update_input(s, &s->wheel_drop[w], &k_wheel_drop_rule, cfg->wheel_drop_input[w], in,
                     w == 0u ? SAFETY_INPUT_WHEEL_DROP_LEFT : SAFETY_INPUT_WHEEL_DROP_RIGHT);
        deb_hold_tick(&s->wheel_drop[w], SAFETY_WHEEL_DROP_HOLD_MS, in->now_ms);
    }
    /* SI-10/SI-11: any debounced e-stop or brake assertion needs a new
     * restart, and a zero command seen before the release does not count. */
    if (s->estop.on || s->brake.on) {
        s->need_rearm = true;
    }
    s->board_down = !in->sensor_board_ok;
    s->started = true;
}

uint32_t safety_bumper_bitmap(const safety_t *s)
{
    uint32_t bits = UINT32_MAX;
    for (unsigned i = 0; i < SB_SAFETY_SENSORS_MAX; i++) {
        const safety_sensor_t *ss = &s->sensors[i];
        if (ss->valid && !ss->ignored && ss->deb.on) {
            bits &= ~(1u << ss->id);
        }
    }
    return bits;
}

uint8_t safety_restrict(const safety_t *s, uint32_t now_ms)
{
    if (!s->started) {
        return MOTION_DISABLE; /* nothing sampled yet: fail safe */
    }
    uint8_t mask = 0;
    for (unsigned i = 0; i < SB_SAFETY_SENSORS_MAX; i++) {
        const safety_sensor_t *ss = &s->sensors[i];
        if (!ss->valid || ss->ignored) {
            continue;
        }
        uint32_t hold_ms =
            ss->kind == (uint8_t)SAFETY_KIND_CLIFF ? SAFETY_CLIFF_HOLD_MS : SAFETY_BUMPER_HOLD_MS;
        if (deb_inhibits(&ss->deb, hold_ms, now_ms)) {
            mask |= ss->block_mask;
        }
    }
    for (unsigned w = 0; w < 2u; w++) {
        if (deb_inhibits(&s->wheel_drop[w], SAFETY_WHEEL_DROP_HOLD_MS, now_ms)) {
            mask |= (uint8_t)(MOTION_INHIBIT_FORWARD | MOTION_INHIBIT_BACKWARD); /* SI-9 */
        }
    }
    if (s->estop.on || s->brake.on || s->need_rearm) {
        mask |= MOTION_DISABLE;
    }
    return mask;
}

/* SI-10 item 2: the event counts only once both inputs are debounced-
 * released (item 1, "after release (500 ms)"); calls come in time order from
 * the loop, so the state at the call decides. */
static void rearm_event(safety_t *s, uint32_t now_ms)
{
    if (!s->need_rearm || s->estop.on || s->brake.on) {
        return;
    }
    s->need_rearm = false;
    s->rearm_ms = now_ms;
}

void safety_on_motion_cmd(safety_t *s, bool all_zero, uint32_t now_ms)
{
    if (all_zero) {
        rearm_event(s, now_ms);
    }
}

void safety_on_watchdog_expired(safety_t *s, uint32_t now_ms)
{
    rearm_event(s, now_ms);
}

bool safety_wheel_drop(const safety_t *s)
{
    return s->wheel_drop[0].on || s->wheel_drop[1].on;
}

bool safety_estop(const safety_t *s)
{
    return s->estop.on;
}

bool safety_brake(const safety_t *s)
{
    return s->brake.on;
}

bool safety_bumper_stuck(const safety_t *s, uint8_t id, uint32_t now_ms)
{
    for (unsigned i = 0; i < SB_SAFETY_SENSORS_MAX; i++) {
        const safety_sensor_t *ss = &s->sensors[i];
        if (!ss->valid || ss->id != id || ss->kind != (uint8_t)SAFETY_KIND_BUMPER ||
            ss->ignored || !ss->deb.on) {
            continue;
        }
        if (ss->stuck || sb_elapsed(now_ms, ss->deb.on_since_ms, SAFETY_BUMPER_STUCK_MS)) {
            return true;
        }
    }
    return false;
}

bool safety_cliff_fault(const safety_t *s, uint8_t id, uint32_t now_ms, hc_level_t *level)
{
    hc_level_t lvl = HC_LEVEL_NONE;
    for (unsigned i = 0; i < SB_SAFETY_SENSORS_MAX; i++) {
        const safety_sensor_t *ss = &s->sensors[i];
        if (!ss->valid || ss->id != id || ss->kind != (uint8_t)SAFETY_KIND_CLIFF) {
            continue;
        }
        if (ss->ignored) {
            if (lvl == HC_LEVEL_NONE) {
                lvl = HC_LEVEL_WARN; /* SI-12: the override stays visible */
            }
        } else if (ss->fault ||
                   (ss->invalid && sb_elapsed(now_ms, ss->invalid_since_ms, SAFETY_CLIFF_FAULT_MS))) {
            lvl = HC_LEVEL_ERROR;
        }
    }
    if (level != NULL) {
        *level = lvl;
    }
    return lvl != HC_LEVEL_NONE;
}

bool safety_sensor_board_down(const safety_t *s)
{
    return s->board_down;
}

uint32_t safety_assertions(const safety_t *s, uint8_t id, uint32_t *last_ms)
{
    uint32_t n = 0;
    uint32_t t = 0;
    if (id < SAFETY_IDS_MAX) {
        n = s->id_assertions[id];
        t = s->id_last_ms[id];
    }
    if (last_ms != NULL) {
        *last_ms = t;
    }
    return n;
}

uint32_t safety_input_assertions(const safety_t *s, safety_input_t which, uint32_t *last_ms)
{
    uint32_t n = 0;
    uint32_t t = 0;
    if ((unsigned)which < (unsigned)SAFETY_INPUT_COUNT) {
        n = s->input_assertions[which];
        t = s->input_last_ms[which];
    }
    if (last_ms != NULL) {
        *last_ms = t;
    }
    return n;
}
