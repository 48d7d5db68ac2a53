/* SPDX-License-Identifier: MIT */
/* Settings with their own blob (host tools, tests). */
#include "slambase/config_image.h"

#include <string.h>

void config_image_defaults(config_image_t *img)
{
    memset(img, 0, sizeof(*img));
    settings_defaults(&img->s);
    memcpy(img->blob, settings_blob(&img->s), img->s.blob_len);
    settings_set_blob(&img->s, img->blob, img->s.blob_len);
}

typedef struct {
    uint8_t *out;
    size_t cap;
    size_t used;
} mem_sink_t;

static int mem_sink(void *ctx, const uint8_t *p, size_t n)
{
    mem_sink_t *m = ctx;
    if (n > m->cap - m->used) {
        return -1;
    }
    memcpy(&m->out[m->used], p, n);
    m->used += n;
    return 0;
}

size_t config_record_encode(const config_image_t *img, uint32_t seq, uint8_t *out, size_t cap)
{
    config_view_t v = config_view_of(&img->s);
    mem_sink_t m = {out, cap, 0};
    return config_record_write(&v, seq, mem_sink, &m);
}

config_rec_status_t config_record_decode(const uint8_t *rec, size_t n, config_image_t *img,
                                         uint32_t *seq)
{
    config_rec_status_t st = config_record_read(rec, n, &img->s, seq);
    /* the blob points into rec (or at the default blob): the image's copy */
    const uint8_t *b = settings_blob(&img->s);
    size_t len = SB_MIN((size_t)img->s.blob_len, sizeof(img->blob));
    memmove(img->blob, b, len);
    settings_set_blob(&img->s, img->blob, (uint16_t)len);
    return st;
}
