/* SPDX-License-Identifier: MIT */
/* Health error codes (protocol.md §10):
 * error_code = level << 24 | component << 16 | kind << 8 | instance. */
#ifndef PROTO_HEALTH_CODE_H
#define PROTO_HEALTH_CODE_H

#include "proto/sb_defs.h"

/* Logical levels. The values equal the health_flag bits (§9.14) and the
 * default level byte encoding. */
typedef enum {
    HC_LEVEL_NONE = 0,
    HC_LEVEL_WARN = 1,
    HC_LEVEL_ERROR = 2,
    HC_LEVEL_FATAL = 4
} hc_level_t;

#define HC_COMP_USER 0u
#define HC_COMP_SYSTEM 1u
#define HC_COMP_POWER 2u
#define HC_COMP_MOTION 3u
#define HC_COMP_SENSOR 4u

#define HC_ID_MASK 0x00FFFFFFu

/* Level byte on the wire: WARN 1, ERROR 2, FATAL 4, or FATAL 3 when
 * fatal_level_3 is set (compat.health_fatal_level = 3). Never OR-combined. */
uint8_t hc_level_byte(hc_level_t level, bool fatal_level_3);

/* Inverse of hc_level_byte; accepts 3 or 4 for FATAL. NONE when unknown. */
hc_level_t hc_level_from_byte(uint8_t b);

static inline uint32_t hc_make_id(uint8_t component, uint8_t kind, uint8_t instance)
{
    return ((uint32_t)component << 16) | ((uint32_t)kind << 8) | (uint32_t)instance;
}

static inline uint32_t hc_make(uint8_t level_byte, uint32_t id)
{
    return ((uint32_t)level_byte << 24) | (id & HC_ID_MASK);
}

static inline uint32_t hc_id(uint32_t code)
{
    return code & HC_ID_MASK;
}
static inline uint8_t hc_component(uint32_t code)
{
    return (uint8_t)((code >> 16) & 0xFFu);
}
static inline uint8_t hc_kind(uint32_t code)
{
    return (uint8_t)((code >> 8) & 0xFFu);
}
static inline uint8_t hc_instance(uint32_t code)
{
    return (uint8_t)(code & 0xFFu);
}

/* (Names of levels and components: sim_host/text/msg_text.h.) */

#endif
