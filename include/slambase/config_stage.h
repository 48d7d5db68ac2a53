/* SPDX-License-Identifier: MIT */
/* The service staging and configuration views (behaviour.md §10 CF-4,
 * docs/service.md): the pending edits on top of a base configuration, and
 * reads of a configuration with or without such edits on top. Values on
 * the service link are binary (the firmware holds no key names and no
 * text parser; host tools convert, sim_host/text/config_text.h): numbers
 * as 4 bytes little-endian (raw field bits, signed fields sign-extended),
 * identity.model as its characters, binconf.blob as its bytes. */
#ifndef SLAMBASE_CONFIG_STAGE_H
#define SLAMBASE_CONFIG_STAGE_H

#include "slambase/config_schema.h"
#include "slambase/config_why.h"

/* The staging's storage (config_staging_t): the staged blob grows from its
 * start, the numeric edits (CONFIG_EDIT_BYTES each) from its end. 576 B
 * hold a 507 B blob and 11 edits, the default 310 B blob and 44 edits, or
 * 96 edits and no blob. */
#define CONFIG_STAGE_BYTES 576u
#define CONFIG_EDIT_BYTES 6u /* u8 table index, u8 element, u32 raw value (LE) */

/* The service staging: the pending edits on top of a base configuration
 * (the running one, or the built-in defaults after RESET). Numeric values
 * are kept as a journal of (key, element, raw value); a value set back to
 * the base value leaves the journal. The model text has its own copy; the
 * staged blob and the journal share one store (CONFIG_STAGE_BYTES). */
typedef struct {
    const settings_t *base;
    uint8_t n; /* journal entries in use */
    bool model_set;
    bool blob_set;
    char model[12];
    bool locked; /* SET and RESET refused (CONFIG_WHY_LOCKED) */
    uint16_t blob_len;
    union {
        uint8_t store[CONFIG_STAGE_BYTES]; /* blob from the front, edits from the back */
        /* While locked: the running settings, when no flash image of them
         * could be used (app.c, docs/configuration.md). At boot, before the
         * service starts: where the stored record is decoded. */
        settings_t settings;
    } u;
} config_staging_t;

/* Staging with no edits on top of base. */
void config_stage_init(config_staging_t *st, const settings_t *base);

/* Range-checks a value and puts it into the staging journal; append adds
 * bytes to the blob. On error *why (config_why_t) says why and nothing
 * changes; SB_ERR_FULL when the journal is full. */
SB_NODISCARD sb_err_t config_stage_put(config_staging_t *st, uint16_t id, unsigned elem,
                                       const uint8_t *val, size_t n, bool append, uint8_t *why);

/* A configuration to read: s, with the edits of st on top when st is not
 * NULL (then s is st->base). */
typedef struct {
    const settings_t *s;
    const config_staging_t *st;
} config_view_t;

static inline config_view_t config_view_of(const settings_t *s)
{
    config_view_t v = {s, NULL};
    return v;
}
static inline config_view_t config_view_staged(const config_staging_t *st)
{
    config_view_t v = {st->base, st};
    return v;
}

/* ---- reads by table index ki (a KI_<id> of config_keys.h) ---- */

/* Raw bits of numeric element e of key ki. */
uint32_t config_view_raw(const config_view_t *v, unsigned ki, unsigned e);
/* The identity.model text (12 bytes, NUL-padded). */
const char *config_view_model(const config_view_t *v);
/* The GET_BINARY_CONF blob, *len its length (NULL when there is none). */
const uint8_t *config_view_blob(const config_view_t *v, uint16_t *len);
/* Elements of key ki in use (an array with a count key uses only those). */
unsigned config_view_used(const config_view_t *v, unsigned ki);

/* ---- reads by item (the service link's CONFIG_LIST and CONFIG_GET) ---- */

/* Item idx of the enumeration of every (key, element) in table order,
 * elements beyond a count key skipped, as (record id, element); false
 * past the end. */
bool config_view_item(const config_view_t *v, size_t idx, uint16_t *id, unsigned *elem);

/* Value bytes of (id, elem) from offset off: up to cap into out, *n
 * written, *total the whole length. SB_ERR_NOTFOUND for an unknown key. */
SB_NODISCARD sb_err_t config_view_value(const config_view_t *v, uint16_t id, unsigned elem,
                                        size_t off, uint8_t *out, size_t cap, size_t *n,
                                        size_t *total);

#endif
