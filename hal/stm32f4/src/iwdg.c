/* SPDX-License-Identifier: MIT */
/* Independent watchdog (MS-7): LSI ~32 kHz, prescaler chosen for the
 * timeout, 100 ms on this firmware. Once started it cannot be stopped. */
#include "stm32f4/internal.h"
#include "stm32f4/regs.h"

#define LSI_HZ 32000u
#define IWDG_RLR_MAX 4095u
#define IWDG_TIMEOUT_MAX_MS 40000u
#define IWDG_SR_WAIT_LOOPS 100000u /* PVU/RVU clear within 5 LSI periods (~160 us) */

void hal_watchdog_start(uint32_t timeout_ms)
{
    /* ticks = ms * LSI_HZ / (4 * 2^pr * 1000) = (ms * 8) >> pr exactly;
     * ms is clamped first (the longest timeout, pr = 6, is 32.76 s), so
     * the product fits 32 bits and no 64-bit division is linked in. */
    if (timeout_ms > IWDG_TIMEOUT_MAX_MS) {
        timeout_ms = IWDG_TIMEOUT_MAX_MS;
    }
    uint32_t pr = 0;
    uint32_t ticks = (timeout_ms * (LSI_HZ / 4000u));
    while (ticks > IWDG_RLR_MAX && pr < 6u) {
        pr++;
        ticks >>= 1; /* (ms * 8) >> pr */
    }
    if (ticks > IWDG_RLR_MAX) {
        ticks = IWDG_RLR_MAX;
    }
    if (ticks == 0u) {
        ticks = 1u;
    }
    REG_SET(DBGMCU_APB1_FZ, DBGMCU_APB1_FZ_IWDG); /* stops while a debugger halts the core */
    REG_WR(IWDG_KR, IWDG_KEY_START);
    REG_WR(IWDG_KR, IWDG_KEY_ACCESS);
    REG_WR(IWDG_PR, pr);
    REG_WR(IWDG_RLR, ticks);
    /* Bounded: the new values take effect once SR clears; if it never does
     * the watchdog still runs with the previous (longer) settings. */
    for (uint32_t i = 0; i < IWDG_SR_WAIT_LOOPS && REG_RD(IWDG_SR) != 0u; i++) {
    }
    REG_WR(IWDG_KR, IWDG_KEY_RELOAD);
}

void hal_watchdog_kick(void)
{
    REG_WR(IWDG_KR, IWDG_KEY_RELOAD);
}
