/* SPDX-License-Identifier: MIT */
/* Buttons that post base commands (behaviour.md BQ-1): debounced; a short
 * press posts its code on release, a press held for long_ms posts long_code
 * once (then nothing on release). A button without long_code posts on the
 * press. Pure logic: time and line states are given. */
#ifndef SLAMBASE_BUTTONS_H
#define SLAMBASE_BUTTONS_H

#include "slambase/settings.h"

#define BUTTONS_DEBOUNCE_MS 20u

typedef struct {
    uint32_t raw_ms;   /* since when raw is stable */
    uint32_t press_ms; /* debounced press time */
    bool raw;          /* last raw state */
    bool pressed;      /* debounced */
    bool long_sent;
} buttons_state_t;

typedef struct {
    buttons_state_t b[SETTINGS_BUTTONS_MAX];
} buttons_t;

void buttons_init(buttons_t *bt);

/* Samples the lines (bit i = line i active). Writes up to
 * SETTINGS_BUTTONS_MAX base-command codes to post into codes[]; returns
 * how many. */
size_t buttons_update(buttons_t *bt, const settings_t *cfg, uint32_t lines, uint32_t now_ms,
                      uint8_t codes[SETTINGS_BUTTONS_MAX]);

#endif
