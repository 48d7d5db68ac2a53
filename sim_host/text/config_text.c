/* SPDX-License-Identifier: MIT */
/* The configuration as text (host tools): names and units from the key
 * list, name lookup, and exact decimal and hex conversion of values. */
#include "config_text.h"

#include "hex_text.h"
#include "slambase/config_keys.h"

#include <stddef.h>
#include <string.h>

/* ---- names and units: the key list's host-only columns ---- */

typedef struct {
    const char *name;
    const char *unit;
} key_text_t;
#define TXT_S(id, name, type, field, range, unit, since) {name, unit},
#define TXT_A(id, name, type, field0, stride, count, range, unit, since, ck) {name, unit},
static const key_text_t k_text[] = {CONFIG_KEYS(TXT_S, TXT_A)};
_Static_assert(SB_ARRAY_LEN(k_text) == CONFIG_KEY_COUNT, "one text row per key row");

const char *config_key_name(const config_key_t *k)
{
    return k_text[config_key_index(k)].name;
}

const char *config_key_unit(const config_key_t *k)
{
    return k_text[config_key_index(k)].unit;
}

/* t[0..n) equals the NUL-terminated word w. */
static bool str_is(const char *t, size_t n, const char *w)
{
    return strlen(w) == n && memcmp(t, w, n) == 0;
}

static sb_err_t fail(const char **why, const char *reason, sb_err_t rc)
{
    *why = reason;
    return rc;
}

/* Resolves "a.b.3.c" (n characters) against "a.b.#.c"; returns the table
 * index or -1, and the element. */
static int lookup(const char *name, size_t n, unsigned *idx)
{
    for (unsigned ki = 0; ki < CONFIG_KEY_COUNT; ki++) {
        const char *p = config_key_name(config_key_at(ki));
        size_t q = 0;
        unsigned e = 0;
        bool ok = true;
        while (*p != '\0' && ok) {
            if (*p == '#') {
                unsigned digits = 0;
                while (q < n && name[q] >= '0' && name[q] <= '9' && digits < 3u) {
                    e = e * 10u + (unsigned)(name[q] - '0');
                    q++;
                    digits++;
                }
                ok = digits > 0u;
                p++;
            } else if (q < n && *p == name[q]) {
                p++;
                q++;
            } else {
                ok = false;
            }
        }
        if (ok && q == n && e < config_key_at(ki)->count) {
            *idx = e;
            return (int)ki;
        }
    }
    return -1;
}

static size_t put_u32(char *out, uint32_t v)
{
    char tmp[10];
    size_t n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    size_t o = 0;
    while (n > 0u) {
        out[o++] = tmp[--n];
    }
    return o;
}

/* Exact decimal of raw / 2^frac_bits into out (>= 30 bytes); returns the length. */
static size_t fmt_fixed(char *out, uint32_t raw, bool sgn, unsigned frac_bits)
{
    size_t o = 0;
    uint32_t mag = raw;
    if (sgn && (int32_t)raw < 0) {
        out[o++] = '-';
        mag = 0u - raw;
    }
    uint32_t mask = (1u << frac_bits) - 1u;
    o += put_u32(&out[o], mag >> frac_bits);
    uint32_t fp = mag & mask;
    if (fp != 0u) {
        out[o++] = '.';
        while (fp != 0u) {
            fp *= 10u; /* < 2^20 */
            out[o++] = (char)('0' + (fp >> frac_bits));
            fp &= mask;
        }
    }
    out[o] = '\0';
    return o;
}

/* Parses [-+]digits[.digits] (n characters) into the magnitude of
 * round(value * 2^frac_bits), ties away from zero; at most 9 fractional
 * digits count. *big on overflow of 32 bits. False if not a number. */
