/* SPDX-License-Identifier: MIT */
/* Shared helpers of the fuzz targets (docs/quality.md). Each target is one
 * int LLVMFuzzerTestOneInput(const uint8_t *, size_t); it is linked with
 * libFuzzer (SB_FUZZ=ON, clang) or with replay_main.c (every build), which
 * runs it over the stored corpus as a CTest test. Invariant violations
 * abort(), so both libFuzzer and the replay report them as crashes. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Inputs longer than this are ignored (libFuzzer -max_len default 4096). */
#define FZ_MAX_INPUT 4096u

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define FZ_CHECK(cond)                                                           \
    do {                                                                         \
        if (!(cond)) {                                                           \
            fprintf(stderr, "fuzz invariant failed: %s (%s:%d)\n", #cond, __FILE__, \
                    __LINE__);                                                   \
            abort();                                                             \
        }                                                                        \
    } while (0)

static inline uint8_t fz_xor(const uint8_t *p, size_t n)
{
    uint8_t x = 0;
    for (size_t i = 0; i < n; i++) {
        x = (uint8_t)(x ^ p[i]);
    }
    return x;
}

/* True when needle[0..n) occurs in hay[0..hn). */
static inline bool fz_contains(const uint8_t *hay, size_t hn, const uint8_t *needle, size_t n)
{
    if (n == 0u) {
        return true;
    }
    for (size_t i = 0; i + n <= hn; i++) {
        if (hay[i] == needle[0] && memcmp(&hay[i], needle, n) == 0) {
            return true;
        }
    }
    return false;
}

/* Independent frame check (protocol.md §2): if a well-formed frame (FLAG
 * 0x10/0x50, LEN >= 1, long LEN <= 509, correct XOR) starts at p[0] and fits
 * in n bytes, returns its size and sets *hdr (2 short, 3 long) and *len. */
static inline size_t fz_frame_at(const uint8_t *p, size_t n, size_t *hdr, size_t *len)
{
    if (n < 3u || (p[0] != 0x10u && p[0] != 0x50u)) {
        return 0;
    }
    size_t h = p[0] == 0x50u ? 3u : 2u;
    if (n < h + 1u) {
        return 0;
    }
    size_t l = p[1];
    if (h == 3u) {
        l |= (size_t)p[2] << 8;
    }
    if (l == 0u || (h == 3u && l > 509u) || h + l + 1u > n) {
        return 0;
    }
    size_t total = h + l + 1u;
    if (fz_xor(p, total - 1u) != p[total - 1u]) {
        return 0;
    }
    *hdr = h;
    *len = l;
    return total;
}

#endif
