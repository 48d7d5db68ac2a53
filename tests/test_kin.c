/* SPDX-License-Identifier: MIT */
/* Kinematics tests (behaviour.md §3). Expected values are from the spec's
 * worked examples (KI-2 E7, KI-5, protocol.md §12) or computed by hand in the
 * comments; none is taken from the code under test. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "proto/sb_defs.h"
#include "slambase/kin.h"
#include "slambase/sb_div.h"

#define R118_Q16 (118 * 65536)
#define MM_S(x) ((int32_t)((x) * 65536))

static kin_limits_t defaults(void)
{
    kin_limits_t l = {500, 2000, 800, 1000, 1500, 3000, 4000};
    return l;
}

/* ---- KI-2 ---------------------------------------------------------------- */

static void test_KI_2_vx_0x3333_is_13107000_mm_s_q16(void **state)
{
    (void)state;
    /* protocol §12: 0x3333 -> 13107000 = 199.997 mm/s */
    assert_int_equal(kin_vx_m_s_q16_to_mm_s_q16(0x3333), 13107000);
    /* -0.1 m/s = 0xFFFFE666 = -6554 -> -6554000 */
    assert_int_equal(kin_vx_m_s_q16_to_mm_s_q16(-6554), -6554000);
    /* saturation: 32767 m/s does not fit in mm/s Q16 */
    assert_int_equal(kin_vx_m_s_q16_to_mm_s_q16(INT32_MAX), INT32_MAX);
    assert_int_equal(kin_vx_m_s_q16_to_mm_s_q16(INT32_MIN), INT32_MIN);
    /* largest exact value: 2147483 * 1000 = 2147483000 */
    assert_int_equal(kin_vx_m_s_q16_to_mm_s_q16(2147483), 2147483000);
    assert_int_equal(kin_vx_m_s_q16_to_mm_s_q16(2147484), INT32_MAX);
}

static void test_KI_2_E7_inverse_kinematics(void **state)
{
    (void)state;
    int32_t w[2];
    kin_inverse(kin_vx_m_s_q16_to_mm_s_q16(0x3333), 0x8000, R118_Q16, w);
    assert_int_equal(w[0], 0x008CFF38); /* 140.997 mm/s */
    assert_int_equal(w[1], 0x0102FF38); /* 258.997 mm/s */
    /* mirrored turn */
    kin_inverse(13107000, -0x8000, R118_Q16, w);
    assert_int_equal(w[0], 0x0102FF38);
    assert_int_equal(w[1], 0x008CFF38);
}

static void test_KI_2_wR_rounding_half_up(void **state)
{
    (void)state;
    int32_t w[2];
    /* R = 0.5 mm (32768): w*R = w/2 LSB. (w*R + 2^15) >> 16 rounds half up */
    kin_inverse(0, 1, 32768, w); /* 0.5 -> 1 */
    assert_int_equal(w[1], 1);
    assert_int_equal(w[0], -1);
    kin_inverse(0, -1, 32768, w); /* -0.5 -> 0 (half up, like the shift) */
    assert_int_equal(w[1], 0);
    assert_int_equal(w[0], 0);
    kin_inverse(0, -3, 32768, w); /* -1.5 -> -1 */
    assert_int_equal(w[1], -1);
    assert_int_equal(w[0], 1);
    /* R = 0.25 mm (16384): w = -3 -> -0.75 -> -1 */
    kin_inverse(0, -3, 16384, w);
    assert_int_equal(w[1], -1);
}

static void test_KI_2_inverse_saturates(void **state)
{
    (void)state;
    int32_t w[2];
    /* v near the top, w*R = 59 mm/s: right wheel saturates, left does not */
    kin_inverse(INT32_MAX - 10, 0x8000, R118_Q16, w);
    assert_int_equal(w[1], INT32_MAX);
    assert_int_equal(w[0], INT32_MAX - 10 - 59 * 65536);
    kin_inverse(INT32_MIN, INT32_MAX, 1000 * 65536, w);
    assert_int_equal(w[0], INT32_MIN);
    assert_int_equal(w[1], INT32_MAX);
}

/* ---- KI-6 ---------------------------------------------------------------- */

