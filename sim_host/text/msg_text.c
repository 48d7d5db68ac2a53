/* SPDX-License-Identifier: MIT */
#include "msg_text.h"

#include <string.h>

typedef struct {
    uint8_t code;
    const char *name;
} code_name_t;

#define CODE_NAME(name, code) {code, #name},
static const code_name_t k_events[] = {MSG_EVENT_LIST(CODE_NAME)};
static const code_name_t k_basecmds[] = {MSG_BASECMD_LIST(CODE_NAME)};
#undef CODE_NAME
#define SUB_NAME(name, code, min, mw) #name,
static const char *const k_sub_names[] = {MSG_SUB_LIST(SUB_NAME)};
#undef SUB_NAME
_Static_assert(SB_ARRAY_LEN(k_sub_names) == MSG_SUB_ROWS, "one name per sub-command row");

const char *msg_sub_name(uint8_t sub)
{
    uint8_t min_args = 0;
    msg_sub_row_t r = msg_sub_row(sub, &min_args);
    if (r != MSG_SUB_ROWS) {
        return k_sub_names[r];
    }
    return sub == (uint8_t)MSG_SUB_USER_DEFINED_MESSAGE ? "USER_DEFINED_MESSAGE" : NULL;
}

static const char *code_lookup(const code_name_t *t, size_t n, uint8_t code)
{
    for (size_t i = 0; i < n; i++) {
        if (t[i].code == code) {
            return t[i].name;
        }
    }
    return NULL;
}

static bool name_lookup(const code_name_t *t, size_t n, const char *name, uint8_t *code)
{
    for (size_t i = 0; name != NULL && i < n; i++) {
        if (strcmp(t[i].name, name) == 0) {
            *code = t[i].code;
            return true;
        }
    }
    return false;
}

const char *msg_event_name(uint8_t code)
{
    return code_lookup(k_events, SB_ARRAY_LEN(k_events), code);
}

const char *msg_basecmd_name(uint8_t code)
{
    return code_lookup(k_basecmds, SB_ARRAY_LEN(k_basecmds), code);
}

bool msg_event_from_name(const char *name, uint8_t *code)
{
    return name_lookup(k_events, SB_ARRAY_LEN(k_events), name, code);
}

bool msg_basecmd_from_name(const char *name, uint8_t *code)
{
    return name_lookup(k_basecmds, SB_ARRAY_LEN(k_basecmds), name, code);
}

const char *hc_level_name(hc_level_t level)
{
    switch (level) {
    case HC_LEVEL_WARN:
        return "WARN";
    case HC_LEVEL_ERROR:
        return "ERROR";
    case HC_LEVEL_FATAL:
        return "FATAL";
    case HC_LEVEL_NONE:
    default:
        return "NONE";
    }
}

const char *hc_component_name(uint8_t component)
{
    static const char *const names[] = {"USER", "SYSTEM", "POWER", "MOTION", "SENSOR"};
    return component < SB_ARRAY_LEN(names) ? names[component] : "?";
}
