/* SPDX-License-Identifier: MIT */
/* Fixed-point helpers shared by the core modules (style.md §9): divisions
 * with explicit rounding, never relying on how / or >> treat negatives. */
#ifndef SLAMBASE_SB_FIX_H
#define SLAMBASE_SB_FIX_H

#include <stdint.h>

/* floor(num / den), den > 0. */
static inline int64_t sb_floor_div_s64(int64_t num, int64_t den)
{
    int64_t q = num / den;
    if ((num % den) != 0 && num < 0) {
        q -= 1;
    }
    return q;
}

/* round(num / den), ties away from zero, den > 0. */
static inline int64_t sb_round_div_s64(int64_t num, int64_t den)
{
    if (num >= 0) {
        return (num + den / 2) / den;
    }
    return -((-num + den / 2) / den);
}

#endif
