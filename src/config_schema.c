/* SPDX-License-Identifier: MIT */
/* The key table and its value ranges, expanded from the lists in
 * include/slambase/config_keys.h, and raw field access by key. */
#include "slambase/config_schema.h"

#include "slambase/config_keys.h"
#include "slambase/config_why.h"

#include <stddef.h>
#include <string.h>

#define R_ENUM(name, min, max) name,
enum { CONFIG_RANGES(R_ENUM) R_COUNT };
typedef struct {
    int32_t min;
    int32_t max;
} range_t;
#define R_ROW(name, min, max) {min, max},
static const range_t k_ranges[] = {CONFIG_RANGES(R_ROW)};
_Static_assert(R_COUNT <= CONFIG_KEY_RANGES_MAX, "range index fits its bits");

#define FLD(f) ((uint16_t)offsetof(settings_t, f))
#define RS(range, since) ((uint8_t)((range) | (((since) - 1u) << 6)))
#define ROW_S(id, name, type, field, range, unit, since) \
    {FLD(field), id, CFG_T_##type, 1u, 0u, -1, RS(range, since)},
#define ROW_A(id, name, type, field0, stride, count, range, unit, since, ck) \
    {FLD(field0), id, CFG_T_##type, count, (uint8_t)(stride), ck, RS(range, since)},
static const config_key_t k_keys[] = {CONFIG_KEYS(ROW_S, ROW_A)};

_Static_assert(SB_ARRAY_LEN(k_keys) == CONFIG_KEY_COUNT, "one row per key");
_Static_assert(CONFIG_KEY_COUNT < 256u, "table index fits the journal's u8");

const config_key_t *config_keys(size_t *n)
{
    *n = SB_ARRAY_LEN(k_keys);
    return k_keys;
}

const config_key_t *config_key_by_id(uint16_t id)
{
    for (size_t i = 0; i < SB_ARRAY_LEN(k_keys); i++) {
        if (k_keys[i].id == id) {
            return &k_keys[i];
        }
    }
    return NULL;
}

const config_key_t *config_key_at(unsigned ki)
{
    return &k_keys[ki];
}

unsigned config_key_index(const config_key_t *k)
{
    return (unsigned)(k - k_keys);
}

static const range_t *key_range(const config_key_t *k)
{
    return &k_ranges[k->range_since & (CONFIG_KEY_RANGES_MAX - 1u)];
}

int32_t config_key_min(const config_key_t *k)
{
    return key_range(k)->min;
}

int32_t config_key_max(const config_key_t *k)
{
    return key_range(k)->max;
}

unsigned config_key_since(const config_key_t *k)
{
    return ((unsigned)k->range_since >> 6) + 1u;
}

bool config_key_signed(const config_key_t *k)
{
    return k->type == CFG_T_S32 || config_key_min(k) < 0;
}

size_t config_key_size(const config_key_t *k)
{
    static const uint8_t k_size[] = {
        [CFG_T_U8] = 1u, [CFG_T_U16] = 2u, [CFG_T_U32] = 4u, [CFG_T_S32] = 4u, [CFG_T_BOOL] = 1u,
        [CFG_T_Q8] = 4u, [CFG_T_Q16] = 4u, [CFG_T_TEXT] = 0u, [CFG_T_BLOB] = 0u,
    };
    return k->type < SB_ARRAY_LEN(k_size) ? k_size[k->type] : 0u;
}

/* Numeric fields by size: a bool is one byte holding 0 or 1 (stored
 * values are range-checked first). */
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "config_schema.c reads and writes the low bytes of a u32: little-endian targets only"
#endif
uint32_t config_field_get(const settings_t *s, const config_key_t *k, unsigned e)
{
    const uint8_t *p = (const uint8_t *)s + k->offset + (size_t)k->stride * e;
    uint32_t v = 0;
    memcpy(&v, p, config_key_size(k)); /* the low bytes: little-endian (checked above) */
    return v;
}

void config_field_set(settings_t *s, const config_key_t *k, unsigned e, uint32_t v)
{
    uint8_t *p = (uint8_t *)s + k->offset + (size_t)k->stride * e;
    memcpy(p, &v, config_key_size(k));
}

bool config_value_in_range(const config_key_t *k, uint32_t v)
{
    if (config_key_signed(k)) {
        int32_t sv = (int32_t)v;
        return sv >= config_key_min(k) && sv <= config_key_max(k);
    }
    return v >= (uint32_t)config_key_min(k) && v <= (uint32_t)config_key_max(k);
}

uint8_t config_text_check(const config_key_t *k, const char *t, size_t n)
{
    if (n < (size_t)config_key_min(k) || n > (size_t)config_key_max(k)) {
        return CONFIG_WHY_TEXT_LEN;
    }
    for (size_t i = 0; i < n; i++) {
        if ((uint8_t)t[i] < 0x20u || (uint8_t)t[i] > 0x7Eu) {
            return CONFIG_WHY_TEXT_CHARS;
        }
    }
    return CONFIG_WHY_NONE;
}

size_t config_text_len(const char *t, size_t max)
{
    size_t len = 0;
    while (len < max && t[len] != '\0') {
        len++;
    }
    return len;
}
