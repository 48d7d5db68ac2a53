/* SPDX-License-Identifier: MIT */
/* Velocity kinematics, limits and ramps (behaviour.md §3). Integer only. */
#include "slambase/kin.h"

#include "proto/sb_defs.h"
#include "slambase/sb_div.h"

/* x saturated at the s32 limits: in range iff x + 2^31 is in [0, 2^32). */
static int32_t sat_s32(int64_t x)
{
    if ((uint64_t)x + 0x80000000U > UINT32_MAX) {
        return x < 0 ? INT32_MIN : INT32_MAX;
    }
    return (int32_t)x;
}

/* Two's complement reinterpretation without implementation-defined casts
 * (compiles to nothing). */
static int32_t u32_to_s32(uint32_t u)
{
    if (u <= (uint32_t)INT32_MAX) {
        return (int32_t)u;
    }
    return -(int32_t)(~u) - 1;
}

/* |x| exactly, INT32_MIN included. */
static uint32_t abs_u32(int32_t x)
{
    return x < 0 ? 0u - (uint32_t)x : (uint32_t)x;
}

int32_t kin_vx_m_s_q16_to_mm_s_q16(int32_t vx_m_s_q16)
{
    return sat_s32((int64_t)vx_m_s_q16 * 1000);
}

void kin_inverse(int32_t v_mm_s_q16, int32_t w_rad_s_q16, int32_t half_track_mm_q16,
                 int32_t wheel_mm_s_q16[2])
{
    SB_ASSERT(wheel_mm_s_q16 != NULL);
    /* KI-2: (w * R + 2^15) >> 16 is round-half-up; the floor shift goes
     * through uint64_t (no implementation-defined shift of a negative
     * value): |w * R| <= 2^62, so w * R + 2^15 + 2^62 is in (0, 2^63], and
     * 2^62 / 2^16 = 2^46 comes off again. */
    uint64_t p = (uint64_t)((int64_t)w_rad_s_q16 * half_track_mm_q16) + 32768U + (UINT64_C(1) << 62);
    int64_t wr = (int64_t)(p >> 16) - (INT64_C(1) << 46);
    wheel_mm_s_q16[0] = sat_s32((int64_t)v_mm_s_q16 - wr);
    wheel_mm_s_q16[1] = sat_s32((int64_t)v_mm_s_q16 + wr);
}

void kin_forward(const int32_t wheel_mm_s_q16[2], int32_t half_track_mm_q16,
                 int32_t *v_mm_s_q16, int32_t *w_rad_s_q16)
{
    SB_ASSERT(wheel_mm_s_q16 != NULL && v_mm_s_q16 != NULL && w_rad_s_q16 != NULL &&
              half_track_mm_q16 > 0);
    int64_t vl = wheel_mm_s_q16[0];
    int64_t vr = wheel_mm_s_q16[1];
    /* round((vl + vr) / 2), ties away from zero, = floor((sum + 1 - [sum <
     * 0]) / 2); the mean of two s32 always fits, so the low word of the
     * shift (through uint64_t) is the result */
    int64_t sum = vl + vr;
    *v_mm_s_q16 = u32_to_s32((uint32_t)(((uint64_t)sum + 1U - (sum < 0 ? 1U : 0U)) >> 1));
    /* (vr - vl) mm/s Q16 / (2 R mm Q16) is rad/s; * 2^16 gives Q16.
     * |vr - vl| < 2^33, so the product stays below 2^49. */
    int64_t num = (vr - vl) * 65536;
    /* round(num / 2R), ties away from zero: (|num| + R) / 2R with the sign
     * of num; 2R < 2^32, a 64 by 32-bit division. */
    *w_rad_s_q16 = sb_sdiv_s64_sat(num, (uint32_t)half_track_mm_q16, 2u * (uint32_t)half_track_mm_q16);
}

int32_t kin_clamp_abs(int32_t x, uint32_t limit)
{
    if (x >= 0) {
        return (uint32_t)x > limit ? (int32_t)limit : x; /* here limit < 2^31 */
    }
    return 0u - (uint32_t)x > limit ? -(int32_t)limit : x;
}

void kin_body_limits(int32_t v_max_mm_s, int32_t w_max_mrad_s, kin_body_lim_t *out)
{
    SB_ASSERT(out != NULL && v_max_mm_s >= 0 && w_max_mrad_s >= 0);
    /* v * 65536, and w * 65536 / 1000 == w * 8192 / 125 rounded down, split
     * so that only 32-bit divisions by a constant remain; each reaches 2^31
     * at v = 32768, w = 32768000 (capped there). */
    uint32_t v = (uint32_t)v_max_mm_s;
    uint32_t w = (uint32_t)w_max_mrad_s;
    out->v_q16 = v >= 32768u ? 0x80000000u : v << 16;
    out->w_q16 = w >= 32768000u ? 0x80000000u : sb_udiv_u64_u32_sat((uint64_t)w << 13, 125u);
}

void kin_clamp_body(const kin_limits_t *lim, int32_t *v_mm_s_q16, int32_t *w_rad_s_q16)
{
    SB_ASSERT(lim != NULL && v_mm_s_q16 != NULL && w_rad_s_q16 != NULL);
    kin_body_lim_t bl;
    kin_body_limits(lim->v_max_mm_s, lim->w_max_mrad_s, &bl);
    *v_mm_s_q16 = kin_clamp_abs(*v_mm_s_q16, bl.v_q16);
    *w_rad_s_q16 = kin_clamp_abs(*w_rad_s_q16, bl.w_q16);
}

