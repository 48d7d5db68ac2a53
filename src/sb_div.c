/* SPDX-License-Identifier: MIT */
/* 64 by 32-bit division without libgcc (slambase/sb_div.h, style.md §9). */
#include "slambase/sb_div.h"

#include <stdbool.h>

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
    /* the high word's quotient, then its remainder r < d above the low word
     * (a quotient < 2^32: the saturating division is exact) */
    uint32_t hi = (uint32_t)(n >> 32);
    uint32_t q1 = hi / d;
    uint32_t r = hi - q1 * d;
    return ((uint64_t)q1 << 32) | sb_udiv_u64_u32_sat(((uint64_t)r << 32) | (uint32_t)n, d);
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
    /* un: the partial remainder (< v), lo: the digits still to bring down */
    uint32_t un = s == 0u ? u1 : (u1 << s) | (u0 >> (32u - s));
    uint32_t lo = u0 << s;
    uint32_t q = 0u;
    for (unsigned i = 0u; i < 2u; i++) {
        uint32_t un1 = lo >> 16; /* the next digit */
        lo <<= 16;
        uint32_t qd = un / vn1;
        uint32_t rhat = un - qd * vn1;
        while (qd > 0xFFFFu || qd * vn0 > ((rhat << 16) | un1)) {
            qd--;
            rhat += vn1;
            if (rhat > 0xFFFFu) {
                break;
            }
        }
        un = (un << 16) + un1 - qd * v; /* mod 2^32: the true value is < v */
        q = (q << 16) | qd;
    }
    return q;
}

int32_t sb_sdiv_s64_sat(int64_t n, uint32_t bias, uint32_t d)
{
    bool neg = n < 0;
    /* |n| <= 2^63: the biased magnitude fits */
    uint64_t m = (neg ? 0u - (uint64_t)n : (uint64_t)n) + bias;
    uint32_t q = sb_udiv_u64_u32_sat(m, d);
    uint32_t lim = neg ? 0x80000000u : 0x7FFFFFFFu;
    if (q > lim) {
        q = lim;
    }
    q = neg ? 0u - q : q;
    /* two's complement reinterpretation without an implementation-defined
     * conversion (compiles to nothing) */
    return q <= 0x7FFFFFFFu ? (int32_t)q : -(int32_t)(~q) - 1;
}
