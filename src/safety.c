/* SPDX-License-Identifier: MIT */
#include "slambase/safety.h"

#include "slambase/motion.h"

#include <string.h>

#define SAFETY_LINES 32u

typedef struct {
    uint16_t assert_ms;
    uint16_t release_ms;
    uint8_t release_readings; /* consecutive inactive readings needed */
    bool blind_is_active;     /* a reading that cannot measure counts as active (SI-12) */
    uint16_t hold_ms;         /* SI-7 hold after the release; 0 = none */
} deb_rule_t;

/* Indexed by safety_input_t, then the bumper and cliff rules. The e-stop
 * and brake have no hold: their released state is all that is ever read. */
#define RULE_BUMPER ((unsigned)SAFETY_INPUT_COUNT)
#define RULE_CLIFF (RULE_BUMPER + 1u)
static const deb_rule_t k_rule[SAFETY_INPUT_COUNT + 2] = {
    {SAFETY_ESTOP_ASSERT_MS, SAFETY_ESTOP_RELEASE_MS, 1u, false, 0u},
    {SAFETY_BRAKE_ASSERT_MS, SAFETY_BRAKE_RELEASE_MS, 1u, false, 0u},
    {SAFETY_WHEEL_DROP_ASSERT_MS, SAFETY_WHEEL_DROP_RELEASE_MS, 1u, false,
     SAFETY_WHEEL_DROP_HOLD_MS},
    {SAFETY_WHEEL_DROP_ASSERT_MS, SAFETY_WHEEL_DROP_RELEASE_MS, 1u, false,
     SAFETY_WHEEL_DROP_HOLD_MS},
    {SAFETY_BUMPER_ASSERT_MS, SAFETY_BUMPER_RELEASE_MS, 1u, false, SAFETY_BUMPER_HOLD_MS},
    {SAFETY_CLIFF_ASSERT_MS, SAFETY_CLIFF_RELEASE_MS, SAFETY_CLIFF_RELEASE_READINGS, true,
     SAFETY_CLIFF_HOLD_MS},
};
SB_STATIC_ASSERT(SAFETY_ESTOP_RELEASE_MS <= UINT16_MAX && SAFETY_BRAKE_RELEASE_MS <= UINT16_MAX &&
                     SAFETY_WHEEL_DROP_HOLD_MS <= UINT16_MAX && SAFETY_CLIFF_HOLD_MS <= UINT16_MAX &&
                     SAFETY_BUMPER_HOLD_MS <= UINT16_MAX,
                 "debounce times fit a u16");

static const deb_rule_t *sensor_rule(const safety_sensor_t *ss)
{
    SB_STATIC_ASSERT(SAFETY_SF_CLIFF == 4u && RULE_CLIFF == RULE_BUMPER + 1u, "cliff bit picks the row");
    return &k_rule[RULE_BUMPER + ((ss->flags & SAFETY_SF_CLIFF) >> 2)];
}

/* cand_n saturates at UINT8_MAX: every count a rule needs stays reachable. */
SB_STATIC_ASSERT(SAFETY_CLIFF_RELEASE_READINGS < UINT8_MAX, "cand_n is a u8");
SB_STATIC_ASSERT(SB_SAFETY_SENSORS_MAX <= UINT8_MAX, "n_slots is a u8");
/* A blinded cliff asserts on its first reading, so SAFETY_SF_INVALID implies
 * debounced-on and deb.t_ms is free to hold the invalid-since time. */
SB_STATIC_ASSERT(SAFETY_CLIFF_ASSERT_MS == 0u, "cliff invalid time shares deb.t_ms");

#define SF_STATE (SAFETY_SF_INVALID | SAFETY_SF_FAULT | SAFETY_SF_STUCK)

/* Bit line of bits; a line beyond the 32 an input word holds reads
 * inactive. (The callers pass fitted lines only, a valid sensor slot or an
 * input update_input() found fitted; the check keeps a shift by 32 or more,
 * undefined behaviour, out of reach whatever they pass.) */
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

/* One reading. Returns true on a debounced assertion. A reading equal to
 * the debounced state cancels a running candidate, so a change needs a
 * stable run of the required length (SI-2). */
