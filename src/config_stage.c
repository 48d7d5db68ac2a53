/* SPDX-License-Identifier: MIT */
/* The service staging (a journal of numeric edits, the staged model text
 * and blob) and the reads of a configuration through a view. */
#include "slambase/config_stage.h"

#include "slambase/config_keys.h"

#include "proto/cursor.h"

#include <stddef.h>
#include <string.h>

void config_stage_init(config_staging_t *st, const settings_t *base)
{
    st->base = base;
    st->n = 0;
    st->model_set = false;
    st->blob_set = false;
    st->locked = false;
    st->blob_len = 0;
}

/* ---- the journal: CONFIG_EDIT_BYTES per entry at the end of the store,
 * entry 0 last ---- */

static const uint8_t *edit_at(const config_staging_t *st, unsigned i)
{
    return &st->u.store[CONFIG_STAGE_BYTES - (i + 1u) * CONFIG_EDIT_BYTES];
}

static uint8_t *edit_mut(config_staging_t *st, unsigned i)
{
    return &st->u.store[CONFIG_STAGE_BYTES - (i + 1u) * CONFIG_EDIT_BYTES];
}

static uint32_t edit_val(const uint8_t *e)
{
    return (uint32_t)e[2] | ((uint32_t)e[3] << 8) | ((uint32_t)e[4] << 16) | ((uint32_t)e[5] << 24);
}

static void edit_set_val(uint8_t *e, uint32_t v)
{
    e[2] = (uint8_t)v;
    e[3] = (uint8_t)(v >> 8);
    e[4] = (uint8_t)(v >> 16);
    e[5] = (uint8_t)(v >> 24);
}

/* Bytes of the store the staged blob occupies. */
static size_t stage_blob_bytes(const config_staging_t *st)
{
    return st->blob_set ? st->blob_len : 0u;
}

static int edit_find(const config_staging_t *st, unsigned ki, unsigned e)
{
    for (unsigned i = 0; i < st->n; i++) {
        const uint8_t *p = edit_at(st, i);
        if (p[0] == ki && p[1] == e) {
            return (int)i;
        }
    }
    return -1;
}

/* ---- reads through a view ---- */

uint32_t config_view_raw(const config_view_t *v, unsigned ki, unsigned e)
{
    if (v->st != NULL) {
        int i = edit_find(v->st, ki, e);
        if (i >= 0) {
            return edit_val(edit_at(v->st, (unsigned)i));
        }
    }
    return config_field_get(v->s, config_key_at(ki), e);
}

const char *config_view_model(const config_view_t *v)
{
    return v->st != NULL && v->st->model_set ? v->st->model : v->s->model;
}

const uint8_t *config_view_blob(const config_view_t *v, uint16_t *len)
{
    if (v->st != NULL && v->st->blob_set) {
        *len = v->st->blob_len;
        return v->st->u.store;
    }
    *len = v->s->blob_len;
    return settings_blob(v->s);
}

unsigned config_view_used(const config_view_t *v, unsigned ki)
{
    const config_key_t *k = config_key_at(ki);
    if (k->count_key < 0) {
        return k->count;
    }
    uint32_t n = config_view_raw(v, (unsigned)k->count_key, 0);
    return n > k->count ? k->count : (unsigned)n;
}

bool config_view_item(const config_view_t *v, size_t idx, uint16_t *id, unsigned *elem)
{
    size_t pos = 0;
    for (unsigned ki = 0; ki < CONFIG_KEY_COUNT; ki++) {
        unsigned n = config_view_used(v, ki);
        if (idx < pos + n) {
            *id = config_key_at(ki)->id;
            *elem = (unsigned)(idx - pos);
            return true;
        }
        pos += n;
    }
    return false;
}

sb_err_t config_view_value(const config_view_t *v, uint16_t id, unsigned elem, size_t off,
                           uint8_t *out, size_t cap, size_t *n, size_t *total)
{
    const config_key_t *k = config_key_by_id(id);
    if (k == NULL || elem >= k->count) {
        return SB_ERR_NOTFOUND;
    }
    uint8_t num[4];
    const uint8_t *p = num;
    size_t len = sizeof(num);
    if (k->type == CFG_T_TEXT) {
        p = (const uint8_t *)config_view_model(v);
        len = config_text_len(config_view_model(v), 11u);
    } else if (k->type == CFG_T_BLOB) {
        uint16_t bl;
        p = config_view_blob(v, &bl);
        len = p != NULL ? bl : 0u;
    } else {
        uint32_t raw = config_view_raw(v, config_key_index(k), elem);
        for (unsigned i = 0; i < 4u; i++) {
            num[i] = (uint8_t)(raw >> (8u * i));
        }
    }
    *total = len;
    size_t start = off < len ? off : len;
    *n = SB_MIN(len - start, cap);
    if (*n > 0u) {
        memcpy(out, &p[start], *n);
    }
    return SB_OK;
}

