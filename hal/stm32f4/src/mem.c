/* SPDX-License-Identifier: MIT */
/* memcpy, memmove, memset and memcmp for the image: newlib-nano's
 * versions are tuned for speed and cost 824 B of flash together; these
 * cost about a fifth of that and keep a word loop where source and
 * destination share their alignment (the deframer's compaction and the
 * TX queue's move are such copies). memcpy is memmove: one body.
 *
 * Built without LTO and without loop-to-call pattern matching
 * (CMakeLists.txt): the compiler must not turn these loops back into
 * calls to themselves. With SB_MCU_FAKE (host unit test) the functions
 * get a stm32_ prefix so that they do not replace the host's libc. */
#include <stddef.h>
#include <stdint.h>

#ifdef SB_MCU_FAKE
#define MEM_FN(name) stm32_##name
#else
#define MEM_FN(name) name
#endif

typedef uint32_t __attribute__((may_alias)) mem_word_t;

/* GCC would recognise the loops as memcpy/memset again: not here. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-tree-loop-distribute-patterns")
#endif

void *MEM_FN(memmove)(void *dst, const void *src, size_t n);
void *MEM_FN(memcpy)(void *restrict dst, const void *restrict src, size_t n);
void *MEM_FN(memset)(void *dst, int c, size_t n);
int MEM_FN(memcmp)(const void *a, const void *b, size_t n);

void *MEM_FN(memmove)(void *dst, const void *src, size_t n)
{
    uint8_t *d = dst;
    const uint8_t *s = src;
    if ((uintptr_t)d - (uintptr_t)s >= n) {
        /* Forward: d below s, or no overlap (the difference wraps when d < s). */
        if ((((uintptr_t)d ^ (uintptr_t)s) & 3u) == 0u) {
            while (n != 0u && ((uintptr_t)d & 3u) != 0u) {
                *d++ = *s++;
                n--;
            }
            while (n >= 4u) {
                *(mem_word_t *)(void *)d = *(const mem_word_t *)(const void *)s;
                d += 4;
                s += 4;
                n -= 4u;
            }
        }
        while (n != 0u) {
            *d++ = *s++;
            n--;
        }
    } else {
        /* Backward: d overlaps the tail of s. */
        while (n != 0u) {
            n--;
            d[n] = s[n];
        }
    }
    return dst;
}

void *MEM_FN(memcpy)(void *restrict dst, const void *restrict src, size_t n)
{
    return MEM_FN(memmove)(dst, src, n);
}

void *MEM_FN(memset)(void *dst, int c, size_t n)
{
    uint8_t *d = dst;
    uint8_t b = (uint8_t)c;
    while (n != 0u && ((uintptr_t)d & 3u) != 0u) {
        *d++ = b;
        n--;
    }
    uint32_t w = (uint32_t)b * 0x01010101u;
    while (n >= 4u) {
        *(mem_word_t *)(void *)d = w;
        d += 4;
        n -= 4u;
    }
    while (n != 0u) {
        *d++ = b;
        n--;
    }
    return dst;
}

int MEM_FN(memcmp)(const void *a, const void *b, size_t n)
{
    const uint8_t *p = a;
    const uint8_t *q = b;
    for (size_t i = 0; i < n; i++) {
        if (p[i] != q[i]) {
            return (int)p[i] - (int)q[i];
        }
    }
    return 0;
}