static bool deb_step(safety_deb_t *d, const deb_rule_t *r, bool active, uint32_t now_ms)
{
    bool on = (d->st & SAFETY_DEB_ON) != 0u;
    if (active == on) {
        d->st &= (uint8_t)~SAFETY_DEB_CAND;
        return false;
    }
    if ((d->st & SAFETY_DEB_CAND) == 0u) {
        d->st |= SAFETY_DEB_CAND;
        d->cand_ms = now_ms;
        d->cand_n = 0;
    }
    if (d->cand_n != UINT8_MAX) {
        d->cand_n++;
    }
    if (active) {
        if (!sb_elapsed(now_ms, d->cand_ms, r->assert_ms)) {
            return false;
        }
        d->st = SAFETY_DEB_ON; /* candidate and hold end */
        d->t_ms = d->cand_ms;
        return true;
    }
    if (sb_elapsed(now_ms, d->cand_ms, r->release_ms) && d->cand_n >= r->release_readings) {
        d->st = SAFETY_DEB_HOLD;
        d->t_ms = now_ms;
    }
    return false;
}

/* SI-7: ends a finished hold here, so safety_restrict() (const, and maybe
 * called rarely) never meets a hold older than the u32 wrap. */
static void deb_hold_tick(safety_deb_t *d, uint32_t hold_ms, uint32_t now_ms)
{
    if ((d->st & SAFETY_DEB_HOLD) != 0u && sb_elapsed(now_ms, d->t_ms, hold_ms)) {
        d->st &= (uint8_t)~SAFETY_DEB_HOLD;
    }
}

/* One reading of a line under rule r, then the SI-7 hold bookkeeping.
 * A line that cannot measure is active under a blind_is_active rule (a
 * cliff reads a drop); otherwise it gives no information: the state holds
 * and any change starts over on valid readings. Returns true on a
 * debounced assertion. */
static bool deb_line(safety_deb_t *d, const deb_rule_t *r, bool active, bool invalid,
                     uint32_t now_ms)
{
    bool asserted = false;
    if (invalid && !r->blind_is_active) {
        d->st &= (uint8_t)~SAFETY_DEB_CAND;
    } else {
        asserted = deb_step(d, r, active || invalid, now_ms);
    }
    deb_hold_tick(d, r->hold_ms, now_ms);
    return asserted;
}

static bool deb_on(const safety_deb_t *d)
{
    return (d->st & SAFETY_DEB_ON) != 0u;
}

static bool deb_inhibits(const safety_deb_t *d, uint32_t hold_ms, uint32_t now_ms)
{
    return deb_on(d) ||
           ((d->st & SAFETY_DEB_HOLD) != 0u && !sb_elapsed(now_ms, d->t_ms, hold_ms));
}

/* FORWARD, BACKWARD and BOTH are their own masks. */
SB_STATIC_ASSERT(SAFETY_BLOCKS_FORWARD == MOTION_INHIBIT_FORWARD &&
                     SAFETY_BLOCKS_BACKWARD == MOTION_INHIBIT_BACKWARD &&
                     SAFETY_BLOCKS_BOTH == (MOTION_INHIBIT_FORWARD | MOTION_INHIBIT_BACKWARD),
                 "blocks values are inhibit masks");

static uint8_t block_mask_of(const settings_safety_t *c)
{
    if (c->blocks == (uint8_t)SAFETY_BLOCKS_AUTO) {
        return c->x_mm >= 0 ? MOTION_INHIBIT_FORWARD : MOTION_INHIBIT_BACKWARD; /* SI-4 */
    }
    /* an unknown value fails safe: both */
    return c->blocks <= (uint8_t)SAFETY_BLOCKS_BOTH ? c->blocks : (uint8_t)SAFETY_BLOCKS_BOTH;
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
    uint8_t cliff = c->kind == (uint8_t)SAFETY_KIND_CLIFF ? SAFETY_SF_CLIFF : 0u;
    if ((ss->flags & SAFETY_SF_VALID) == 0u || ss->id != c->id ||
        (ss->flags & SAFETY_SF_CLIFF) != cliff || ss->input != c->input) {
        memset(ss, 0, sizeof(*ss));
        ss->id = c->id;
        ss->input = c->input;
    }
    ss->flags = (uint8_t)((ss->flags & SF_STATE) | SAFETY_SF_VALID | cliff |
                          (c->ignored ? SAFETY_SF_IGNORED : 0u));
    ss->block_mask = block_mask_of(c);
}

