/* SPDX-License-Identifier: MIT */
/* The configuration by name in tests, through the path the host tools
 * take (sim_host/text/config_text.h on top of the binary values of
 * config_stage.h), so that a test reads and stages values the way basectl
 * does over the service link. */
#ifndef TESTS_CONFIG_UTIL_H
#define TESTS_CONFIG_UTIL_H

#include "config_text.h"
#include "slambase/config.h"

/* The value text of item name in v (SB_ERR_NOTFOUND: unknown name,
 * SB_ERR_LENGTH: does not fit cap). */
sb_err_t cfg_view_text(const config_view_t *v, const char *name, char *out, size_t cap);
/* The same in an image. */
sb_err_t cfg_get_text(const config_image_t *img, const char *name, char *out, size_t cap);
/* Name of item idx of the enumeration of v (config_view_item); false past the end. */
bool cfg_item_name(const config_view_t *v, size_t idx, char *out, size_t cap);
/* Text -> value bytes -> config_stage_put; *why the text of a refusal. */
sb_err_t cfg_stage_set(config_staging_t *st, const char *name, const char *value, bool append,
                       const char **why);
/* config_load_from over two buffers (NULL: unreadable) into an image, the
 * blob copied into it. */
void cfg_load(const uint8_t *rec_a, size_t na, const uint8_t *rec_b, size_t nb,
              config_image_t *img, config_load_result_t *res);

#endif
