/* SPDX-License-Identifier: MIT */
#include "proto/health_code.h"

uint8_t hc_level_byte(hc_level_t level, bool fatal_level_3)
{
    switch (level) {
    case HC_LEVEL_WARN:
        return 1u;
    case HC_LEVEL_ERROR:
        return 2u;
    case HC_LEVEL_FATAL:
        return fatal_level_3 ? 3u : 4u;
    case HC_LEVEL_NONE:
    default:
        return 0u;
    }
}

hc_level_t hc_level_from_byte(uint8_t b)
{
    switch (b) {
    case 1u:
        return HC_LEVEL_WARN;
    case 2u:
        return HC_LEVEL_ERROR;
    case 3u:
    case 4u:
        return HC_LEVEL_FATAL;
    default:
        return HC_LEVEL_NONE;
    }
}
