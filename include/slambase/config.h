/* SPDX-License-Identifier: MIT */
/* Persistent configuration (behaviour.md §10, CF-1..CF-6, and
 * docs/configuration.md), one header per job:
 *
 *  config_keys.h      the key list and value ranges (data, X-macros)
 *  config_schema.h    the key table: ids, types, ranges, field access
 *  config_why.h       reason codes of a refusal
 *  config_stage.h     the service staging and configuration views
 *  config_validate.h  range and cross checks (CF-2)
 *  config_record.h    the slot record: CRC, write, read, slot choice
 *  config_image.h     settings with their own blob (host tools, tests)
 *
 * Names, units and text values are host-only (sim_host/text/config_text.h).
 * This header includes them all. */
#ifndef SLAMBASE_CONFIG_H
#define SLAMBASE_CONFIG_H

#include "slambase/config_image.h"
#include "slambase/config_record.h"
#include "slambase/config_schema.h"
#include "slambase/config_stage.h"
#include "slambase/config_validate.h"
#include "slambase/config_why.h"

#endif