void safety_configure(safety_t *s, const settings_t *cfg)
{
    SB_ASSERT(s != NULL && cfg != NULL);
    uint32_t lines = 0;
    uint32_t ignored_cliffs = 0;
    uint8_t n = 0;
    /* Bounded by the array, whatever safety_num says. */
    for (unsigned i = 0; i < SB_SAFETY_SENSORS_MAX; i++) {
        safety_sensor_t *ss = &s->sensors[i];
        refresh_sensor(ss, &cfg->safety[i], i < (unsigned)cfg->safety_num);
        if ((ss->flags & SAFETY_SF_VALID) != 0u) {
            lines |= 1u << ss->input;
            n = (uint8_t)(i + 1u);
            if ((ss->flags & (SAFETY_SF_CLIFF | SAFETY_SF_IGNORED)) ==
                (SAFETY_SF_CLIFF | SAFETY_SF_IGNORED)) {
                ignored_cliffs |= 1u << ss->id;
            }
        }
    }
    s->n_slots = n;
    s->ignored_cliff_ids = ignored_cliffs;
    const uint8_t line[SAFETY_INPUT_COUNT] = {cfg->estop_input, cfg->brake_input,
                                              cfg->wheel_drop_input[0], cfg->wheel_drop_input[1]};
    for (unsigned k = 0; k < (unsigned)SAFETY_INPUT_COUNT; k++) {
        s->input_line[k] = line[k];
        if (line[k] >= SAFETY_LINES) { /* SETTINGS_NO_INPUT or out of range: not fitted */
            memset(&s->input[k], 0, sizeof(s->input[k]));
        } else {
            lines |= 1u << line[k];
        }
    }
    s->lines = lines;
    /* busy stays: this only ever clears state, so a quiet module stays quiet. */
}

void safety_init(safety_t *s, const settings_t *cfg)
{
    SB_ASSERT(s != NULL && cfg != NULL);
    memset(s, 0, sizeof(*s));
    safety_configure(s, cfg);
}

/* Returns the sensor's state bits that keep the module busy. */
static uint8_t update_sensor(safety_sensor_t *ss, const safety_in_t *in)
{
    bool invalid = !in->sensor_board_ok || line_bit(in->invalid, ss->input);
    /* SI-12: a cliff that cannot measure counts as a drop. */
    if (deb_line(&ss->deb, sensor_rule(ss), line_bit(in->active, ss->input), invalid,
                 in->now_ms)) {
        count(&ss->assertions, &ss->last_ms, in->now_ms);
    }

    if ((ss->flags & SAFETY_SF_CLIFF) != 0u) {
        if (!invalid) {
            ss->flags &= (uint8_t)~(SAFETY_SF_INVALID | SAFETY_SF_FAULT);
        } else if ((ss->flags & SAFETY_SF_INVALID) == 0u) {
            ss->flags |= SAFETY_SF_INVALID;
            ss->deb.t_ms = in->now_ms; /* deb is on (drop reading above) */
        } else if (sb_elapsed(in->now_ms, ss->deb.t_ms, SAFETY_CLIFF_FAULT_MS)) {
            ss->flags |= SAFETY_SF_FAULT; /* latched while invalid: survives the u32 wrap */
        }
    } else {
        if (!deb_on(&ss->deb)) {
            ss->flags &= (uint8_t)~SAFETY_SF_STUCK;
        } else if (sb_elapsed(in->now_ms, ss->deb.t_ms, SAFETY_BUMPER_STUCK_MS)) {
            ss->flags |= SAFETY_SF_STUCK;
        }
    }
    return (uint8_t)(ss->deb.st | (ss->flags & SF_STATE));
}

/* Returns the input's debounce bits that keep the module busy. */
static uint8_t update_input(safety_t *s, safety_input_t which, const safety_in_t *in)
{
    uint8_t line = s->input_line[which];
    safety_deb_t *d = &s->input[which];
    if (line >= SAFETY_LINES) {
        return 0u; /* not fitted: held at zero by safety_configure() */
    }
    if (deb_line(d, &k_rule[which], line_bit(in->active, line), line_bit(in->invalid, line),
                 in->now_ms)) {
        count(&s->input_assertions[which], &s->input_last_ms[which], in->now_ms);
    }
    return d->st;
}

