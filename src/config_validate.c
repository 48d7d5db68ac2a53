/* SPDX-License-Identifier: MIT */
/* Validation of a configuration (CF-2): field ranges and cross checks. */
#include "slambase/config_validate.h"

#include "slambase/config_keys.h"

#include "proto/cursor.h"

#include <stddef.h>

/* The keys of the cross checks (table indices of config_keys.h). */
enum {
    KEY_RADIUS = KI_16,        /* geom.radius_mm */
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

/* What the blob walk finds for the cross checks of CF-2. */
typedef struct {
    uint32_t ids;             /* in: mask of the configured safety.sensors ids */
    bool ids_ok;              /* every sensor id (u8 under key 0x19) is in ids */
    bool has_robot_size;      /* a float32 under key 0x06 (robot_size, metres) */
    uint32_t robot_size_bits; /* its IEEE 754 bits */
} blob_facts_t;

#define BLOB_KEY_ROBOT_SIZE 0x06u
#define BLOB_KEY_SENSOR_ID 0x19u

/* Walks the blob's tagged tree (protocol.md §9.3) and records what the
 * cross checks need in *f. Values nest at most 8 deep below the root.
 * Iterative, with the open containers' remaining item counts in a small
 * array: no recursion on the boot-time stack. Returns false on a
 * malformed tree. */
#define BLOB_DEPTH_MAX 8u
static bool blob_walk(cur_r_t *r, blob_facts_t *f)
{
    uint8_t left[BLOB_DEPTH_MAX + 1u]; /* items still to read per open container */
    uint16_t is_obj = 0;               /* bit d: open container d is an object */
    unsigned depth = 0;                /* open containers = depth of the next value */
    for (;;) {
        int key = -1; /* the value's key id inside an object */
        if (depth > BLOB_DEPTH_MAX) {
            return false;
        }
        if (depth > 0u && (((unsigned)is_obj >> (depth - 1u)) & 1u) != 0u) {
            key = cur_u8(r);
        }
        uint8_t type = cur_u8(r);
        switch (type) {
        case 0x10: {
            uint8_t val = cur_u8(r);
            if (key == (int)BLOB_KEY_SENSOR_ID && (val > 31u || ((f->ids >> val) & 1u) == 0u)) {
                f->ids_ok = false;
            }
            break;
        }
        case 0x11:
            (void)cur_u16(r);
            break;
        case 0x20: {
            uint32_t bits = cur_u32(r);
            if (key == (int)BLOB_KEY_ROBOT_SIZE) {
                f->has_robot_size = true;
                f->robot_size_bits = bits;
            }
            break;
        }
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

/* robot_size (IEEE 754 single, metres) equals radius_mm / 1000 m within
 * 1 mm (CF-2), in integers: the value is mant x 2^exp with a 24-bit
 * mantissa, so mant x 10^6 (< 2^44) scaled by 2^exp is it in um, rounded
 * down (under 1 um off). Negative, infinite and NaN values never match. */
static bool robot_size_matches(uint32_t bits, uint32_t radius_mm)
{
    uint32_t biased = (bits >> 23) & 0xFFu;
    if ((bits >> 31) != 0u || biased == 0xFFu) {
        return false;
    }
    uint64_t size_um = 0;
    if (biased != 0u) { /* (subnormals are below 1 um: 0) */
        uint64_t mant_um = (uint64_t)((bits & 0x7FFFFFu) | 0x800000u) * 1000000u;
        int shift = (int)biased - 127 - 23;
        if (shift > 0) {
            if (shift > 16) {
                return false; /* over 2^16 km */
            }
            size_um = mant_um << (unsigned)shift;
        } else {
            size_um = -shift >= 64 ? 0u : mant_um >> (unsigned)-shift;
        }
    }
    uint64_t radius_um = (uint64_t)radius_mm * 1000u;
    uint64_t diff = size_um > radius_um ? size_um - radius_um : radius_um - size_um;
    return diff <= 1000u;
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
    blob_facts_t facts = {.ids = ids, .ids_ok = true};
    if (!blob_walk(&r, &facts) || r.left != 0u) {
        *why = CONFIG_WHY_BLOB_TREE;
        return SB_ERR_RANGE;
    }
    if (!facts.ids_ok) {
        *why = CONFIG_WHY_BLOB_IDS;
        return SB_ERR_RANGE;
    }
    /* GET_BASE_CONF and GET_BINARY_CONF agree on the footprint (§9.2) */
    if (facts.has_robot_size &&
        !robot_size_matches(facts.robot_size_bits, config_view_raw(v, KEY_RADIUS, 0))) {
        *why = CONFIG_WHY_ROBOT_SIZE;
        return SB_ERR_RANGE;
    }
    *why = CONFIG_WHY_NONE;
    return SB_OK;
}
