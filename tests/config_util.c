/* SPDX-License-Identifier: MIT */
#include "config_util.h"

#include <string.h>

sb_err_t cfg_view_text(const config_view_t *v, const char *name, char *out, size_t cap)
{
    unsigned e = 0;
    const config_key_t *k = config_key_lookup(name, &e);
    if (k == NULL) {
        return SB_ERR_NOTFOUND;
    }
    static uint8_t val[FRAME_ANS_BODY_MAX];
    size_t n = 0;
    size_t total = 0;
    sb_err_t rc = config_view_value(v, k->id, e, 0u, val, sizeof(val), &n, &total);
    if (rc != SB_OK) {
        return rc;
    }
    static char text[2u * FRAME_ANS_BODY_MAX + 1u];
    rc = config_value_to_text(k, val, n, text, sizeof(text));
    if (rc != SB_OK || strlen(text) >= cap) {
        return rc != SB_OK ? rc : SB_ERR_LENGTH;
    }
    memcpy(out, text, strlen(text) + 1u);
    return SB_OK;
}

sb_err_t cfg_get_text(const config_image_t *img, const char *name, char *out, size_t cap)
{
    config_view_t v = config_view_of(&img->s);
    return cfg_view_text(&v, name, out, cap);
}

bool cfg_item_name(const config_view_t *v, size_t idx, char *out, size_t cap)
{
    uint16_t id = 0;
    unsigned e = 0;
    if (!config_view_item(v, idx, &id, &e)) {
        return false;
    }
    config_key_item_name(config_key_by_id(id), e, out, cap);
    return true;
}

sb_err_t cfg_stage_set(config_staging_t *st, const char *name, const char *value, bool append,
                       const char **why)
{
    const config_key_t *k = NULL;
    unsigned e = 0;
    uint8_t val[FRAME_ANS_BODY_MAX];
    size_t n = 0;
    sb_err_t rc = config_item_from_text(name, value, &k, &e, val, sizeof(val), &n, why);
    if (rc != SB_OK) {
        return rc;
    }
    uint8_t code = CONFIG_WHY_NONE;
    rc = config_stage_put(st, k->id, e, val, n, append, &code);
    *why = rc == SB_OK ? NULL : config_why_text(code);
    return rc;
}

void cfg_load(const uint8_t *rec_a, size_t na, const uint8_t *rec_b, size_t nb,
              config_image_t *img, config_load_result_t *res)
{
    const uint8_t *const rec[2] = {rec_a, rec_b};
    const size_t n[2] = {rec_a != NULL ? na : 0u, rec_b != NULL ? nb : 0u};
    config_load_from(rec, n, &img->s, res);
    const uint8_t *b = settings_blob(&img->s);
    size_t len = SB_MIN((size_t)img->s.blob_len, sizeof(img->blob));
    memmove(img->blob, b, len);
    settings_set_blob(&img->s, img->blob, (uint16_t)len);
}
