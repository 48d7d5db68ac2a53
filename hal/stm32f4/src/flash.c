/* SPDX-License-Identifier: MIT */
/* Configuration slots A/B on flash sectors 1 and 2 (16 KiB each, reserved by
 * the linker script). Write = sector erase + word programming, every wait
 * bounded. The F405 has one bank: while a sector erases (typ. 250 ms, max
 * 500 ms) any fetch from flash stalls, so the erase wait runs from RAM with
 * interrupts masked and refreshes the 100 ms IWDG itself. The caller (the
 * service COMMIT, CF-4) only writes with the wheels stopped. */
#include "stm32f4/internal.h"
#include "stm32f4/regs.h"

#define NVM_SLOT_SIZE FLASH_SECTOR_16K
#define FLASH_ERASE_LOOPS 40000000u /* >= 2 s at 168 MHz, 4x the datasheet maximum */
#define FLASH_PROG_LOOPS 20000u     /* one word: typ. 16 us, max 100 us */
#define FLASH_KICK_EVERY 4096u      /* IWDG refresh period inside the erase wait */

#ifdef SB_MCU_FAKE
#define RAMFUNC
#else
#define RAMFUNC __attribute__((section(".ramfunc"), noinline, long_call))
#endif

static const uint32_t s_slot_addr[2] = {FLASH_SECTOR1, FLASH_SECTOR2};
static const uint32_t s_slot_sector[2] = {1u, 2u};

/* Starts the erase and waits for BSY to clear. Runs from RAM; touches only
 * peripheral registers. Returns the final SR, or SR | BSY on timeout. */
RAMFUNC static uint32_t flash_erase_wait(uint32_t cr)
{
    REG_WR(FLASH_CR, cr);
    REG_WR(FLASH_CR, cr | FLASH_CR_STRT);
    uint32_t sr = REG_RD(FLASH_SR);
    for (uint32_t i = 0; i < FLASH_ERASE_LOOPS && (sr & FLASH_SR_BSY) != 0u; i++) {
        if ((i % FLASH_KICK_EVERY) == 0u) {
            REG_WR(IWDG_KR, IWDG_KEY_RELOAD);
        }
        sr = REG_RD(FLASH_SR);
    }
    return sr;
}

static bool wait_not_busy(uint32_t loops)
{
    for (uint32_t i = 0; i < loops; i++) {
        if ((REG_RD(FLASH_SR) & FLASH_SR_BSY) == 0u) {
            return true;
        }
    }
    return false;
}

static bool flash_unlock(void)
{
    if ((REG_RD(FLASH_CR) & FLASH_CR_LOCK) != 0u) {
        REG_WR(FLASH_KEYR, FLASH_KEY1);
        REG_WR(FLASH_KEYR, FLASH_KEY2);
    }
    return (REG_RD(FLASH_CR) & FLASH_CR_LOCK) == 0u;
}

static void flash_lock_and_flush(void)
{
    REG_WR(FLASH_CR, FLASH_CR_LOCK);
    /* RM0090 §3.5.4: reset the data cache after an erase/program so stale
     * lines of the slot are not served. */
    uint32_t acr = REG_RD(FLASH_ACR);
    REG_WR(FLASH_ACR, acr & ~FLASH_ACR_DCEN);
    REG_WR(FLASH_ACR, (acr & ~FLASH_ACR_DCEN) | FLASH_ACR_DCRST);
    REG_WR(FLASH_ACR, acr);
}

size_t hal_nvm_slot_size(void)
{
    return NVM_SLOT_SIZE;
}

int hal_nvm_read(hal_nvm_slot_t slot, size_t off, uint8_t *buf, size_t n)
{
    if ((unsigned)slot > 1u || off > NVM_SLOT_SIZE || n > NVM_SLOT_SIZE - off) {
        return -1;
    }
    uint32_t a = s_slot_addr[slot] + (uint32_t)off;
    for (size_t i = 0; i < n; i++) {
        buf[i] = MEM_RD8(a + i);
    }
    return 0;
}

int hal_nvm_write(hal_nvm_slot_t slot, const uint8_t *buf, size_t n)
{
    if ((unsigned)slot > 1u || n > NVM_SLOT_SIZE) {
        return -1;
    }
    if (!wait_not_busy(FLASH_PROG_LOOPS) || !flash_unlock()) {
        REG_WR(FLASH_CR, FLASH_CR_LOCK);
        return -2;
    }
    REG_WR(FLASH_SR, FLASH_SR_EOP | FLASH_SR_ERRORS); /* rc_w1: clear stale flags */
    uint32_t pm = cpu_irq_save(); /* vectors and ISRs live in flash */
    uint32_t sr = flash_erase_wait(FLASH_CR_SER | FLASH_CR_SNB(s_slot_sector[slot]) | FLASH_CR_PSIZE_X32);
    cpu_irq_restore(pm);
    int rc = 0;
    if ((sr & (FLASH_SR_BSY | FLASH_SR_ERRORS)) != 0u) {
        rc = -3;
    }
    REG_WR(FLASH_CR, FLASH_CR_PSIZE_X32 | FLASH_CR_PG);
    uint32_t a = s_slot_addr[slot];
    for (size_t i = 0; rc == 0 && i < n; i += 4u) {
        uint32_t w = 0xFFFFFFFFu; /* tail bytes stay erased */
        for (size_t k = 0; k < 4u && i + k < n; k++) {
            w &= ~((uint32_t)0xFFu << (8u * k));
            w |= (uint32_t)buf[i + k] << (8u * k);
        }
        REG_WR(a + i, w);
        if (!wait_not_busy(FLASH_PROG_LOOPS)) {
            rc = -4;
        } else if ((REG_RD(FLASH_SR) & FLASH_SR_ERRORS) != 0u) {
            rc = -5;
        }
    }
    flash_lock_and_flush();
    return rc;
}