static void test_KI_6_forward_kinematics(void **state)
{
    (void)state;
    const int32_t wheels[2] = {0x008CFF38, 0x0102FF38};
    int32_t v = 0;
    int32_t om = 0;
    kin_forward(wheels, R118_Q16, &v, &om);
    assert_int_equal(v, 13107000);
    assert_int_equal(om, 0x8000);
    /* 100 / -100 mm/s, R 118: w = -200 / 236 = -0.847458 rad/s = -55538.98 */
    const int32_t spin[2] = {MM_S(100), MM_S(-100)};
    kin_forward(spin, R118_Q16, &v, &om);
    assert_int_equal(v, 0);
    assert_int_equal(om, -55539);
    /* (1 + 2) / 2 = 1.5 -> 2; (-1 + -2) / 2 -> -2 */
    const int32_t odd[2] = {1, 2};
    kin_forward(odd, R118_Q16, &v, &om);
    assert_int_equal(v, 2);
    const int32_t odd_n[2] = {-1, -2};
    kin_forward(odd_n, R118_Q16, &v, &om);
    assert_int_equal(v, -2);
    /* extremes do not overflow */
    const int32_t ext[2] = {INT32_MIN, INT32_MAX};
    kin_forward(ext, 25 * 65536, &v, &om);
    assert_int_equal(v, -1);         /* -0.5: ties away from zero */
    assert_int_equal(om, 85899346);  /* (2^32 - 1) / 50 mm = 85899345.9 */
    /* w saturates: 2^32 mm/s Q16 over a 1 mm half track */
    kin_forward(ext, 65536, &v, &om);
    assert_int_equal(om, INT32_MAX);
}

/* ---- KI-4 / KI-5 ----------------------------------------------------------- */

static void test_KI_4_clamp_body(void **state)
{
    (void)state;
    kin_limits_t l = defaults();
    int32_t v = MM_S(600);
    int32_t om = 3 * 65536;
    kin_clamp_body(&l, &v, &om);
    assert_int_equal(v, MM_S(500));
    assert_int_equal(om, 131072); /* 2000 mrad/s */
    v = MM_S(-600);
    om = -3 * 65536;
    kin_clamp_body(&l, &v, &om);
    assert_int_equal(v, MM_S(-500));
    assert_int_equal(om, -131072);
    /* inside the limits: unchanged */
    v = MM_S(499);
    om = 131071;
    kin_clamp_body(&l, &v, &om);
    assert_int_equal(v, MM_S(499));
    assert_int_equal(om, 131071);
    /* 1234 mrad/s = 80871.42 rad/s Q16: clamp toward zero -> 80871 */
    l.w_max_mrad_s = 1234;
    om = INT32_MIN;
    v = INT32_MAX;
    kin_clamp_body(&l, &v, &om);
    assert_int_equal(om, -80871);
    assert_int_equal(v, MM_S(500));
}

static void test_KI_5_wheel_limit_spec_example(void **state)
{
    (void)state;
    kin_limits_t l = defaults();
    l.v_max_mm_s = 700;
    /* vx 0.7 m/s = round(0.7 * 65536) = 45875 -> 699.997 mm/s; w 2 rad/s */
    int32_t v = kin_vx_m_s_q16_to_mm_s_q16(45875);
    int32_t om = 2 * 65536;
    kin_clamp_body(&l, &v, &om);
    assert_int_equal(v, 45875000);
    assert_int_equal(om, 131072);
    int32_t w[2];
    kin_inverse(v, om, R118_Q16, w);
    /* wR = 236 mm/s: vl = 463.997, vr = 935.997 */
    assert_int_equal(w[0], 45875000 - 236 * 65536);
    assert_int_equal(w[1], 45875000 + 236 * 65536);
    kin_clamp_wheels(l.wheel_max_mm_s, w);
    /* by hand: 800 / 935.997 * 463.997 = 396.5799 mm/s (spec: 396.6) */
    assert_int_equal(w[1], MM_S(800));
    assert_true(fabs(w[0] / 65536.0 - 396.5799) < 0.001);
    /* curvature kept: vl / vr unchanged to 1e-6 */
    assert_true(fabs(w[0] / (double)w[1] - 463.99700 / 935.99700) < 1e-6);
}

