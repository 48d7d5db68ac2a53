/* SPDX-License-Identifier: MIT */
#include "slambase/buttons.h"

#include <string.h>

void buttons_init(buttons_t *bt)
{
    memset(bt, 0, sizeof(*bt));
}

size_t buttons_update(buttons_t *bt, const settings_t *cfg, uint32_t lines, uint32_t now_ms,
                      uint8_t codes[SETTINGS_BUTTONS_MAX])
{
    size_t n = 0;
    unsigned n_buttons = SB_MIN((unsigned)cfg->button_num, (unsigned)SETTINGS_BUTTONS_MAX);
    for (unsigned i = 0; i < n_buttons; i++) {
        const settings_button_t *cb = &cfg->buttons[i];
        buttons_state_t *st = &bt->b[i];
        if (cb->input >= 32u) {
            continue;
        }
        bool raw = ((lines >> cb->input) & 1u) != 0u;
        if (raw != st->raw) {
            st->raw = raw;
            st->raw_ms = now_ms;
        }
        bool stable = sb_elapsed(now_ms, st->raw_ms, BUTTONS_DEBOUNCE_MS);
        if (stable && raw != st->pressed) {
            st->pressed = raw;
            if (raw) {
                st->press_ms = now_ms;
                st->long_sent = false;
            }
            /* A plain button posts on the press; one with a long code posts
             * on the release of a short press. */
            if ((cb->long_code == 0u) == raw && !st->long_sent && cb->code != 0u) {
                codes[n++] = cb->code;
            }
        }
        if (st->pressed && cb->long_code != 0u && !st->long_sent &&
            sb_elapsed(now_ms, st->press_ms, cb->long_ms)) {
            st->long_sent = true;
            codes[n++] = cb->long_code;
        }
    }
    return n;
}
