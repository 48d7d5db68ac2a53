/* SPDX-License-Identifier: MIT */
/* A settings_t that carries its own blob, for host tools and tests (the
 * firmware reads records in place and never holds one): the defaults, and
 * records to and from a buffer. */
#ifndef SLAMBASE_CONFIG_IMAGE_H
#define SLAMBASE_CONFIG_IMAGE_H

#include "slambase/config_record.h"

typedef struct {
    settings_t s;
    uint8_t blob[FRAME_ANS_BODY_MAX];
} config_image_t;

/* Defaults into an image (the blob is copied in). */
void config_image_defaults(config_image_t *img);

/* config_record_write of the image into out; 0 if it does not fit cap. */
size_t config_record_encode(const config_image_t *img, uint32_t seq, uint8_t *out, size_t cap);

/* config_record_read into an image, the blob copied into it. */
config_rec_status_t config_record_decode(const uint8_t *rec, size_t n, config_image_t *img,
                                         uint32_t *seq);

#endif
