/* SPDX-License-Identifier: MIT */
/* The texts of the reason codes the firmware sends (a configuration value
 * or commit refused: config_why.h; a service request refused:
 * service.h SVC_WHY_*) and the DIAG counters' names (service_diag.h).
 * Host tools only: never linked into an MCU image. */
#ifndef SB_HOST_WHY_TEXT_H
#define SB_HOST_WHY_TEXT_H

#include "slambase/config_image.h"

#include <stddef.h>

/* Text of a configuration reason code ("?" when unknown). */
const char *config_why_text(unsigned why);

/* Text of any reason code of the service link, config ones included. */
const char *service_why_text(unsigned why);

/* Name of DIAG counter idx ("link.checksum_fails"), NULL past the
 * counters (the firmware sends indices). */
const char *service_diag_name(size_t idx);

/* config_view_validate() on plain settings, with the reason as text (NULL
 * when valid). */
SB_NODISCARD sb_err_t config_validate(const settings_t *s, const char **why);

#endif
