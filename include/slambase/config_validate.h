/* SPDX-License-Identifier: MIT */
/* Validation of a whole configuration (behaviour.md §10 CF-2): every used
 * field within its key's range, then the cross checks (supported baud
 * rate, battery thresholds and table, unique safety ids, the blob a
 * well-formed tagged tree naming only configured safety sensors). */
#ifndef SLAMBASE_CONFIG_VALIDATE_H
#define SLAMBASE_CONFIG_VALIDATE_H

#include "slambase/config_stage.h"

/* Returns SB_OK, or SB_ERR_RANGE with the reason (config_why_t) in *why.
 * Bounded: one pass over the keys, the blob walked once. */
SB_NODISCARD sb_err_t config_view_validate(const config_view_t *v, uint8_t *why);

/* The same on plain settings, the reason as config_why_text() (NULL when
 * valid). For host tools and tests: the firmware uses the codes. */
SB_NODISCARD sb_err_t config_validate(const settings_t *s, const char **why);

#endif
