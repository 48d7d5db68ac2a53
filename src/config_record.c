/* SPDX-License-Identifier: MIT */
/* The slot record (CF-1): CRC-32, streamed writing, reading in place
 * (CF-2 migration and salvage), and the choice of slot at boot (CF-3). */
#include "slambase/config_record.h"

#include "slambase/config_keys.h"
#include "slambase/config_validate.h"

#include "proto/cursor.h"

#include <stddef.h>
#include <string.h>

/* ---- CRC-32 ---- */

uint32_t config_crc32_update(uint32_t crc, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (unsigned b = 0; b < 8u; b++) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return crc;
}

uint32_t config_crc32(const uint8_t *p, size_t n)
{
    return config_crc32_update(CONFIG_CRC_INIT, p, n) ^ CONFIG_CRC_INIT;
}

/* ---- record writing: streamed through a chunk buffer ---- */

typedef struct {
    config_sink_fn sink; /* NULL: measure only */
    void *ctx;
    uint32_t crc;
    size_t total;
    bool ok;
    uint8_t len;
    uint8_t buf[CONFIG_CHUNK];
} wr_t;

static void w_flush(wr_t *w)
{
    if (w->len > 0u && w->sink != NULL && w->ok && w->sink(w->ctx, w->buf, w->len) != 0) {
        w->ok = false;
    }
    w->len = 0;
}

static void w_byte(wr_t *w, uint8_t b)
{
    w->crc = config_crc32_update(w->crc, &b, 1u);
    w->total++;
    if (w->sink != NULL) {
        w->buf[w->len++] = b;
        if (w->len == CONFIG_CHUNK) {
            w_flush(w);
        }
    }
}

static void w_le(wr_t *w, uint32_t v, unsigned n)
{
    for (unsigned i = 0; i < n; i++) {
        w_byte(w, (uint8_t)(v >> (8u * i)));
    }
}

static void w_bytes(wr_t *w, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        w_byte(w, p[i]);
    }
}

static void w_record(wr_t *w, const config_view_t *v, uint32_t seq, uint16_t body)
{
    w_le(w, CONFIG_MAGIC, 4u);
    w_le(w, CONFIG_SCHEMA, 2u);
    w_le(w, body, 2u);
    w_le(w, seq, 4u);
    for (unsigned ki = 0; ki < CONFIG_KEY_COUNT; ki++) {
        const config_key_t *k = config_key_at(ki);
        unsigned n = config_view_used(v, ki);
        for (unsigned e = 0; e < n; e++) {
            w_le(w, k->id, 2u);
            w_byte(w, (uint8_t)e);
            if (k->type == CFG_T_TEXT) {
                const char *t = config_view_model(v);
                size_t len = config_text_len(t, 11u);
                w_le(w, (uint32_t)len, 2u);
                w_bytes(w, (const uint8_t *)t, len);
            } else if (k->type == CFG_T_BLOB) {
                uint16_t len;
                const uint8_t *b = config_view_blob(v, &len);
                if (b == NULL) {
                    len = 0;
                }
                w_le(w, len, 2u);
                w_bytes(w, b, len);
            } else {
                unsigned sz = (unsigned)config_key_size(k);
                w_le(w, sz, 2u);
                w_le(w, config_view_raw(v, ki, e), sz);
            }
        }
    }
}

size_t config_record_write(const config_view_t *v, uint32_t seq, config_sink_fn sink, void *ctx)
{
    wr_t w;
    memset(&w, 0, sizeof(w));
    w.ok = true;
    w_record(&w, v, seq, 0); /* measure */
    size_t body = w.total - CONFIG_HEADER_LEN;
    if (body > 0xFFFFu) {
        return 0;
    }
    size_t total = w.total + 4u;
    if (sink == NULL) {
        return total;
    }
    w.sink = sink;
    w.ctx = ctx;
    w.total = 0;
    w.crc = CONFIG_CRC_INIT;
    w_record(&w, v, seq, (uint16_t)body);
    w_le(&w, w.crc ^ CONFIG_CRC_INIT, 4u);
    w_flush(&w);
    return w.ok && w.total == total ? total : 0u;
}

/* ---- record reading: in place ---- */

/* Entry header; NULL when malformed for this schema. */
static const config_key_t *r_entry(cur_r_t *r, uint16_t schema, uint8_t *idx, uint16_t *len)
{
    const config_key_t *k = config_key_by_id(cur_u16(r));
    *idx = cur_u8(r);
    *len = cur_u16(r);
    if (!r->ok || k == NULL || config_key_since(k) > schema || *idx >= k->count || *len > r->left) {
        return NULL;
    }
    if (k->type == CFG_T_TEXT) {
        return *len <= 11u ? k : NULL;
    }
    if (k->type == CFG_T_BLOB) {
        return *len <= FRAME_ANS_BODY_MAX ? k : NULL;
    }
    return *len == config_key_size(k) ? k : NULL;
}

/* One pass over the record at rec (n bytes readable). s NULL: checks
 * header, CRC and entry structure only. Otherwise also applies each
 * in-range field onto the defaults in *s (an out-of-range one keeps its
 * default: field-by-field salvage) and runs the cross checks. *len gets the
 * record's length when it fits n. */
