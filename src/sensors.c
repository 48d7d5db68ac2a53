/* SPDX-License-Identifier: MIT */
#include "slambase/sensors.h"

#include <string.h>

void sensors_init(sensors_t *s)
{
    memset(s, 0, sizeof(*s));
}

void sensors_update(sensors_t *s, const uint32_t range_mm_q16[SB_RANGE_SENSORS_MAX],
                    const uint8_t probes[MSG_PROBES_MAX], uint32_t now_ms)
{
    SB_STATIC_ASSERT(MSG_PROBES_MAX == 8u, "two words below");
    for (unsigned k = 0; k < SB_RANGE_SENSORS_MAX; k++) {
        if (range_mm_q16[k] != 0u) {
            s->range_mm_q16[k] = range_mm_q16[k];
            s->range_ms[k] = now_ms;
        }
    }
    uint32_t w[2]; /* the 8 probe bytes as two words: one test for all */
#if defined(__GNUC__) || defined(__clang__)
    __builtin_memcpy(w, probes, sizeof(w)); /* inline (-ffreestanding: memcpy is a call) */
#else
    memcpy(w, probes, sizeof(w));
#endif
    uint32_t any_probe = (w[0] | w[1]) & 0x07070707u; /* beacon bits 0..2 */
    for (unsigned p = 0; any_probe != 0u && p < MSG_PROBES_MAX; p++) {
        if ((probes[p] & 7u) == 0u) {
            continue; /* no beacon bit seen: nothing to stamp */
        }
        for (unsigned b = 0; b < 3u; b++) {
            if (((probes[p] >> b) & 1u) != 0u) {
                s->probe_ms[p][b] = now_ms;
                s->have_probe[p] = (uint8_t)(s->have_probe[p] | (1u << b));
            }
        }
    }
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
        if (((s->have_probe[p] >> b) & 1u) != 0u && !sb_elapsed(now_ms, s->probe_ms[p][b], SENSORS_BEACON_MAX_AGE_MS + 1u)) {
            bits = (uint8_t)(bits | (1u << b));
        }
    }
    return bits;
}
