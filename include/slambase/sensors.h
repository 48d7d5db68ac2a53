/* SPDX-License-Identifier: MIT */
/* Range sensors and dock IR as the protocol reports them (protocol.md
 * §9.6, §9.8). Bumpers, cliffs and the other safety inputs are in safety.h. */
#ifndef SLAMBASE_SENSORS_H
#define SLAMBASE_SENSORS_H

#include "slambase/settings.h"

#define SENSORS_RANGE_MAX_AGE_MS 200u /* §9.6: older readings are 0 */
#define SENSORS_BEACON_MAX_AGE_MS 260u /* §9.8 */

typedef struct {
    uint32_t range_mm_q16[SB_RANGE_SENSORS_MAX];
    uint32_t range_ms[SB_RANGE_SENSORS_MAX];
    uint32_t probe_ms[MSG_PROBES_MAX][3]; /* last time each beacon bit was seen */
    uint8_t have_probe[MSG_PROBES_MAX];   /* bit b: beacon bit b was ever seen */
} sensors_t;

void sensors_init(sensors_t *s);

/* One control tick: range readings in mm Q16 (0 = none) for
 * k < SB_RANGE_SENSORS_MAX; probe bitmaps. */
void sensors_update(sensors_t *s, const uint32_t range_mm_q16[SB_RANGE_SENSORS_MAX],
                    const uint8_t probes[MSG_PROBES_MAX], uint32_t now_ms);

/* Latest valid range of sensor k, 0 when none or older than 200 ms. */
uint32_t sensors_range(const sensors_t *s, unsigned k, uint32_t now_ms);

/* Beacon bitmap of probe p seen within 260 ms. */
uint8_t sensors_probe(const sensors_t *s, unsigned p, uint32_t now_ms);

#endif
