/* SPDX-License-Identifier: MIT */
#include "slambase/health.h"

#include <stddef.h>
#include <string.h>

/* The texts as one block of char arrays (no padding between them): the
 * text of entry k follows the k-th NUL, so a row needs no offset. */
#define CAT_TEXT(name, comp, kind, lvl, latched, inst, text) char name[sizeof(text)];
typedef struct {
    HEALTH_CATALOGUE(CAT_TEXT)
} cat_texts_t;
#undef CAT_TEXT
#define CAT_TEXT(name, comp, kind, lvl, latched, inst, text) text,
static const cat_texts_t k_cat_texts = {HEALTH_CATALOGUE(CAT_TEXT)};
#undef CAT_TEXT

/* Slot of each latched entry in latch_end_ms: LATCH_<name> is the number of
 * latched entries up to and including <name>, minus one. */
#define CAT_LATCH(name, comp, kind, lvl, latched, inst, text) \
    LATCH_AT_##name, LATCH_##name = LATCH_AT_##name - 1 + ((latched) ? 1 : 0),
enum { HEALTH_CATALOGUE(CAT_LATCH) LATCH_TOTAL };
#undef CAT_LATCH
SB_STATIC_ASSERT((int)LATCH_TOTAL == (int)HEALTH_LATCHED_COUNT, "one slot per latched entry");

typedef struct {
    uint8_t component;
    uint8_t kind;
    uint8_t level;
    uint8_t latch; /* 0: level-triggered; else latched, latch_end_ms[latch - 1] */
    uint8_t instances;
} cat_row_t;

