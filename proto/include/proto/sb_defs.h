/* SPDX-License-Identifier: MIT */
/* Shared definitions for every layer: error type, attributes, helpers.
 * libc headers only (architecture.md: proto/ may depend on libc only). */
#ifndef SB_DEFS_H
#define SB_DEFS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Recoverable run-time failure: 0 = OK, negative = error (style.md §3). */
typedef int sb_err_t;
#define SB_OK 0
#define SB_ERR_FULL (-1)    /* no room (queue, buffer) */
#define SB_ERR_RANGE (-2)   /* value out of range */
#define SB_ERR_LENGTH (-3)  /* input too short or too long */
#define SB_ERR_STATE (-4)   /* not allowed in the current state */
#define SB_ERR_IO (-5)      /* device or bus failure */
#define SB_ERR_TIMEOUT (-6) /* no answer in time */
#define SB_ERR_NOTFOUND (-7)

#if defined(__GNUC__) || defined(__clang__)
#define SB_NODISCARD __attribute__((warn_unused_result))
#define SB_UNUSED __attribute__((unused))
#define SB_HOT_INLINE inline __attribute__((always_inline)) /* hot path, -Os too */
/* SB_NOINLINE only where a call must stay a call, with the reason next to
 * its use (a stack bound); never just to save flash, the optimiser
 * weighs that. */
#define SB_NOINLINE __attribute__((noinline))
#define SB_COLD __attribute__((noinline, cold)) /* a rare path, kept off the hot one */
#define SB_LIKELY(x) __builtin_expect(!!(x), 1)
#else
#define SB_NODISCARD
#define SB_UNUSED
#define SB_HOT_INLINE inline
#define SB_NOINLINE
#define SB_COLD
#define SB_LIKELY(x) (x)
#endif
/* The same for a function with external linkage (declared in a header),
 * inlined into its callers under LTO. clang takes always_inline without
 * `inline` (with it, it rejects calls to static helpers, -Wstatic-in-inline);
 * gcc wants `inline` next to always_inline. */
#if defined(__clang__)
#define SB_HOT_EXTERN __attribute__((always_inline))
#elif defined(__GNUC__)
#define SB_HOT_EXTERN inline __attribute__((always_inline))
#else
#define SB_HOT_EXTERN
#endif

#define SB_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#define SB_ARRAY_LEN(a) (sizeof(a) / sizeof((a)[0]))
#define SB_MIN(a, b) ((a) < (b) ? (a) : (b))
#define SB_MAX(a, b) ((a) > (b) ? (a) : (b))

/* Programming errors only (style.md §3.3): never for untrusted input.
 * The handler is provided by the HAL backend linked into the executable:
 * host backends abort with file:line, MCU backends make the motors safe and
 * wait for the watchdog. */
#if defined(__GNUC__) || defined(__clang__)
__attribute__((noreturn))
#endif
void sb_assert_fail(const char *file, int line);
#define SB_ASSERT(cond)                          \
    do {                                         \
        if (!(cond)) {                           \
            sb_assert_fail(__FILE__, __LINE__);  \
        }                                        \
    } while (0)

/* Wrap-safe "at least interval has passed" on the u32 ms time base (TM-2). */
static inline bool sb_elapsed(uint32_t now_ms, uint32_t then_ms, uint32_t interval_ms)
{
    return (uint32_t)(now_ms - then_ms) >= interval_ms;
}

#endif