static bool parse_fixed(const char *t, size_t n, unsigned frac_bits, bool *neg, uint32_t *mag,
                        bool *big)
{
    size_t i = 0;
    *neg = false;
    *big = false;
    if (i < n && (t[i] == '-' || t[i] == '+')) {
        *neg = t[i] == '-';
        i++;
    }
    if (i >= n || t[i] < '0' || t[i] > '9') {
        return false;
    }
    uint32_t ip = 0;
    for (; i < n && t[i] >= '0' && t[i] <= '9'; i++) {
        uint32_t d = (uint32_t)(t[i] - '0');
        if (ip > (0xFFFFFFFFu - d) / 10u) {
            *big = true;
        } else {
            ip = ip * 10u + d;
        }
    }
    uint32_t num = 0;
    uint32_t den = 1;
    if (i < n && t[i] == '.') {
        i++;
        if (i >= n || t[i] < '0' || t[i] > '9' || frac_bits == 0u) {
            return false;
        }
        for (; i < n && t[i] >= '0' && t[i] <= '9'; i++) {
            if (den < 1000000000u) {
                num = num * 10u + (uint32_t)(t[i] - '0');
                den *= 10u;
            }
        }
    }
    if (i != n) {
        return false;
    }
    /* frac = round(num * 2^frac_bits / den), by long division (num < den <= 1e9) */
    uint32_t q = 0;
    uint32_t r = num;
    for (unsigned b = 0; b < frac_bits; b++) {
        r <<= 1;
        q <<= 1;
        if (r >= den) {
            r -= den;
            q |= 1u;
        }
    }
    if (den > 1u && r * 2u >= den) {
        q++;
    }
    if (ip > (0xFFFFFFFFu >> frac_bits)) {
        *big = true;
    }
    *mag = (ip << frac_bits) + q;
    if (*mag < q) {
        *big = true;
    }
    return true;
}

/* Numeric text -> raw field bits (sign-extended to 32 bits), range-checked
 * when check is set (else only that it fits 32 bits). NULL or the reason. */
static const char *parse_value(const config_key_t *k, const char *t, size_t n, uint32_t *raw,
                               bool check)
{
    bool neg = false;
    bool big = false;
    uint32_t mag = 0;
    if (k->type == CFG_T_BOOL && (str_is(t, n, "on") || str_is(t, n, "true") || str_is(t, n, "yes"))) {
        mag = 1u;
    } else if (k->type == CFG_T_BOOL &&
               (str_is(t, n, "off") || str_is(t, n, "false") || str_is(t, n, "no"))) {
        mag = 0u;
    } else if (n > 2u && t[0] == '0' && (t[1] == 'x' || t[1] == 'X') && k->type != CFG_T_Q8 &&
               k->type != CFG_T_Q16) {
        for (size_t i = 2; i < n; i++) {
            int h = hex_digit_value(t[i]);
            if (h < 0) {
                return "not a number";
            }
            big = big || mag > 0x0FFFFFFFu;
            mag = (mag << 4) | (uint32_t)h;
        }
    } else {
        unsigned fb = k->type == CFG_T_Q8 ? 8u : (k->type == CFG_T_Q16 ? 16u : 0u);
        if (!parse_fixed(t, n, fb, &neg, &mag, &big)) {
            return "not a number";
        }
    }
    uint32_t v;
    if (config_key_signed(k)) {
        big = big || mag > (neg ? 0x80000000u : 0x7FFFFFFFu);
        v = neg ? 0u - mag : mag;
    } else {
        big = big || (neg && mag != 0u);
        v = mag;
    }
    if (big || (check && !config_value_in_range(k, v))) {
        return "out of range";
    }
    *raw = v;
    return NULL;
}

/* Hex check for the blob: have bytes already there, n hex digits to add. */
static const char *check_hex(const char *t, size_t n, size_t have)
{
    if ((n % 2u) != 0u || have + n / 2u < 1u || have + n / 2u > FRAME_ANS_BODY_MAX) {
        return "blob must be 1..507 bytes of hex";
    }
    for (size_t i = 0; i < n; i++) {
        if (hex_digit_value(t[i]) < 0) {
            return "blob must be hex digits";
        }
    }
    return NULL;
}

static void put_hex(uint8_t *dst, const char *t, size_t n)
{
    for (size_t i = 0; i + 1u < n; i += 2u) {
        /* the digits were checked by check_hex */
        dst[i / 2u] = (uint8_t)(((unsigned)hex_digit_value(t[i]) << 4) |
                               (unsigned)hex_digit_value(t[i + 1u]));
    }
}

