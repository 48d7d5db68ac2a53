/* SPDX-License-Identifier: MIT */
/* Register fake for host tests of the stm32f4 drivers (SB_MCU_FAKE): a
 * memory array per address window plus the side effects the drivers rely
 * on, with knobs for faults. */
#ifndef FAKE_REGS_H
#define FAKE_REGS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
    bool hse_fail;          /* HSERDY never sets */
    bool pll_fail;          /* PLLRDY never sets */
    bool gpio_absent;       /* GPIO registers read 0 (like QEMU) */
    uint32_t erase_busy_reads; /* BSY stays set for this many SR reads after STRT */
    bool erase_error;       /* STRT raises WRPERR */
    bool flash_busy_stuck;  /* BSY always set */
    /* observations */
    unsigned erases;
    unsigned iwdg_reloads;
    bool iwdg_started;
    uint8_t usart_tx[2][2048];
    size_t usart_tx_len[2];
    uint8_t usart_rx[2][64];
    size_t usart_rx_len[2];
} fake_t;

extern fake_t g_fake;

void fake_reset(void);
/* Direct access without side effects (what a test sets up or inspects). */
uint32_t fake_peek(uintptr_t addr);
void fake_poke(uintptr_t addr, uint32_t v);
/* Queues a byte in USART n (0 = USART1, 1 = USART2) and sets RXNE. */
void fake_usart_rx(unsigned n, uint8_t b);

#endif
