/* SPDX-License-Identifier: MIT */
/* Validation of a configuration (CF-2): field ranges and cross checks. */
#include "slambase/config_validate.h"

#include "slambase/config_keys.h"

#include "proto/cursor.h"

#include <stddef.h>

/* The keys of the cross checks (table indices of config_keys.h). */
enum {
    KEY_SAFETY_ID = KI_41,     /* safety.sensor.#.id */
    KEY_BAUD = KI_71,          /* link.baud */
    KEY_BATTERY_TABLE = KI_90, /* battery.table_mv.# */
    KEY_BATTERY_WARN = KI_91,  /* battery.warn_pct */
    KEY_BATTERY_ERROR = KI_92  /* battery.error_pct */
};

/* Element e of key ki within the key's range (text: length and
 * characters; blob: length). */
static bool in_range(const config_view_t *v, unsigned ki, unsigned e)
{
    const config_key_t *k = config_key_at(ki);
    if (k->type == CFG_T_TEXT) {
        const char *t = config_view_model(v);
        return config_text_check(k, t, config_text_len(t, 12u)) == CONFIG_WHY_NONE;
    }
    if (k->type == CFG_T_BLOB) {
        uint16_t len;
        return config_view_blob(v, &len) != NULL && len >= config_key_min(k) &&
               len <= config_key_max(k);
    }
    return config_value_in_range(k, config_view_raw(v, ki, e));
}


static bool baud_allowed(uint32_t b)
{
    static const uint32_t rates[] = {9600u, 19200u, 38400u, 57600u, 115200u,
                                     230400u, 256000u, 460800u, 921600u};
    for (size_t i = 0; i < SB_ARRAY_LEN(rates); i++) {
        if (rates[i] == b) {
            return true;
        }
    }
    return false;
}

/* Walks the blob's tagged tree and checks that every sensor id in it (a
 * u8 value under object key 0x19) is set in ids, the mask of the
 * configured safety.sensors ids (CF-2). Values nest at most 8 deep below
 * the root. Iterative, with the open containers' remaining item counts
 * in a small array: no recursion on the boot-time stack. Returns false on
 * a malformed tree. */
#define BLOB_DEPTH_MAX 8u
static bool blob_walk(cur_r_t *r, uint32_t ids, bool *ok)
{
    uint8_t left[BLOB_DEPTH_MAX + 1u]; /* items still to read per open container */
    uint16_t is_obj = 0;               /* bit d: open container d is an object */
    unsigned depth = 0;                /* open containers = depth of the next value */
    for (;;) {
        bool id = false;
        if (depth > BLOB_DEPTH_MAX) {
            return false;
        }
        if (depth > 0u && (((unsigned)is_obj >> (depth - 1u)) & 1u) != 0u) {
            id = cur_u8(r) == 0x19u;
        }
        uint8_t type = cur_u8(r);
        switch (type) {
        case 0x10: {
            uint8_t val = cur_u8(r);
            if (id && (val > 31u || ((ids >> val) & 1u) == 0u)) {
                *ok = false;
            }
            break;
        }
        case 0x11:
            (void)cur_u16(r);
            break;
        case 0x20:
            (void)cur_u32(r);
            break;
        case 0x30:
            cur_skip(r, cur_u8(r));
            break;
        case 0x31:
            (void)cur_u8(r);
            break;
        case 0x40:
        case 0x50: {
            /* array: n values; object: n (u8 key, value) pairs */
            uint8_t n = cur_u8(r);
            if (n != 0u && r->ok) {
                left[depth] = n;
                is_obj = (uint16_t)((is_obj & ~(1u << depth)) | ((type == 0x50u ? 1u : 0u) << depth));
                depth++;
                continue;
            }
            break;
        }
        case 0x60:
            break;
        default:
            return false;
        }
        if (!r->ok) {
            return false;
        }
        while (depth > 0u && --left[depth - 1u] == 0u) {
            depth--;
        }
        if (depth == 0u) {
            return true;
        }
    }
}

sb_err_t config_view_validate(const config_view_t *v, uint8_t *why)
{
    for (unsigned ki = 0; ki < CONFIG_KEY_COUNT; ki++) {
        unsigned n = config_view_used(v, ki);
        for (unsigned e = 0; e < n; e++) {
            if (!in_range(v, ki, e)) {
                *why = CONFIG_WHY_FIELD;
                return SB_ERR_RANGE;
            }
        }
    }
    if (!baud_allowed(config_view_raw(v, KEY_BAUD, 0))) {
        *why = CONFIG_WHY_BAUD;
        return SB_ERR_RANGE;
    }
    if (config_view_raw(v, KEY_BATTERY_ERROR, 0) >= config_view_raw(v, KEY_BATTERY_WARN, 0)) {
        *why = CONFIG_WHY_BATTERY_PCT;
        return SB_ERR_RANGE;
    }
    for (unsigned i = 0; i + 1u < 11u; i++) {
        if (config_view_raw(v, KEY_BATTERY_TABLE, i + 1u) <= config_view_raw(v, KEY_BATTERY_TABLE, i)) {
            *why = CONFIG_WHY_BATTERY_TABLE;
            return SB_ERR_RANGE;
        }
    }
    uint32_t ids = 0;
    unsigned ns = config_view_used(v, KEY_SAFETY_ID);
    for (unsigned i = 0; i < ns; i++) {
        uint32_t bit = 1u << (config_view_raw(v, KEY_SAFETY_ID, i) & 31u);
        if ((ids & bit) != 0u) {
            *why = CONFIG_WHY_SAFETY_IDS;
            return SB_ERR_RANGE;
        }
        ids |= bit;
    }
    uint16_t blen;
    const uint8_t *blob = config_view_blob(v, &blen);
    if (blob == NULL || blen == 0u || blen > FRAME_ANS_BODY_MAX) {
        *why = CONFIG_WHY_BLOB_SIZE;
        return SB_ERR_RANGE;
    }
    cur_r_t r = cur_r_init(blob, blen);
    bool ids_ok = true;
    if (!blob_walk(&r, ids, &ids_ok) || r.left != 0u) {
        *why = CONFIG_WHY_BLOB_TREE;
        return SB_ERR_RANGE;
    }
    if (!ids_ok) {
        *why = CONFIG_WHY_BLOB_IDS;
        return SB_ERR_RANGE;
    }
    *why = CONFIG_WHY_NONE;
    return SB_OK;
}

sb_err_t config_validate(const settings_t *s, const char **why)
{
    config_view_t v = config_view_of(s);
    uint8_t code = CONFIG_WHY_NONE;
    sb_err_t rc = config_view_validate(&v, &code);
    *why = rc == SB_OK ? NULL : config_why_text(code);
    return rc;
}