static void test_KI_5_wheel_limit_negative_and_within(void **state)
{
    (void)state;
    int32_t w[2] = {MM_S(-1600), MM_S(400)};
    kin_clamp_wheels(800, w);
    assert_int_equal(w[0], MM_S(-800));
    assert_int_equal(w[1], MM_S(200));
    int32_t in[2] = {MM_S(800), MM_S(-800)}; /* exactly at the limit */
    kin_clamp_wheels(800, in);
    assert_int_equal(in[0], MM_S(800));
    assert_int_equal(in[1], MM_S(-800));
    int32_t ext[2] = {INT32_MIN, INT32_MAX};
    kin_clamp_wheels(3000, ext);
    assert_int_equal(ext[0], MM_S(-3000));
    assert_int_equal(ext[1], MM_S(3000) - 1); /* 2^31-1 over 2^31, toward 0 */
}

/* ---- KI-7 ---------------------------------------------------------------- */

static void test_KI_7_step_sizes_at_10ms(void **state)
{
    (void)state;
    assert_int_equal(kin_step_mm_s_q16(1000, 10U), 655360);  /* 10 mm/s */
    assert_int_equal(kin_step_mm_s_q16(1500, 10U), 983040);  /* 15 mm/s */
    assert_int_equal(kin_step_mm_s_q16(3000, 10U), 1966080); /* 30 mm/s */
    assert_int_equal(kin_step_rad_s_q16(4000, 10U), 2621);   /* 0.04 rad/s = 2621.44 */
    assert_int_equal(kin_step_mm_s_q16(1000, 0U), 0);
    assert_int_equal(kin_step_rad_s_q16(1, 1U), 1); /* never a zero step */
}

static void test_KI_7_accel_and_decel_per_tick(void **state)
{
    (void)state;
    kin_limits_t l = defaults();
    int32_t v = 0;
    int32_t om = 0;
    kin_ramp_step(&l, &v, &om, MM_S(500), 0, 10U);
    assert_int_equal(v, 655360);
    kin_ramp_step(&l, &v, &om, MM_S(500), 0, 10U);
    assert_int_equal(v, 2 * 655360);
    /* 50 steps reach 500 mm/s and stop there */
    for (int i = 0; i < 60; i++) {
        kin_ramp_step(&l, &v, &om, MM_S(500), 0, 10U);
    }
    assert_int_equal(v, MM_S(500));
    /* shrinking |v| uses decel: 15 mm/s per tick */
    kin_ramp_step(&l, &v, &om, 0, 0, 10U);
    assert_int_equal(v, MM_S(485));
    kin_ramp_step(&l, &v, &om, MM_S(480), 0, 10U);
    assert_int_equal(v, MM_S(480)); /* never overshoots */
    /* backward: growing |v| in the negative direction uses accel */
    v = MM_S(-100);
    kin_ramp_step(&l, &v, &om, MM_S(-500), 0, 10U);
    assert_int_equal(v, MM_S(-110));
    kin_ramp_step(&l, &v, &om, 0, 0, 10U);
    assert_int_equal(v, MM_S(-95));
}

static void test_KI_7_sign_reversal_passes_through_zero(void **state)
{
    (void)state;
    kin_limits_t l = defaults();
    int32_t v = MM_S(5);
    int32_t om = 0;
    /* 5 mm/s -> -500: decelerate to exactly zero (not -10 mm/s) ... */
    kin_ramp_step(&l, &v, &om, MM_S(-500), 0, 10U);
    assert_int_equal(v, 0);
    /* ... then accelerate at 10 mm/s per tick */
    kin_ramp_step(&l, &v, &om, MM_S(-500), 0, 10U);
    assert_int_equal(v, MM_S(-10));
    /* from +100: 15 mm/s decel steps: 85 70 ... 10 then 0, never negative */
    v = MM_S(100);
    int steps = 0;
    while (v > 0) {
        kin_ramp_step(&l, &v, &om, MM_S(-300), 0, 10U);
        assert_true(v >= 0);
        steps++;
    }
    assert_int_equal(steps, 7); /* ceil(100 / 15) */
    kin_ramp_step(&l, &v, &om, MM_S(-300), 0, 10U);
    assert_int_equal(v, MM_S(-10));
}

