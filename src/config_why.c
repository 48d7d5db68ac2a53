/* SPDX-License-Identifier: MIT */
/* The texts of the configuration's reason codes (config_why.h). */
#include "slambase/config_why.h"

#define WHY_TEXT(name, text) text,
static const char *const k_why[CONFIG_WHY_COUNT] = {CONFIG_WHY_LIST(WHY_TEXT)};

const char *config_why_text(unsigned why)
{
    return why < CONFIG_WHY_COUNT ? k_why[why] : "?";
}
