/* SPDX-License-Identifier: MIT */
/* Names of the protocol's codes for host tools, from the lists in
 * proto/msg.h and proto/health_code.h: sub-commands, events, base
 * commands, health levels and components. */
#ifndef SB_HOST_MSG_TEXT_H
#define SB_HOST_MSG_TEXT_H

#include "proto/health_code.h"
#include "proto/msg.h"

/* Code to name; NULL when the code is unknown. */
const char *msg_sub_name(uint8_t sub);
const char *msg_event_name(uint8_t code);
const char *msg_basecmd_name(uint8_t code);
/* Name to code (exact, case-sensitive); false when unknown. */
bool msg_event_from_name(const char *name, uint8_t *code);
bool msg_basecmd_from_name(const char *name, uint8_t *code);

/* "NONE", "WARN", "ERROR", "FATAL". */
const char *hc_level_name(hc_level_t level);
/* "USER", "SYSTEM", "POWER", "MOTION", "SENSOR"; "?" when unknown. */
const char *hc_component_name(uint8_t component);

#endif
