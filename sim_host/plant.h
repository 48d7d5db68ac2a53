/* SPDX-License-Identifier: MIT */
/* A minimal simulated robot behind the HAL provider: each wheel follows its
 * set-point through a first-order lag, quadrature-style counters count
 * travel, a battery and a few inputs. Host code: floating point allowed. */
#ifndef SIM_PLANT_H
#define SIM_PLANT_H

#include "hal_linux/hal_linux.h"

typedef struct {
    double counts_per_m;   /* encoder resolution, 6390 by default */
    double tau_s;          /* motor lag */
    double track_m;
    double set_mm_s[2];
    double speed_mm_s[2];
    double pos_m[2];
    bool enabled;
    double x_m, y_m, th_rad; /* ground truth pose */
    double battery_v;
    uint32_t inputs;
    bool outputs[HAL_OUT_COUNT];
    uint32_t last_ms;
    bool have_last;
} plant_t;

void plant_init(plant_t *p);
/* Advances the plant to now_ms. */
void plant_step(plant_t *p, uint32_t now_ms);
/* A provider for hal_linux_set_provider that drives this plant. */
hal_linux_provider_t plant_provider(plant_t *p);

#endif
