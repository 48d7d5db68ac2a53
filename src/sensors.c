/* SPDX-License-Identifier: MIT */
#include "slambase/sensors.h"

#include "slambase/motion.h"

#include <string.h>

void sensors_init(sensors_t *s)
{
    memset(s, 0, sizeof(*s));
}

void sensors_update(sensors_t *s, const settings_t *cfg, uint32_t inputs,
                    const uint32_t range_mm_q16[SB_RANGE_SENSORS_MAX],
                    const uint8_t probes[MSG_PROBES_MAX], uint32_t now_ms)
{
    uint32_t trig = 0;
    for (unsigned i = 0; i < cfg->safety_num && i < SB_SAFETY_SENSORS_MAX; i++) {
        const settings_safety_t *ss = &cfg->safety[i];
        if (ss->id >= 32u || ss->input >= 32u) {
            continue;
        }
        bool active = ((inputs >> ss->input) & 1u) != 0u;
        if (ss->ignored) {
            active = false;
        }
        uint32_t bit = 1u << ss->id;
        if (active) {
            if ((s->triggered & bit) == 0u && s->assertions[i] != UINT32_MAX) {
                s->assertions[i]++;
                s->last_assert_ms[i] = now_ms;
            }
            trig |= bit;
        }
    }
    s->triggered = trig;
    for (unsigned k = 0; k < SB_RANGE_SENSORS_MAX; k++) {
        if (range_mm_q16[k] != 0u) {
            s->range_mm_q16[k] = range_mm_q16[k];
            s->range_ms[k] = now_ms;
        }
    }
    for (unsigned p = 0; p < MSG_PROBES_MAX; p++) {
        for (unsigned b = 0; b < 3u; b++) {
            if (((probes[p] >> b) & 1u) != 0u) {
                s->probe_ms[p][b] = now_ms;
                s->have_probe[p][b] = true;
            }
        }
    }
}

uint32_t sensors_bumper_bitmap(const sensors_t *s)
{
    return ~s->triggered;
}

uint32_t sensors_range(const sensors_t *s, unsigned k, uint32_t now_ms)
{
    if (k >= SB_RANGE_SENSORS_MAX || s->range_mm_q16[k] == 0u ||
        sb_elapsed(now_ms, s->range_ms[k], SENSORS_RANGE_MAX_AGE_MS + 1u)) {
        return 0;
    }
    return s->range_mm_q16[k];
}

uint8_t sensors_probe(const sensors_t *s, unsigned p, uint32_t now_ms)
{
    uint8_t bits = 0;
    if (p >= MSG_PROBES_MAX) {
        return 0;
    }
    for (unsigned b = 0; b < 3u; b++) {
        if (s->have_probe[p][b] && !sb_elapsed(now_ms, s->probe_ms[p][b], SENSORS_BEACON_MAX_AGE_MS + 1u)) {
            bits = (uint8_t)(bits | (1u << b));
        }
    }
    return bits;
}

uint8_t sensors_inhibit(const sensors_t *s, const settings_t *cfg)
{
    uint8_t mask = 0;
    for (unsigned i = 0; i < cfg->safety_num && i < SB_SAFETY_SENSORS_MAX; i++) {
        const settings_safety_t *ss = &cfg->safety[i];
        if (ss->id >= 32u || ((s->triggered >> ss->id) & 1u) == 0u) {
            continue;
        }
        uint8_t blocks = ss->blocks;
        if (blocks == (uint8_t)SAFETY_BLOCKS_AUTO) {
            blocks = ss->x_mm >= 0 ? (uint8_t)SAFETY_BLOCKS_FORWARD : (uint8_t)SAFETY_BLOCKS_BACKWARD;
        }
        if ((blocks & (uint8_t)SAFETY_BLOCKS_FORWARD) != 0u) {
            mask |= MOTION_INHIBIT_FORWARD;
        }
        if ((blocks & (uint8_t)SAFETY_BLOCKS_BACKWARD) != 0u) {
            mask |= MOTION_INHIBIT_BACKWARD;
        }
    }
    return mask;
}
