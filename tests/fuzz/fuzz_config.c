/* SPDX-License-Identifier: MIT */
/* Fuzz target: the slot-record decoder (reading in place) and the staging
 * journal (docs/configuration.md).
 *
 * Input: byte 0, bit 7 says whether slot B gets a copy; the rest is slot
 * A's bytes, read where they lie (ASan sees any read outside them).
 *
 * Invariants (abort on violation):
 *  - check, read and load never crash and never read outside the slot;
 *  - check says OK exactly when read does not say EMPTY/CORRUPT/NEWER;
 *  - a record that reads OK validates, and re-encodes to a record that
 *    reads OK again with the same items and values (a fixed point);
 *  - putting the input as a value into the staging never breaks it: the
 *    staged view still encodes, and a value that was accepted is in range. */
#include "fuzz_common.h"
#include "why_text.h"

#include "slambase/config.h"

static uint8_t g_rec2[CONFIG_RECORD_MAX];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1u || size > FZ_MAX_INPUT) {
        return 0;
    }
    const uint8_t *rec = &data[1];
    size_t n = size - 1u;
    uint32_t seq = 0;
    config_rec_status_t c = config_record_check(rec, n, &seq);
    static settings_t s;
    uint32_t seq2 = 0;
    config_rec_status_t r = config_record_read(rec, n, &s, &seq2);
    if (c != CONFIG_REC_OK) {
        FZ_CHECK(r == c);
    } else {
        FZ_CHECK(r == CONFIG_REC_OK || r == CONFIG_REC_RANGE);
        FZ_CHECK(seq2 == seq);
    }
    const char *why = NULL;
    if (r == CONFIG_REC_OK) {
        FZ_CHECK(config_validate(&s, &why) == SB_OK);
        config_view_t v = config_view_of(&s);
        static config_image_t img;
        img.s = s;
        settings_rebase_blob(&img.s, &s, &img.s); /* the copy keeps s's blob */
        size_t m = config_record_write(&v, seq + 1u, NULL, NULL);
        FZ_CHECK(m > 0u && m <= sizeof(g_rec2));
        FZ_CHECK(config_record_encode(&img, seq + 1u, g_rec2, sizeof(g_rec2)) == m);
        static config_image_t back;
        uint32_t seq3 = 0;
        FZ_CHECK(config_record_decode(g_rec2, m, &back, &seq3) == CONFIG_REC_OK);
        FZ_CHECK(seq3 == seq + 1u);
        static uint8_t again[CONFIG_RECORD_MAX];
        FZ_CHECK(config_record_encode(&back, seq + 1u, again, sizeof(again)) == m);
        FZ_CHECK(memcmp(again, g_rec2, m) == 0);
    }
    /* two slots: the load picks one or the defaults, never crashes */
    const uint8_t *const two[2] = {rec, rec};
    const size_t two_n[2] = {n, (data[0] & 128u) != 0u ? n : 0u};
    static config_load_result_t res;
    config_load_from(two, two_n, &s, &res);
    FZ_CHECK(!(res.valid && res.salvaged));
    /* the input as a staged value of a key chosen by its first bytes */
    static config_staging_t st;
    config_stage_init(&st, &settings_default);
    size_t nk = 0;
    const config_key_t *keys = config_keys(&nk);
    const config_key_t *k = &keys[(n > 0u ? rec[0] : 0u) % nk];
    unsigned elem = n > 1u ? rec[1] % (k->count + 1u) : 0u;
    const uint8_t *val = n > 2u ? &rec[2] : rec;
    size_t vn = n > 2u ? n - 2u : 0u;
    uint8_t code = CONFIG_WHY_NONE;
    if (config_stage_put(&st, k->id, elem, val, vn, false, &code) == SB_OK) {
        FZ_CHECK(elem < k->count);
        config_view_t sv = config_view_staged(&st);
        uint8_t out[8];
        size_t got = 0;
        size_t total = 0;
        FZ_CHECK(config_view_value(&sv, k->id, elem, 0u, out, sizeof(out), &got, &total) == SB_OK);
        FZ_CHECK(config_record_write(&sv, 1u, NULL, NULL) > 0u);
        if (config_view_validate(&sv, &code) != SB_OK) {
            FZ_CHECK(code != CONFIG_WHY_NONE && code < CONFIG_WHY_COUNT); /* always says why */
        }
    } else {
        FZ_CHECK(code != CONFIG_WHY_NONE && code < CONFIG_WHY_COUNT);
    }
    return 0;
}