static config_rec_status_t record_pass(const uint8_t *rec, size_t n, settings_t *s,
                                       uint32_t *seq, size_t *len)
{
    if (s != NULL) {
        settings_defaults(s);
    }
    if (rec == NULL || n < CONFIG_HEADER_LEN) {
        return CONFIG_REC_EMPTY;
    }
    if (sb_get_le32(rec) != CONFIG_MAGIC) {
        return CONFIG_REC_EMPTY;
    }
    uint32_t schema_body = sb_get_le32(&rec[4]); /* schema u16, body length u16 */
    uint16_t schema = (uint16_t)schema_body;
    uint16_t body = (uint16_t)(schema_body >> 16);
    uint32_t sq = sb_get_le32(&rec[8]);
    size_t end = CONFIG_HEADER_LEN + (size_t)body;
    if (end + 4u > n) {
        return CONFIG_REC_CORRUPT;
    }
    *len = end + 4u;
    bool crc_ok = config_crc32(rec, end) == sb_get_le32(&rec[end]);
    cur_r_t r = cur_r_init(&rec[CONFIG_HEADER_LEN], body);
    bool structure_ok = true;
    bool range = false;
    while (r.left > 0u) {
        uint8_t e;
        uint16_t vlen;
        const config_key_t *k = r_entry(&r, schema, &e, &vlen);
        if (k == NULL) {
            structure_ok = false;
            break;
        }
        const uint8_t *val = r.p;
        cur_skip(&r, vlen);
        if (s == NULL) {
            continue;
        }
        if (k->type == CFG_T_TEXT) {
            char t[12] = {0};
            memcpy(t, val, vlen);
            if (config_text_check(k, t, config_text_len(t, sizeof(t))) == CONFIG_WHY_NONE) {
                memcpy((uint8_t *)s + k->offset, t, sizeof(t));
            } else {
                range = true; /* left at its default */
            }
        } else if (k->type == CFG_T_BLOB) {
            if (vlen >= (uint16_t)config_key_min(k)) {
                settings_set_blob(s, val, vlen);
            } else {
                range = true;
            }
        } else {
            uint32_t v = 0;
            for (unsigned i = vlen; i-- > 0u;) {
                v = (v << 8) | val[i];
            }
            if (config_value_in_range(k, v)) {
                config_field_set(s, k, e, v);
            } else {
                range = true;
            }
        }
    }
    config_rec_status_t st = CONFIG_REC_OK;
    uint8_t why = CONFIG_WHY_NONE;
    config_view_t view = config_view_of(s);
    if (crc_ok && (schema == 0u || schema > CONFIG_SCHEMA)) {
        st = CONFIG_REC_NEWER; /* intact, but not ours to read */
    } else if (!crc_ok || !structure_ok) {
        st = CONFIG_REC_CORRUPT;
    } else {
        *seq = sq; /* intact: OK, or RANGE below */
        if (s != NULL && config_view_validate(&view, &why) != SB_OK) {
            st = CONFIG_REC_RANGE; /* a cross check: no field-by-field repair is meaningful */
        } else if (range) {
            return CONFIG_REC_RANGE;
        }
    }
    if (st != CONFIG_REC_OK && s != NULL) {
        settings_defaults(s);
    }
    return st;
}

config_rec_status_t config_record_check(const uint8_t *rec, size_t n, uint32_t *seq)
{
    size_t len = 0;
    return record_pass(rec, n, NULL, seq, &len);
}

config_rec_status_t config_record_read(const uint8_t *rec, size_t n, settings_t *s,
                                       uint32_t *seq)
{
    size_t len = 0;
    return record_pass(rec, n, s, seq, &len);
}

void config_load_from(const uint8_t *const rec[2], const size_t n[2], settings_t *s,
                      config_load_result_t *res)
{
    uint32_t seq[2] = {0, 0};
    size_t len[2] = {0, 0};
    memset(res, 0, sizeof(*res));
    for (unsigned i = 0; i < 2u; i++) {
        res->status[i] = (uint8_t)record_pass(rec[i], n[i], NULL, &seq[i], &len[i]);
    }
    /* The newer intact slot first (wrap-safe: (int32_t)(a - b) > 0). */
    unsigned first = res->status[1] == CONFIG_REC_OK &&
                     (res->status[0] != CONFIG_REC_OK || (int32_t)(seq[1] - seq[0]) > 0);
    /* A valid slot, the newer first; else the newest intact one whose only
     * faults are out-of-range fields, field by field (CF-2). */
    unsigned pick = 2u;
    for (unsigned j = 0; j < 4u && pick == 2u; j++) {
        unsigned i = first ^ (j & 1u);
        if (j < 2u && res->status[i] == CONFIG_REC_OK) {
            res->status[i] = (uint8_t)record_pass(rec[i], n[i], s, &seq[i], &len[i]);
            pick = res->status[i] == CONFIG_REC_OK ? i : 2u;
        } else if (j >= 2u && res->status[i] == CONFIG_REC_RANGE) {
            pick = i;
            (void)record_pass(rec[i], n[i], s, &seq[i], &len[i]); /* s may hold the other one */
        }
    }
    if (pick == 2u) {
        settings_defaults(s);
        return;
    }
    res->slot = (uint8_t)pick;
    res->seq = seq[pick];
    res->rec_len = (uint16_t)len[pick];
    res->valid = res->status[pick] == CONFIG_REC_OK;
    res->salvaged = !res->valid;
}