static void test_KI_7_angular_rate_limit(void **state)
{
    (void)state;
    kin_limits_t l = defaults();
    int32_t v = 0;
    int32_t om = 0;
    kin_ramp_step(&l, &v, &om, 0, 131072, 10U);
    assert_int_equal(om, 2621);
    kin_ramp_step(&l, &v, &om, 0, -131072, 10U);
    assert_int_equal(om, 0);
    kin_ramp_step(&l, &v, &om, 0, -131072, 10U);
    assert_int_equal(om, -2621);
    kin_ramp_step(&l, &v, &om, 0, -2000, 10U); /* close target: land on it */
    assert_int_equal(om, -2000);
}

static void test_KI_approach_bounds(void **state)
{
    (void)state;
    assert_int_equal(kin_approach(0, 100, 30), 30);
    assert_int_equal(kin_approach(0, 100, 300), 100);
    assert_int_equal(kin_approach(0, -100, 30), -30);
    assert_int_equal(kin_approach(-5, -5, 30), -5);
    assert_int_equal(kin_approach(5, 7, 0), 5);
    /* full range: no overflow */
    assert_int_equal(kin_approach(INT32_MIN, INT32_MAX, INT32_MAX), -1);
    assert_int_equal(kin_approach(INT32_MAX, INT32_MIN, INT32_MAX), 0);
    /* QUICK stop per wheel: 3000 mm/s^2 at 10 ms from 100 mm/s */
    int32_t s = kin_step_mm_s_q16(3000, 10U);
    assert_int_equal(kin_approach(MM_S(100), 0, s), MM_S(70));
}

/* The 64 by 32-bit division used instead of libgcc, checked against the
 * host's native 64-bit '/' on edges and on pseudo-random operands of every
 * magnitude (the quotient saturates at UINT32_MAX when it needs 33+ bits). */
static uint64_t lcg_state = 0x243F6A8885A308D3u;
static uint64_t lcg64(void)
{
    lcg_state = lcg_state * 6364136223846793005u + 1442695040888963407u;
    return lcg_state;
}

static uint32_t ref_udiv_sat(uint64_t n, uint32_t d)
{
    uint64_t q = n / d;
    return q > UINT32_MAX ? UINT32_MAX : (uint32_t)q;
}

static void test_udiv_u64_u32_matches_native(void **state)
{
    (void)state;
    static const uint64_t ns[] = {0u, 1u, 999u, 0xFFFFFFFFu, 0x100000000u, 0x1FFFFFFFFu,
                                  0x7FFFFFFFFFFFFFFFu, 0xFFFFFFFFFFFFFFFFu,
                                  0xFFFFFFFEFFFFFFFFu, 0x0000FFFF00000000u,
                                  0x00007FFF80000000u, 0x8000000000000000u};
    static const uint32_t ds[] = {1u, 2u, 3u, 125u, 1000u, 0xFFFFu, 0x10000u, 0x10001u,
                                  15625u, 1000000u, 0x7FFFFFFFu, 0x80000000u, 0x80000001u,
                                  0xFFFFFFFEu, 0xFFFFFFFFu};
    for (size_t i = 0; i < SB_ARRAY_LEN(ns); i++) {
        for (size_t k = 0; k < SB_ARRAY_LEN(ds); k++) {
            assert_int_equal(sb_udiv_u64_u32_sat(ns[i], ds[k]), ref_udiv_sat(ns[i], ds[k]));
            /* the full 64-bit quotient (odometry's division) */
            assert_true(sb_udiv_u64(ns[i], ds[k]) == ns[i] / ds[k]);
        }
    }
    /* exact quotients with the largest remainders: q * d + d - 1 */
    for (size_t k = 0; k < SB_ARRAY_LEN(ds); k++) {
        uint64_t n = (uint64_t)0xFFFFFFFFu * ds[k] + (ds[k] - 1u);
        assert_int_equal(sb_udiv_u64_u32_sat(n, ds[k]), 0xFFFFFFFFu);
        assert_int_equal(sb_udiv_u64_u32_sat(n + 1u, ds[k]), UINT32_MAX);
    }
    for (unsigned i = 0; i < 200000u; i++) {
        uint64_t n = lcg64() >> (lcg64() % 64u);
        uint32_t d = (uint32_t)(lcg64() >> 32) >> (lcg64() % 32u);
        if (d == 0u) {
            d = 1u;
        }
        /* mostly quotients below 2^32: n < d * 2^32 */
        if ((i & 1u) != 0u && (n >> 32) >= d) {
            n %= (uint64_t)d << 32;
        }
        assert_int_equal(sb_udiv_u64_u32_sat(n, d), ref_udiv_sat(n, d));
        assert_true(sb_udiv_u64(n, d) == n / d);
    }
}