void kin_clamp_wheels(int32_t wheel_max_mm_s, int32_t wheel_mm_s_q16[2])
{
    SB_ASSERT(wheel_mm_s_q16 != NULL && wheel_max_mm_s >= 0);
    uint32_t al = abs_u32(wheel_mm_s_q16[0]);
    uint32_t ar = abs_u32(wheel_mm_s_q16[1]);
    uint32_t m = SB_MAX(al, ar); /* <= 2^31 */
    /* lim = wheel_max * 2^16 >= 2^31 >= m for wheel_max >= 32768 */
    if (wheel_max_mm_s >= 32768 || m <= (uint32_t)wheel_max_mm_s << 16) {
        return;
    }
    /* lim < m <= 2^31 and |w| <= m: |w| * lim < 2^62, the quotient is at
     * most lim. Truncation toward zero, so the faster wheel is exactly
     * +-lim. */
    uint32_t lim = (uint32_t)wheel_max_mm_s << 16;
    for (unsigned i = 0; i < 2u; i++) {
        int32_t w = wheel_mm_s_q16[i];
        uint32_t q = sb_udiv_u64_u32_sat((uint64_t)abs_u32(w) * lim, m);
        wheel_mm_s_q16[i] = u32_to_s32(w < 0 ? 0u - q : q);
    }
}

static int32_t step_q16(int32_t rate, uint32_t dt_ms, uint32_t den)
{
    if (rate <= 0 || dt_ms == 0U) {
        return 0;
    }
    int64_t s = sb_udiv_u64_u32_sat((uint64_t)rate * dt_ms * 65536u, den);
    return s < 1 ? 1 : sat_s32(s);
}

int32_t kin_step_mm_s_q16(int32_t rate_mm_s2, uint32_t dt_ms)
{
    /* mm/s^2 * ms / 1000 = mm/s */
    return step_q16(rate_mm_s2, dt_ms, 1000);
}

int32_t kin_step_rad_s_q16(int32_t rate_mrad_s2, uint32_t dt_ms)
{
    /* mrad/s^2 * ms / 10^6 = rad/s */
    return step_q16(rate_mrad_s2, dt_ms, 1000000);
}

int32_t kin_approach(int32_t cur, int32_t target, int32_t max_step)
{
    SB_ASSERT(max_step >= 0);
    /* The distance in u32 is exact (< 2^32); cur +- max_step is only formed
     * when it lies strictly between cur and target, so it cannot overflow. */
    if (target > cur) {
        uint32_t d = (uint32_t)target - (uint32_t)cur;
        return d > (uint32_t)max_step ? cur + max_step : target;
    }
    if (target < cur) {
        uint32_t d = (uint32_t)cur - (uint32_t)target;
        return d > (uint32_t)max_step ? cur - max_step : target;
    }
    return cur;
}

void kin_ramp_steps(const kin_limits_t *lim, uint32_t dt_ms, kin_ramp_steps_t *out)
{
    SB_ASSERT(lim != NULL && out != NULL);
    out->acc_mm_s_q16 = kin_step_mm_s_q16(lim->accel_mm_s2, dt_ms);
    out->dec_mm_s_q16 = kin_step_mm_s_q16(lim->decel_mm_s2, dt_ms);
    out->ang_rad_s_q16 = kin_step_rad_s_q16(lim->ang_accel_mrad_s2, dt_ms);
}

void kin_ramp_apply(const kin_ramp_steps_t *st, int32_t *v_mm_s_q16, int32_t *w_rad_s_q16,
                    int32_t v_target_mm_s_q16, int32_t w_target_rad_s_q16)
{
    SB_ASSERT(st != NULL && v_mm_s_q16 != NULL && w_rad_s_q16 != NULL);
    int32_t v = *v_mm_s_q16;
    if (v != v_target_mm_s_q16) { /* at the target: no step */
        int32_t to = v_target_mm_s_q16;
        int32_t step = st->dec_mm_s_q16;
        if ((v > 0 && to < 0) || (v < 0 && to > 0)) {
            to = 0; /* KI-7 sign reversal: brake to zero first, stop there this step. */
        } else if (abs_u32(to) > abs_u32(v)) {
            step = st->acc_mm_s_q16;
        }
        *v_mm_s_q16 = kin_approach(v, to, step);
    }
    if (*w_rad_s_q16 != w_target_rad_s_q16) {
        *w_rad_s_q16 = kin_approach(*w_rad_s_q16, w_target_rad_s_q16, st->ang_rad_s_q16);
    }
}

void kin_ramp_step(const kin_limits_t *lim, int32_t *v_mm_s_q16, int32_t *w_rad_s_q16,
                   int32_t v_target_mm_s_q16, int32_t w_target_rad_s_q16, uint32_t dt_ms)
{
    SB_ASSERT(lim != NULL && v_mm_s_q16 != NULL && w_rad_s_q16 != NULL);
    kin_ramp_steps_t st;
    kin_ramp_steps(lim, dt_ms, &st);
    kin_ramp_apply(&st, v_mm_s_q16, w_rad_s_q16, v_target_mm_s_q16, w_target_rad_s_q16);
}
