/* SPDX-License-Identifier: MIT */
/* 64 by 32-bit division without libgcc (slambase/sb_div.h, style.md §9). */
#include "slambase/sb_div.h"

/* Leading zero bits of x, x != 0. */
static unsigned sb_nlz32(uint32_t x)
{
#if defined(__GNUC__) || defined(__clang__)
    return (unsigned)__builtin_clz(x);
#else
    unsigned n = 0;
    while ((x & 0x80000000u) == 0u) {
        x <<= 1;
        n++;
    }
    return n;
#endif
}

uint64_t sb_udiv_u64_small(uint64_t n, uint32_t d)
{
    /* schoolbook long division in base 2^16 on 32-bit words (every partial
     * dividend is < d * 2^16 <= 2^32) */
    uint32_t hi = (uint32_t)(n >> 32);
    uint32_t lo = (uint32_t)n;
    uint32_t q2 = hi / d;
    uint32_t r = hi - q2 * d;
    uint32_t t = (r << 16) | (lo >> 16);
    uint32_t q1 = t / d; /* < 2^16 */
    r = t - q1 * d;
    t = (r << 16) | (lo & 0xFFFFU);
    uint32_t q0 = t / d; /* < 2^16 */
    return ((uint64_t)q2 << 32) | ((uint64_t)q1 << 16) | (uint64_t)q0;
}

uint64_t sb_udiv_u64(uint64_t n, uint32_t d)
{
    if (d <= 0xFFFFU) {
        return sb_udiv_u64_small(n, d);
    }
    /* bit by bit, 64 fixed steps */
    uint64_t q = 0U;
    uint64_t r = 0U;
    for (unsigned i = 64U; i-- > 0U;) {
        r = (r << 1) | ((n >> i) & 1U);
        q <<= 1;
        if (r >= d) {
            r -= d;
            q |= 1U;
        }
    }
    return q;
}

uint32_t sb_udiv_u64_u32_sat(uint64_t n, uint32_t d)
{
    uint32_t u1 = (uint32_t)(n >> 32);
    uint32_t u0 = (uint32_t)n;
    if (u1 >= d) {
        return UINT32_MAX; /* quotient >= 2^32 (d == 0 is not allowed) */
    }
    if (u1 == 0u) {
        return u0 / d;
    }
    /* Normalise d (top bit set), divide the 3-digit (base 2^16) numerator
     * u1:u0 by the 2-digit divisor, one estimated digit at a time. */
    unsigned s = sb_nlz32(d);
    uint32_t v = d << s;
    uint32_t vn1 = v >> 16;
    uint32_t vn0 = v & 0xFFFFu;
    if (vn1 == 0u) {
        return UINT32_MAX; /* unreachable (v has its top bit set); for the analyser */
    }
    uint32_t un32 = s == 0u ? u1 : (u1 << s) | (u0 >> (32u - s));
    uint32_t un10 = u0 << s;
    uint32_t un1 = un10 >> 16;
    uint32_t un0 = un10 & 0xFFFFu;

    uint32_t q1 = un32 / vn1;
    uint32_t rhat = un32 - q1 * vn1;
    while (q1 > 0xFFFFu || q1 * vn0 > ((rhat << 16) | un1)) {
        q1--;
        rhat += vn1;
        if (rhat > 0xFFFFu) {
            break;
        }
    }
    uint32_t un21 = (un32 << 16) + un1 - q1 * v; /* mod 2^32: the true value is < v */

    uint32_t q0 = un21 / vn1;
    rhat = un21 - q0 * vn1;
    while (q0 > 0xFFFFu || q0 * vn0 > ((rhat << 16) | un0)) {
        q0--;
        rhat += vn1;
        if (rhat > 0xFFFFu) {
            break;
        }
    }
    return (q1 << 16) | q0;
}