/* sb_udiv_u64_small and sb_sdiv_s64_sat against the host's division. */
static void test_small_and_signed_divisions_match_native(void **state)
{
    (void)state;
    static const int64_t ns[] = {0, 1, -1, 999, -1000, INT64_MAX, INT64_MIN, INT64_MIN + 1,
                                 (int64_t)1 << 49, -((int64_t)1 << 49), 0x7FFFFFFF, -0x80000000LL};
    static const uint32_t bs[] = {0u, 1u, 500u, 0x7FFFFFFFu, 0xFFFFFFFFu};
    static const uint32_t ds[] = {1u, 2u, 1000u, 0xFFFFu, 0x10000u, 3276800u, 0xFFFFFFFFu};
    for (unsigned i = 0; i < 400000u; i++) {
        int64_t n = i < 420u ? ns[i % SB_ARRAY_LEN(ns)]
                             : (int64_t)(lcg64() >> (lcg64() % 64u)) * ((i & 1u) != 0u ? -1 : 1);
        uint32_t b = i < 420u ? bs[(i / 12u) % SB_ARRAY_LEN(bs)] : (uint32_t)lcg64() >> (lcg64() % 32u);
        uint32_t d = i < 420u ? ds[(i / 60u) % SB_ARRAY_LEN(ds)]
                              : (uint32_t)(lcg64() >> 32) >> (lcg64() % 32u);
        if (d == 0u) {
            d = 1u;
        }
        uint64_t m = (n < 0 ? 0u - (uint64_t)n : (uint64_t)n) + b;
        uint64_t q = m / d;
        int32_t want;
        if (n < 0) {
            want = q >= 0x80000000u ? INT32_MIN : -(int32_t)q;
        } else {
            want = q > (uint64_t)INT32_MAX ? INT32_MAX : (int32_t)q;
        }
        assert_int_equal(sb_sdiv_s64_sat(n, b, d), want);
        uint32_t ds16 = (d & 0xFFFFu) != 0u ? (d & 0xFFFFu) : 1u;
        assert_true(sb_udiv_u64_small((uint64_t)n, ds16) == (uint64_t)n / ds16);
    }
}

static int32_t ref_sat(int64_t x)
{
    return x > INT32_MAX ? INT32_MAX : (x < INT32_MIN ? INT32_MIN : (int32_t)x);
}

/* kin_forward, kin_clamp_wheels and the ramp steps against the formulas
 * with the host's 64-bit division (the firmware avoids it). */
