/* SPDX-License-Identifier: MIT */
/* 64 by 32-bit division without libgcc (style.md §9). On the Cortex-M4 a
 * 64-bit '/' calls __aeabi_ldivmod (~700 bytes of __udivmoddi4 and 60-120
 * cycles); the M4 divides 32 bits in one UDIV, so two 32-bit UDIVs on
 * 16-bit digits give the same quotient (Hacker's Delight, divlu). One
 * place for every 64-bit division of the firmware (odometry, kinematics,
 * power), defined once in src/sb_div.c. */
#ifndef SLAMBASE_SB_DIV_H
#define SLAMBASE_SB_DIV_H

#include <stdint.h>

/* The full 64-bit quotient n / d, 1 <= d < 2^16, any n: the high word's
 * quotient (one UDIV), then the saturating division below of its remainder
 * and the low word (exact: that quotient is < 2^32). */
uint64_t sb_udiv_u64_small(uint64_t n, uint32_t d);

/* The full 64-bit quotient n / d for any n and d >= 1: small divisors as
 * above, larger ones bit by bit (64 fixed steps). */
uint64_t sb_udiv_u64(uint64_t n, uint32_t d);

/* floor(n / d) for d >= 1, or UINT32_MAX when the quotient is >= 2^32
 * (callers saturate anyway). Exact: no rounding, no libgcc call. */
uint32_t sb_udiv_u64_u32_sat(uint64_t n, uint32_t d);

/* sign(n) * floor((|n| + bias) / d) saturated at the s32 limits, d >= 1:
 * the signed rounded quotients of kinematics and odometry (bias = d / 2
 * rounds to nearest, ties away from zero, for even d). Any n, bias. */
int32_t sb_sdiv_s64_sat(int64_t n, uint32_t bias, uint32_t d);

#endif