void safety_sample(safety_t *s, const safety_in_t *in)
{
    SB_ASSERT(s != NULL && in != NULL);
    s->board_down = !in->sensor_board_ok;
    s->started = true;
    /* A quiet sample of a quiet module changes nothing: every debounce
     * reads its own state, no hold runs, no sensor flag is set. */
    uint32_t touched = (in->active | in->invalid) & s->lines;
    if (!s->busy && touched == 0u && in->sensor_board_ok) {
        return;
    }
    uint8_t busy = 0;
    for (unsigned i = 0; i < s->n_slots; i++) {
        safety_sensor_t *ss = &s->sensors[i];
        if ((ss->flags & SAFETY_SF_VALID) == 0u) {
            continue;
        }
        if (ss->deb.st == 0u && (ss->flags & SF_STATE) == 0u && in->sensor_board_ok &&
            ((touched >> ss->input) & 1u) == 0u) {
            continue; /* quiet sensor, quiet reading */
        }
        busy |= update_sensor(ss, in);
    }
    for (unsigned k = 0; k < (unsigned)SAFETY_INPUT_COUNT; k++) {
        busy |= update_input(s, (safety_input_t)k, in);
    }
    s->busy = busy != 0u;
    /* SI-10/SI-11: any debounced e-stop or brake assertion needs a new
     * restart, and a zero command seen before the release does not count. */
    if (deb_on(&s->input[SAFETY_INPUT_ESTOP]) || deb_on(&s->input[SAFETY_INPUT_BRAKE])) {
        s->need_rearm = true;
    }
}

void safety_update(safety_t *s, const settings_t *cfg, const safety_in_t *in)
{
    SB_ASSERT(s != NULL && cfg != NULL && in != NULL);
    safety_configure(s, cfg);
    safety_sample(s, in);
}