static void test_kin_divisions_match_native(void **state)
{
    (void)state;
    for (unsigned i = 0; i < 50000u; i++) {
        int32_t wh[2] = {(int32_t)(uint32_t)lcg64(), (int32_t)(uint32_t)lcg64()};
        if ((i & 3u) != 0u) {
            wh[0] >>= lcg64() % 31u;
            wh[1] >>= lcg64() % 31u;
        }
        int32_t r = (int32_t)((uint32_t)lcg64() >> (1u + lcg64() % 31u));
        if (r <= 0) {
            r = 1;
        }
        int32_t v = 0;
        int32_t w = 0;
        kin_forward(wh, r, &v, &w);
        int64_t num = ((int64_t)wh[1] - wh[0]) * 65536;
        int64_t den = 2 * (int64_t)r;
        int64_t ref_w = num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
        assert_int_equal(w, ref_sat(ref_w));

        int32_t wmax = (int32_t)((uint32_t)lcg64() >> (1u + lcg64() % 31u));
        int32_t cw[2] = {wh[0], wh[1]};
        kin_clamp_wheels(wmax, cw);
        int64_t lim = (int64_t)wmax * 65536;
        int64_t m = SB_MAX(llabs((long long)wh[0]), llabs((long long)wh[1]));
        for (unsigned k = 0; k < 2u; k++) {
            int32_t ref = m <= lim ? wh[k] : ref_sat(((int64_t)wh[k] * lim) / m);
            assert_int_equal(cw[k], ref);
        }

        int32_t rate = (int32_t)((uint32_t)lcg64() >> (1u + lcg64() % 31u));
        uint32_t dt = (uint32_t)lcg64() >> (17u + lcg64() % 15u); /* rate * dt * 2^16 < 2^63 */
        int64_t prod = (int64_t)rate * (int64_t)dt * 65536;
        int64_t s1 = prod / 1000;
        int64_t s2 = prod / 1000000;
        int32_t e1 = rate <= 0 || dt == 0u ? 0 : (s1 < 1 ? 1 : ref_sat(s1));
        int32_t e2 = rate <= 0 || dt == 0u ? 0 : (s2 < 1 ? 1 : ref_sat(s2));
        assert_int_equal(kin_step_mm_s_q16(rate, dt), e1);
        assert_int_equal(kin_step_rad_s_q16(rate, dt), e2);

        /* body clamp: |v| <= v_max * 2^16, |w| <= floor(w_max * 2^16 / 1000) */
        kin_limits_t bl = defaults();
        bl.v_max_mm_s = (int32_t)((uint32_t)lcg64() >> (1u + lcg64() % 31u));
        bl.w_max_mrad_s = (int32_t)((uint32_t)lcg64() >> (1u + lcg64() % 31u));
        int32_t bv = wh[0];
        int32_t bw = wh[1];
        kin_clamp_body(&bl, &bv, &bw);
        int64_t vl = (int64_t)bl.v_max_mm_s * 65536;
        int64_t wl = ((int64_t)bl.w_max_mrad_s * 65536) / 1000;
        assert_int_equal(bv, wh[0] > vl ? vl : (wh[0] < -vl ? -vl : wh[0]));
        assert_int_equal(bw, wh[1] > wl ? wl : (wh[1] < -wl ? -wl : wh[1]));
    }
    /* the edges: a limit of exactly 2^31 - 1 clamps INT32_MIN, 2^31 does not */
    kin_limits_t big = defaults();
    big.v_max_mm_s = 32768; /* 2^31 */
    big.w_max_mrad_s = INT32_MAX;
    int32_t v = INT32_MIN;
    int32_t w = INT32_MIN;
    kin_clamp_body(&big, &v, &w);
    assert_int_equal(v, INT32_MIN);
    assert_int_equal(w, INT32_MIN);
    big.v_max_mm_s = 32767;
    big.w_max_mrad_s = 32767; /* floor(32767 * 65536 / 1000) = 2147418 */
    v = INT32_MIN;
    w = INT32_MAX;
    kin_clamp_body(&big, &v, &w);
    assert_int_equal(v, -(32767 * 65536));
    assert_int_equal(w, 2147418);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_KI_2_vx_0x3333_is_13107000_mm_s_q16),
        cmocka_unit_test(test_KI_2_E7_inverse_kinematics),
        cmocka_unit_test(test_KI_2_wR_rounding_half_up),
        cmocka_unit_test(test_KI_2_inverse_saturates),
        cmocka_unit_test(test_KI_6_forward_kinematics),
        cmocka_unit_test(test_KI_4_clamp_body),
        cmocka_unit_test(test_KI_5_wheel_limit_spec_example),
        cmocka_unit_test(test_KI_5_wheel_limit_negative_and_within),
        cmocka_unit_test(test_KI_7_step_sizes_at_10ms),
        cmocka_unit_test(test_KI_7_accel_and_decel_per_tick),
        cmocka_unit_test(test_KI_7_sign_reversal_passes_through_zero),
        cmocka_unit_test(test_KI_7_angular_rate_limit),
        cmocka_unit_test(test_KI_approach_bounds),
        cmocka_unit_test(test_udiv_u64_u32_matches_native),
        cmocka_unit_test(test_small_and_signed_divisions_match_native),
        cmocka_unit_test(test_kin_divisions_match_native),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