#define CAT_ROW(name, comp, kind, lvl, latched, inst, text) \
    {comp, kind, lvl, (uint8_t)((latched) ? LATCH_##name + 1 : 0), inst},
static const cat_row_t k_cat[HEALTH_CATALOGUE_COUNT] = {HEALTH_CATALOGUE(CAT_ROW)};
#undef CAT_ROW
SB_STATIC_ASSERT(HEALTH_LATCHED_COUNT < UINT8_MAX, "latch slots fit a u8");

/* The bit fields of health_cond_t and the tracked_cats mask. */
SB_STATIC_ASSERT(HEALTH_CATALOGUE_COUNT <= 32, "cat fits 5 bits and tracked_cats");
#define CAT_INST_CHECK(name, comp, kind, lvl, latched, inst, text) \
    SB_STATIC_ASSERT((inst) <= 32u, "instance fits 5 bits: " #name);
HEALTH_CATALOGUE(CAT_INST_CHECK)
#undef CAT_INST_CHECK
SB_STATIC_ASSERT(HC_LEVEL_FATAL <= 7, "level fits 3 bits");
#define CAT_LATCH_CHECK(name, comp, kind, lvl, latched, inst, text) \
    SB_STATIC_ASSERT(!(latched) || (inst) == 1u, "a latched entry has one instance: " #name);
HEALTH_CATALOGUE(CAT_LATCH_CHECK)
#undef CAT_LATCH_CHECK

/* HE-11: a message that would not fit is a build error. */
#define CAT_LEN_CHECK(name, comp, kind, lvl, latched, inst, text) \
    SB_STATIC_ASSERT(sizeof(text) <= MSG_HEALTH_MSG_LEN, "health text too long: " #name);
HEALTH_CATALOGUE(CAT_LEN_CHECK)
#undef CAT_LEN_CHECK
/* A multi-instance text has one placeholder: '*' (Left/Right, +4
 * characters) or '#' (the instance, two characters at most: +1), and fits with
 * it (health_message() does not bound the expansion itself; HE-11's test
 * prints every entry at every instance). A single-instance text has none. */
#define CAT_SUBST_CHECK(name, comp, kind, lvl, latched, inst, text) \
    SB_STATIC_ASSERT((inst) == 1u || sizeof(text) + 4u <= MSG_HEALTH_MSG_LEN, \
                     "health text too long with its instance: " #name);
HEALTH_CATALOGUE(CAT_SUBST_CHECK)
#undef CAT_SUBST_CHECK

void health_init(health_t *h, uint32_t latch_expiry_s, bool fatal_level_3)
{
    memset(h, 0, sizeof(*h));
    health_init_zeroed(h, latch_expiry_s, fatal_level_3);
}

static uint32_t cat_id(uint8_t cat, uint8_t instance)
{
    return hc_make_id(k_cat[cat].component, k_cat[cat].kind, instance);
}

uint32_t health_code(const health_t *h, health_cond_id_t cat, uint8_t instance, hc_level_t level)
{
    return hc_make(hc_level_byte(level, h->fatal_level_3), cat_id((uint8_t)cat, instance));
}

static health_cond_t *find(health_t *h, uint8_t cat, uint8_t instance)
{
    if ((h->tracked_cats & (1u << cat)) == 0u) {
        return NULL; /* the usual report: a condition never raised */
    }
    health_cond_t *end = &h->conds[h->n_conds];
    for (health_cond_t *c = h->conds; c < end; c++) {
        if (c->cat == cat && c->instance == instance) {
            return c;
        }
    }
    return NULL;
}

#if SB_HEALTH_CONDS_MAX > SB_HEALTH_LIST_MAX
/* A slot for a new condition of level lvl when the table is full: a slot
 * holding nothing, else an unlisted condition of lower level whose level
 * another tracked condition still carries (so health_flag keeps it), else
 * any unlisted condition of lower level. It retries at its next report. */
static health_cond_t *reclaim(health_t *h, uint8_t lvl)
{
    uint8_t carried[8] = {0}; /* conditions per level that health_flag counts */
    health_cond_t *end = &h->conds[h->n_conds];
    for (health_cond_t *c = h->conds; c < end; c++) {
        if (!c->listed && !c->cause && !c->raised) {
            return c;
        }
        if (c->cause || c->listed) {
            carried[c->level]++;
        }
    }
    health_cond_t *any = NULL;
    for (health_cond_t *c = h->conds; c < end; c++) {
        if (c->listed || c->level >= lvl) {
            continue;
        }
        any = c;
        if (carried[c->level] > (c->cause ? 1u : 0u)) {
            return c; /* another condition carries its level */
        }
    }
    return any;
}
#endif

/* A new condition (cat, instance), not tracked yet, of level lvl. */
static health_cond_t *add(health_t *h, uint8_t cat, uint8_t instance, uint8_t lvl)
{
    health_cond_t *c;
    if (h->n_conds >= SB_HEALTH_CONDS_MAX) {
#if SB_HEALTH_CONDS_MAX > SB_HEALTH_LIST_MAX
        c = reclaim(h, lvl);
#else
        /* A table no larger than the list: the firmware of such a build
         * raises fewer distinct conditions than it holds (sb_config.h,
         * unit.capacity), so this is never reached there. */
        (void)lvl;
        c = NULL;
#endif
        if (c == NULL) {
            h->overflows++;
            return NULL;
        }
    } else {
        c = &h->conds[h->n_conds++];
    }
    *c = (health_cond_t){0}; /* (not memset: -ffreestanding makes that a call) */
    c->cat = (uint8_t)(cat & 0x1Fu);
    c->instance = (uint8_t)(instance & 0x1Fu);
    h->tracked_cats |= 1u << cat; /* never cleared: a stale bit only costs a scan */
    return c;
}

uint8_t health_listed_count(const health_t *h)
{
    return h->n_listed;
}

/* Takes c off the list; the entries after it move up (order kept). */
static void unlist(health_t *h, health_cond_t *c)
{
    if (!c->listed) {
        return;
    }
    c->listed = false;
    uint8_t idx = (uint8_t)(c - h->conds);
    unsigned n = h->n_listed;
    unsigned k = 0;
    for (unsigned i = 0; i < n; i++) {
        if (h->list[i] != idx) { /* a listed condition is in the list once */
            h->list[k++] = h->list[i];
        }
    }
    h->n_listed = (uint8_t)k;
}

/* HE-2: list c, evicting the newest listed entry of strictly lower level
 * when the list is full. */
static void try_list(health_t *h, health_cond_t *c)
{
#if SB_HEALTH_CONDS_MAX > SB_HEALTH_LIST_MAX
    /* (With no more conditions than list entries the list never fills
     * before c, unlisted, is in it: n_listed < n_conds <= the list's size.) */
    if (h->n_listed >= SB_HEALTH_LIST_MAX) {
        health_cond_t *victim = NULL;
        for (unsigned i = h->n_listed; i-- > 0u;) {
            health_cond_t *e = &h->conds[h->list[i]];
            if (e->level < c->level) {
                victim = e; /* the newest of them: the list is in listing order */
                break;
            }
        }
        h->overflows++;
        if (victim == NULL) {
            return;
        }
        unlist(h, victim);
    }
#endif
    c->listed = true;
    h->list[h->n_listed++] = (uint8_t)(c - h->conds);
}

static void cond_raise(health_t *h, health_cond_t *c, uint32_t now_ms)
{
    c->raised = true;
    if (c->count != UINT16_MAX) {
        c->count++;
    }
    if (c->count == 1u) {
        c->first_ms = now_ms;
    }
    c->last_ms = now_ms;
    if (c->level >= (uint8_t)HC_LEVEL_ERROR) {
        h->prompt = true;
    }
    if (!c->listed) {
        try_list(h, c); /* a listed entry keeps its position (HE-3, HE-4) */
    }
}

void health_set(health_t *h, health_cond_id_t cat, uint8_t instance, bool active,
                                 hc_level_t level, uint32_t now_ms)
{
    if ((unsigned)cat >= (unsigned)HEALTH_CATALOGUE_COUNT) {
        return;
    }
    const cat_row_t *r = &k_cat[cat];
    if (instance >= r->instances) {
        return;
    }
    health_cond_t *c = find(h, (uint8_t)cat, instance);
    uint8_t lvl = (uint8_t)(level != HC_LEVEL_NONE ? level : (hc_level_t)r->level);
    if (c == NULL) {
        if (!active) {
            return;
        }
        c = add(h, (uint8_t)cat, instance, lvl);
        if (c == NULL) {
            return;
        }
    }
    bool was = c->cause;
    c->cause = active;
    if (active) {
        c->level = (uint8_t)(lvl & 7u);
    }
    if (r->latch != 0u) {
        if (active && !was) {
            cond_raise(h, c, now_ms); /* a new occurrence */
        } else if (!active && was) {
            h->latch_end_ms[r->latch - 1u] = now_ms;
        }
        return;
    }
    if (active) {
        if (!c->raised) {
            cond_raise(h, c, now_ms);
        } else if (!c->listed) {
            try_list(h, c); /* room may have been made */
        }
    } else {
        c->raised = false;
        unlist(h, c);
    }
}

bool health_may_track(const health_t *h, health_cond_id_t cat)
{
    return (unsigned)cat < (unsigned)HEALTH_CATALOGUE_COUNT &&
           (h->tracked_cats & (1u << (unsigned)cat)) != 0u;
}

void health_tick(health_t *h, uint32_t now_ms)
{
    health_cond_t *end = &h->conds[h->n_conds];
    for (health_cond_t *c = h->conds; c < end; c++) {
        unsigned latch = k_cat[c->cat].latch;
        if (latch != 0u && c->raised && !c->cause &&
            sb_elapsed(now_ms, h->latch_end_ms[latch - 1u], h->latch_expiry_ms)) {
            c->raised = false;
            unlist(h, c);
        }
    }
}

uint8_t health_flag(const health_t *h)
{
    uint8_t flag = 0;
    const health_cond_t *end = &h->conds[h->n_conds];
    for (const health_cond_t *c = h->conds; c < end; c++) {
        if (c->listed || c->raised || c->cause) {
            flag |= c->level;
        }
    }
    return (uint8_t)(flag & 0x07u);
}

static void take_snapshot(health_t *h, uint32_t now_ms)
{
    /* Listed entries in order of listing (HE-4). */
    unsigned n = h->n_listed;
    for (unsigned i = 0; i < n; i++) {
        memcpy(&h->snap[i], &h->conds[h->list[i]], sizeof(h->snap[i]));
    }
    h->snap_count = (uint8_t)n;
    h->snap_valid = true;
    h->snap_ms = now_ms;
}

void health_get_health(health_t *h, uint32_t now_ms, msg_health_ans_t *out)
{
    take_snapshot(h, now_ms);
    out->health_flag = health_flag(h);
    out->error_count = h->snap_count;
}

sb_err_t health_get_error(health_t *h, uint8_t id, uint32_t now_ms, msg_error_ans_t *out)
{
    if (!h->snap_valid || sb_elapsed(now_ms, h->snap_ms, SB_SNAPSHOT_MAX_AGE_MS)) {
        take_snapshot(h, now_ms);
    }
    if (id >= h->snap_count) {
        return SB_ERR_RANGE;
    }
    const health_snap_entry_t *e = &h->snap[id];
    out->error_code = health_code(h, (health_cond_id_t)e->cat, e->instance, (hc_level_t)e->level);
    health_message((health_cond_id_t)e->cat, e->instance, out->message);
    return SB_OK;
}

/* The catalogue entry of code (bits 23:0), or HEALTH_CATALOGUE_COUNT. */
static unsigned cat_of(uint32_t code)
{
    unsigned i = 0;
    for (; i < (unsigned)HEALTH_CATALOGUE_COUNT; i++) {
        if (hc_component(code) == k_cat[i].component && hc_kind(code) == k_cat[i].kind &&
            hc_instance(code) < k_cat[i].instances) {
            break;
        }
    }
    return i;
}

bool health_in_catalogue(uint32_t code)
{
    return cat_of(code) < (unsigned)HEALTH_CATALOGUE_COUNT;
}

sb_err_t health_clear(health_t *h, uint32_t code, uint32_t now_ms)
{
    (void)now_ms;
    unsigned cat = cat_of(code);
    if (cat >= (unsigned)HEALTH_CATALOGUE_COUNT) {
        return SB_ERR_NOTFOUND;
    }
    /* (component, kind) names one entry, and (cat, instance) one condition. */
    health_cond_t *c = find(h, (uint8_t)cat, hc_instance(code));
    if (c != NULL) {
        /* HE-7: removed. A level-triggered cause still present is raised
         * again at the next evaluation; a latched one needs a new edge. */
        unlist(h, c);
        c->raised = false;
    }
    return SB_OK;
}

void health_message(health_cond_id_t cat, uint8_t instance, char out[MSG_HEALTH_MSG_LEN])
{
    memset(out, 0, MSG_HEALTH_MSG_LEN);
    if ((unsigned)cat >= (unsigned)HEALTH_CATALOGUE_COUNT) {
        return;
    }
    const char *t = (const char *)&k_cat_texts;
    for (unsigned k = (unsigned)cat; k > 0u; t++) {
        if (*t == '\0') {
            k--; /* past the text of one more entry (no strlen: no libc copy) */
        }
    }
    /* A placeholder grows the text by at most 4 (checked at build). */
    size_t o = 0;
    for (char ch; (ch = *t) != '\0' && o + 1u < MSG_HEALTH_MSG_LEN; t++) {
        if (ch == '*') {
            for (const char *w = instance == 0u ? "Left" : "Right"; *w != '\0'; w++) {
                out[o++] = *w;
            }
            continue;
        }
        if (ch == '#') {
            if (instance >= 10u) { /* a listed instance is < 32 */
                out[o++] = (char)('0' + instance / 10u);
            }
            ch = (char)('0' + instance % 10u);
        }
        out[o++] = ch;
    }
}

bool health_is_listed(const health_t *h, health_cond_id_t cat, uint8_t instance)
{
    for (uint8_t i = 0; i < h->n_conds; i++) {
        if (h->conds[i].cat == (uint8_t)cat && h->conds[i].instance == instance) {
            return h->conds[i].listed;
        }
    }
    return false;
}

bool health_take_prompt(health_t *h)
{
    bool p = h->prompt;
    h->prompt = false;
    return p;
}