/* ---- edits ---- */

static sb_err_t why_fail(uint8_t *why, uint8_t reason, sb_err_t rc)
{
    *why = reason;
    return rc;
}

/* The blob: replaced by val, or val appended to the staged (or base) blob. */
static sb_err_t stage_blob(config_staging_t *st, const uint8_t *val, size_t n, bool append,
                           uint8_t *why)
{
    config_view_t v = config_view_staged(st);
    uint16_t have = 0;
    const uint8_t *cur = config_view_blob(&v, &have);
    if (!append || cur == NULL) {
        have = 0;
    }
    if (have + n < 1u || have + n > FRAME_ANS_BODY_MAX) {
        return why_fail(why, CONFIG_WHY_BLOB_LEN, SB_ERR_RANGE);
    }
    if (have + n + (size_t)st->n * CONFIG_EDIT_BYTES > CONFIG_STAGE_BYTES) {
        return why_fail(why, CONFIG_WHY_FULL, SB_ERR_FULL);
    }
    if (have > 0u && cur != st->u.store) {
        memcpy(st->u.store, cur, have);
    }
    memcpy(&st->u.store[have], val, n);
    st->blob_len = (uint16_t)(have + n);
    st->blob_set = true;
    return SB_OK;
}

/* A numeric value (raw, range-checked) for element elem of key ki. */
static sb_err_t stage_number(config_staging_t *st, unsigned ki, unsigned elem, uint32_t raw,
                             uint8_t *why)
{
    int i = edit_find(st, ki, elem);
    if (raw == config_field_get(st->base, config_key_at(ki), elem)) {
        if (i >= 0) { /* back to the base value: the last edit takes its place */
            st->n--;
            memmove(edit_mut(st, (unsigned)i), edit_at(st, st->n), CONFIG_EDIT_BYTES);
        }
        return SB_OK;
    }
    if (i < 0) {
        if (stage_blob_bytes(st) + ((size_t)st->n + 1u) * CONFIG_EDIT_BYTES > CONFIG_STAGE_BYTES) {
            return why_fail(why, CONFIG_WHY_FULL, SB_ERR_FULL);
        }
        i = st->n++;
        uint8_t *e = edit_mut(st, (unsigned)i);
        e[0] = (uint8_t)ki;
        e[1] = (uint8_t)elem;
    }
    edit_set_val(edit_mut(st, (unsigned)i), raw);
    return SB_OK;
}

sb_err_t config_stage_put(config_staging_t *st, uint16_t id, unsigned elem, const uint8_t *val,
                          size_t n, bool append, uint8_t *why)
{
    if (st->locked) {
        return why_fail(why, CONFIG_WHY_LOCKED, SB_ERR_STATE);
    }
    const config_key_t *k = config_key_by_id(id);
    if (k == NULL || elem >= k->count) {
        return why_fail(why, CONFIG_WHY_UNKNOWN_KEY, SB_ERR_NOTFOUND);
    }
    if (append && k->type != CFG_T_BLOB) {
        return why_fail(why, CONFIG_WHY_APPEND, SB_ERR_RANGE);
    }
    if (k->type == CFG_T_TEXT) {
        uint8_t bad = config_text_check(k, (const char *)val, n);
        if (bad != CONFIG_WHY_NONE) {
            return why_fail(why, bad, SB_ERR_RANGE);
        }
        memset(st->model, 0, sizeof(st->model));
        memcpy(st->model, val, n);
        st->model_set = true;
        return SB_OK;
    }
    if (k->type == CFG_T_BLOB) {
        return stage_blob(st, val, n, append, why);
    }
    if (n != 4u) {
        return why_fail(why, CONFIG_WHY_NUMBER_LEN, SB_ERR_LENGTH);
    }
    uint32_t raw = sb_get_le32(val);
    if (!config_value_in_range(k, raw)) {
        return why_fail(why, CONFIG_WHY_RANGE, SB_ERR_RANGE);
    }
    return stage_number(st, config_key_index(k), elem, raw, why);
}
