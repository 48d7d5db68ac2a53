/* SPDX-License-Identifier: MIT */
/* Velocity kinematics, limits and ramps of a differential-drive base
 * (behaviour.md §3, KI-1 ... KI-7).
 *
 * Contract for every function here:
 *  - pure integer arithmetic (64-bit intermediates, explicit rounding,
 *    saturation at the s32 limits), no floating point, no heap, no clock;
 *  - reentrant, callable from the control loop (not meant for ISRs, but safe);
 *  - O(1): a handful of 64-bit multiplies/divides, no loops;
 *  - pointers are owned by the caller and must be non-NULL (SB_ASSERT).
 *
 * Units: body speed v in mm/s Q16, angular speed w in rad/s Q16 (CCW positive),
 * wheel speeds in mm/s Q16 (positive = forward), half track R in mm Q16.
 * Index convention for wheel arrays: [0] = left, [1] = right. */
#ifndef SLAMBASE_KIN_H
#define SLAMBASE_KIN_H

#include <stdint.h>

/* Limits from persistent configuration (behaviour.md §10), integer units as
 * named. All values must be > 0 (SB_ASSERT in the functions that use them). */
typedef struct {
    int32_t v_max_mm_s;        /* KI-4 body limit, default 500 */
    int32_t w_max_mrad_s;      /* KI-4, default 2000 */
    int32_t wheel_max_mm_s;    /* KI-5, default 800 */
    int32_t accel_mm_s2;       /* KI-7, 1000 */
    int32_t decel_mm_s2;       /* KI-7, 1500 */
    int32_t quick_decel_mm_s2; /* QUICK stop, 3000 */
    int32_t ang_accel_mrad_s2; /* KI-7, 4000 */
} kin_limits_t;

/* m/s Q16 -> mm/s Q16: x1000, saturating at the s32 limits (protocol §12). */
int32_t kin_vx_m_s_q16_to_mm_s_q16(int32_t vx_m_s_q16);

/* KI-2 inverse kinematics: vl = v - wR, vr = v + wR with
 * wR = (w_q16 * R_mm_q16 + 2^15) >> 16 (round half up, computed as a floor
 * division, not a shift of a negative number). Results saturate at s32.
 * out: wheel_mm_s_q16[0] = left, [1] = right. */
void kin_inverse(int32_t v_mm_s_q16, int32_t w_rad_s_q16, int32_t half_track_mm_q16,
                 int32_t wheel_mm_s_q16[2]);

/* KI-6 forward kinematics: v = (vl + vr) / 2, w = (vr - vl) / (2R), both
 * rounded to nearest (ties away from zero) and saturated.
 * half_track_mm_q16 > 0. */
void kin_forward(const int32_t wheel_mm_s_q16[2], int32_t half_track_mm_q16,
                 int32_t *v_mm_s_q16, int32_t *w_rad_s_q16);

/* KI-4: clamp |v| <= v_max_mm_s and |w| <= w_max_mrad_s (converted to rad/s
 * Q16 rounding toward zero, so the limit is never exceeded). In/out. */
void kin_clamp_body(const kin_limits_t *lim, int32_t *v_mm_s_q16, int32_t *w_rad_s_q16);

/* kin_clamp_body in two steps, for limits fixed in advance: the KI-4 limits
 * in Q16 (v_max_mm_s, w_max_mrad_s >= 0; each at most 2^31, which leaves
 * every s32 unchanged), and the clamp of one value to [-limit, limit],
 * limit <= 2^31 (no division). */
typedef struct {
    uint32_t v_q16; /* mm/s Q16 */
    uint32_t w_q16; /* rad/s Q16 */
} kin_body_lim_t;

void kin_body_limits(int32_t v_max_mm_s, int32_t w_max_mrad_s, kin_body_lim_t *out);
int32_t kin_clamp_abs(int32_t x, uint32_t limit);

/* KI-5: if |vl| or |vr| exceeds wheel_max_mm_s, scale both by the same factor
 * wheel_max / max(|vl|, |vr|) (products rounded toward zero, so the faster
 * wheel lands exactly on the limit and curvature is kept). In/out. */
void kin_clamp_wheels(int32_t wheel_max_mm_s, int32_t wheel_mm_s_q16[2]);

/* Largest speed change in one step of dt_ms at rate_mm_s2 (mm/s^2), in mm/s
 * Q16, rounded down but at least 1 LSB when rate and dt are non-zero.
 * Example: 1000 mm/s^2, 10 ms -> 655360 (10 mm/s). Saturates at INT32_MAX. */
int32_t kin_step_mm_s_q16(int32_t rate_mm_s2, uint32_t dt_ms);

/* As kin_step_mm_s_q16 for an angular rate in mrad/s^2, result in rad/s Q16.
 * Example: 4000 mrad/s^2, 10 ms -> 2621 (0.04 rad/s rounded down). */
int32_t kin_step_rad_s_q16(int32_t rate_mrad_s2, uint32_t dt_ms);

/* Move cur toward target by at most max_step (>= 0); never overshoots.
 * Works across the whole s32 range without overflow. Useful for per-wheel or
 * QUICK-stop ramps (kin_approach(v, 0, kin_step_mm_s_q16(quick, dt))). */
int32_t kin_approach(int32_t cur, int32_t target, int32_t max_step);

/* KI-7: one ramp step of dt_ms of the applied (v, w) toward the target.
 *  - |dv| <= accel_mm_s2 * dt while |v| grows, decel_mm_s2 * dt while it
 *    shrinks;
 *  - a sign reversal decelerates to exactly 0 first; a step that reaches 0
 *    ends there and acceleration in the new direction starts next step;
 *  - |dw| <= ang_accel_mrad_s2 * dt.
 * v, w are in/out (the applied values); targets are already limited. */
void kin_ramp_step(const kin_limits_t *lim, int32_t *v_mm_s_q16, int32_t *w_rad_s_q16,
                   int32_t v_target_mm_s_q16, int32_t w_target_rad_s_q16, uint32_t dt_ms);

/* The step sizes of kin_ramp_step() for one dt_ms, from kin_step_*_q16(). */
typedef struct {
    int32_t acc_mm_s_q16;
    int32_t dec_mm_s_q16;
    int32_t ang_rad_s_q16;
} kin_ramp_steps_t;

void kin_ramp_steps(const kin_limits_t *lim, uint32_t dt_ms, kin_ramp_steps_t *out);

/* kin_ramp_step() with precomputed steps (a fixed dt and fixed limits):
 * no division. */
void kin_ramp_apply(const kin_ramp_steps_t *st, int32_t *v_mm_s_q16, int32_t *w_rad_s_q16,
                    int32_t v_target_mm_s_q16, int32_t w_target_rad_s_q16);

#endif