sb_err_t config_set_text(config_image_t *img, const char *name, const char *value,
                         const char **why)
{
    unsigned e = 0;
    const config_key_t *k = config_key_lookup(name, &e);
    if (k == NULL) {
        return fail(why, "unknown key", SB_ERR_NOTFOUND);
    }
    size_t n = strlen(value);
    const char *bad;
    if (k->type == CFG_T_TEXT) {
        uint8_t tw = config_text_check(k, value, n);
        if (tw != CONFIG_WHY_NONE) {
            return fail(why, config_why_text(tw), SB_ERR_RANGE);
        }
        memset(img->s.model, 0, sizeof(img->s.model));
        memcpy(img->s.model, value, n);
        return SB_OK;
    }
    if (k->type == CFG_T_BLOB) {
        if ((bad = check_hex(value, n, 0)) != NULL) {
            return fail(why, bad, SB_ERR_RANGE);
        }
        put_hex(img->blob, value, n);
        settings_set_blob(&img->s, img->blob, (uint16_t)(n / 2u));
        return SB_OK;
    }
    uint32_t raw = 0;
    if ((bad = parse_value(k, value, n, &raw, true)) != NULL) {
        return fail(why, bad, SB_ERR_RANGE);
    }
    config_field_set(&img->s, k, e, raw);
    return SB_OK;
}

/* ---- names and values of the service link ---- */

const config_key_t *config_key_lookup(const char *name, unsigned *elem)
{
    int ki = lookup(name, strlen(name), elem);
    return ki >= 0 ? config_key_at((unsigned)ki) : NULL;
}

void config_key_item_name(const config_key_t *k, unsigned elem, char *out, size_t cap)
{
    size_t o = 0;
    for (const char *p = config_key_name(k); *p != '\0' && o + 4u < cap; p++) {
        if (*p == '#') {
            if (elem >= 10u) {
                out[o++] = (char)('0' + elem / 10u);
            }
            out[o++] = (char)('0' + elem % 10u);
        } else {
            out[o++] = *p;
        }
    }
    out[o] = '\0';
}

sb_err_t config_value_to_text(const config_key_t *k, const uint8_t *val, size_t n, char *out,
                              size_t cap)
{
    if (k->type == CFG_T_BLOB || k->type == CFG_T_TEXT) {
        size_t need = k->type == CFG_T_BLOB ? 2u * n : n;
        if (need + 1u > cap) {
            return SB_ERR_LENGTH;
        }
        for (size_t i = 0; i < n; i++) {
            if (k->type == CFG_T_BLOB) {
                out[2u * i] = hex_digit(val[i] >> 4);
                out[2u * i + 1u] = hex_digit(val[i]);
            } else {
                out[i] = (char)val[i];
            }
        }
        out[need] = '\0';
        return SB_OK;
    }
    if (n != 4u || cap < CONFIG_TEXT_MAX) {
        return SB_ERR_LENGTH;
    }
    uint32_t raw = (uint32_t)val[0] | ((uint32_t)val[1] << 8) | ((uint32_t)val[2] << 16) |
                   ((uint32_t)val[3] << 24);
    unsigned fb = k->type == CFG_T_Q8 ? 8u : (k->type == CFG_T_Q16 ? 16u : 0u);
    (void)fmt_fixed(out, raw, config_key_signed(k), fb);
    return SB_OK;
}

sb_err_t config_value_from_text(const config_key_t *k, const char *text, uint8_t *out,
                                size_t cap, size_t *n, const char **why)
{
    size_t len = strlen(text);
    const char *bad;
    if (k->type == CFG_T_TEXT) {
        if (len > cap) {
            return fail(why, "text length out of range", SB_ERR_RANGE);
        }
        memcpy(out, text, len);
        *n = len;
        return SB_OK;
    }
    if (k->type == CFG_T_BLOB) {
        if ((bad = check_hex(text, len, 0)) != NULL || len / 2u > cap) {
            return fail(why, bad != NULL ? bad : "blob must be 1..507 bytes of hex", SB_ERR_RANGE);
        }
        put_hex(out, text, len);
        *n = len / 2u;
        return SB_OK;
    }
    uint32_t raw = 0;
    if (cap < 4u) {
        return fail(why, "no room", SB_ERR_LENGTH);
    }
    if ((bad = parse_value(k, text, len, &raw, false)) != NULL) {
        return fail(why, bad, SB_ERR_RANGE);
    }
    for (unsigned i = 0; i < 4u; i++) {
        out[i] = (uint8_t)(raw >> (8u * i));
    }
    *n = 4u;
    return SB_OK;
}


sb_err_t config_item_from_text(const char *name, const char *text, const config_key_t **k,
                               unsigned *elem, uint8_t *out, size_t cap, size_t *n,
                               const char **why)
{
    *k = config_key_lookup(name, elem);
    if (*k == NULL) {
        return fail(why, "unknown key", SB_ERR_NOTFOUND);
    }
    return config_value_from_text(*k, text, out, cap, n, why);
}