uint32_t safety_bumper_bitmap(const safety_t *s)
{
    uint32_t bits = UINT32_MAX;
    for (unsigned i = 0; i < s->n_slots; i++) {
        const safety_sensor_t *ss = &s->sensors[i];
        if ((ss->flags & (SAFETY_SF_VALID | SAFETY_SF_IGNORED)) == SAFETY_SF_VALID &&
            deb_on(&ss->deb)) {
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
    if (s->busy) { /* else no debounce is on or holding */
        for (unsigned i = 0; i < s->n_slots; i++) {
            const safety_sensor_t *ss = &s->sensors[i];
            if ((ss->flags & (SAFETY_SF_VALID | SAFETY_SF_IGNORED)) != SAFETY_SF_VALID) {
                continue;
            }
            if (deb_inhibits(&ss->deb, sensor_rule(ss)->hold_ms, now_ms)) {
                mask |= ss->block_mask;
            }
        }
        for (unsigned w = SAFETY_INPUT_WHEEL_DROP_LEFT; w <= SAFETY_INPUT_WHEEL_DROP_RIGHT; w++) {
            if (deb_inhibits(&s->input[w], k_rule[w].hold_ms, now_ms)) {
                mask |= (uint8_t)(MOTION_INHIBIT_FORWARD | MOTION_INHIBIT_BACKWARD); /* SI-9 */
            }
        }
    }
    if (safety_estop(s) || safety_brake(s) || s->need_rearm) {
        mask |= MOTION_DISABLE;
    }
    return mask;
}

/* SI-10 item 2: the event counts only once both inputs are debounced-
 * released (item 1, "after release (500 ms)"); calls come in time order from
 * the loop, so the state at the call decides. */
static void rearm_event(safety_t *s, uint32_t now_ms)
{
    if (!s->need_rearm || safety_estop(s) || safety_brake(s)) {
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
    return deb_on(&s->input[SAFETY_INPUT_WHEEL_DROP_LEFT]) ||
           deb_on(&s->input[SAFETY_INPUT_WHEEL_DROP_RIGHT]);
}

bool safety_estop(const safety_t *s)
{
    return deb_on(&s->input[SAFETY_INPUT_ESTOP]);
}

bool safety_brake(const safety_t *s)
{
    return deb_on(&s->input[SAFETY_INPUT_BRAKE]);
}

bool safety_bumper_stuck(const safety_t *s, uint8_t id, uint32_t now_ms)
{
    if (!s->busy) {
        return false; /* no debounce is on */
    }
    for (unsigned i = 0; i < s->n_slots; i++) {
        const safety_sensor_t *ss = &s->sensors[i];
        if ((ss->flags & (SAFETY_SF_VALID | SAFETY_SF_IGNORED | SAFETY_SF_CLIFF)) !=
                SAFETY_SF_VALID ||
            ss->id != id || !deb_on(&ss->deb)) {
            continue;
        }
        if ((ss->flags & SAFETY_SF_STUCK) != 0u ||
            sb_elapsed(now_ms, ss->deb.t_ms, SAFETY_BUMPER_STUCK_MS)) {
            return true;
        }
    }
    return false;
}

bool safety_cliff_fault(const safety_t *s, uint8_t id, uint32_t now_ms, hc_level_t *level)
{
    hc_level_t lvl = HC_LEVEL_NONE;
    /* Not busy: no cliff is invalid or faulted, only the overrides count. */
    unsigned n = s->n_slots;
    if (!s->busy) {
        n = 0;
        if (id < SAFETY_IDS_MAX && ((s->ignored_cliff_ids >> id) & 1u) != 0u) {
            lvl = HC_LEVEL_WARN;
        }
    }
    for (unsigned i = 0; i < n; i++) {
        const safety_sensor_t *ss = &s->sensors[i];
        if ((ss->flags & (SAFETY_SF_VALID | SAFETY_SF_CLIFF)) !=
                (SAFETY_SF_VALID | SAFETY_SF_CLIFF) ||
            ss->id != id) {
            continue;
        }
        if ((ss->flags & SAFETY_SF_IGNORED) != 0u) {
            if (lvl == HC_LEVEL_NONE) {
                lvl = HC_LEVEL_WARN; /* SI-12: the override stays visible */
            }
        } else if ((ss->flags & SAFETY_SF_FAULT) != 0u ||
                   ((ss->flags & SAFETY_SF_INVALID) != 0u &&
                    sb_elapsed(now_ms, ss->deb.t_ms, SAFETY_CLIFF_FAULT_MS))) {
            lvl = HC_LEVEL_ERROR;
        }
    }
    if (level != NULL) {
        *level = lvl;
    }
    return lvl != HC_LEVEL_NONE;
}

safety_health_t safety_slot_health(const safety_t *s, unsigned i, uint32_t now_ms)
{
    safety_health_t r = {SAFETY_IDS_MAX, false, (uint8_t)HC_LEVEL_NONE};
    if (i >= s->n_slots) {
        return r;
    }
    const safety_sensor_t *ss = &s->sensors[i];
    uint8_t f = ss->flags;
    if ((f & SAFETY_SF_VALID) == 0u) {
        return r;
    }
    r.id = ss->id;
    r.cliff = (f & SAFETY_SF_CLIFF) != 0u;
    /* (Not busy: no debounce on and no sensor flag set, so both answers
     * below come out as in safety_bumper_stuck() / safety_cliff_fault().) */
    if (r.cliff) {
        if ((f & SAFETY_SF_IGNORED) != 0u) {
            r.level = (uint8_t)HC_LEVEL_WARN; /* SI-12: the override stays visible */
        } else if ((f & SAFETY_SF_FAULT) != 0u ||
                   ((f & SAFETY_SF_INVALID) != 0u &&
                    sb_elapsed(now_ms, ss->deb.t_ms, SAFETY_CLIFF_FAULT_MS))) {
            r.level = (uint8_t)HC_LEVEL_ERROR;
        }
    } else if ((f & SAFETY_SF_IGNORED) == 0u && deb_on(&ss->deb) &&
               ((f & SAFETY_SF_STUCK) != 0u ||
                sb_elapsed(now_ms, ss->deb.t_ms, SAFETY_BUMPER_STUCK_MS))) {
        r.level = (uint8_t)HC_LEVEL_WARN;
    }
    return r;
}

bool safety_quiet(const safety_t *s)
{
    return !s->busy && s->ignored_cliff_ids == 0u;
}

bool safety_sensor_board_down(const safety_t *s)
{
    return s->board_down;
}

uint32_t safety_assertions(const safety_t *s, uint8_t id, uint32_t *last_ms)
{
    uint32_t n = 0;
    uint32_t t = 0;
    /* Ids are unique (CF-2): the counters of the one slot holding it. */
    for (unsigned i = 0; i < s->n_slots; i++) {
        const safety_sensor_t *ss = &s->sensors[i];
        if ((ss->flags & SAFETY_SF_VALID) != 0u && ss->id == id) {
            n = ss->assertions;
            t = ss->last_ms;
            break;
        }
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
