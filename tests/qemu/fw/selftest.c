/* SPDX-License-Identifier: MIT */
/* QEMU self-test image (SB_QEMU): the real firmware stack on canned frames.
 * Each request from frames.tsv enters the core UART's RX ring through the
 * same push the USART ISR uses; app_step runs the deframer, dispatcher and
 * framer; the answer is taken out of the TX ring (TX capture) and compared
 * with the expected bytes from frames.tsv. Exit code 0 = all passed. */
#include "fwtest.h"
#include "slambase/app.h"

#include <string.h>

#include "selftest_vectors.h"

#define SETTLE_MS 60u   /* > the deframer's byte timeout: state back to idle */
#define ANSWER_MS 200u  /* per request */

static app_t s_app;
static uint8_t s_out[1024];
static unsigned s_fail;

static void check(const char *name, int ok)
{
    fw_puts(ok ? "PASS " : "FAIL ");
    fw_puts(name);
    fw_puts("\n");
    if (!ok) {
        s_fail++;
    }
}

/* Runs the loop for ms (WFI when idle: under -icount sleep=off idle time
 * is free) or until want bytes were answered plus 5 ms for extra bytes. */
static size_t run_for_ms(uint32_t ms, size_t want)
{
    size_t have = 0;
    uint32_t t0 = hal_time_ms();
    uint32_t t_done = 0;
    bool done = false;
    while ((uint32_t)(hal_time_ms() - t0) < ms) {
        app_step(&s_app);
        have += stm32_uart_tx_take(HAL_UART_CORE, &s_out[have], sizeof(s_out) - have);
        if (!done && want != 0u && have >= want) {
            done = true;
            t_done = hal_time_ms();
        }
        if (done && (uint32_t)(hal_time_ms() - t_done) >= 5u) {
            break;
        }
        if (app_core_rx_drained(&s_app)) {
            stm32_idle_wait();
        }
    }
    return have;
}

static int shape_ok(const st_vec_t *v, size_t n)
{
    if (n < 5u || s_out[0] != 0x50u) {
        return 0;
    }
    size_t len = (size_t)s_out[1] | ((size_t)s_out[2] << 8);
    return n == len + 4u && s_out[3] == v->status && (int)len - 1 == v->body_len;
}

int main(void)
{
    (void)stm32_board_init();
    stm32_uart_tx_capture(HAL_UART_CORE, true);
    app_init(&s_app, NULL, APP_WATCHDOG_MS);

    uint32_t t0 = hal_time_ms();
    (void)run_for_ms(20u, 0u);
    check("SysTick time base advances", (uint32_t)(hal_time_ms() - t0) >= 20u);
    uint32_t sn[3];
    hal_serial_number(sn);
    check("serial number not all zero", (sn[0] | sn[1] | sn[2]) != 0u);
    check("no watchdog reset at power-up", !hal_watchdog_caused_reset());

    (void)run_for_ms(SETTLE_MS, 0u);
    for (size_t i = 0; i < sizeof(g_vectors) / sizeof(g_vectors[0]); i++) {
        const st_vec_t *v = &g_vectors[i];
        for (uint16_t k = 0; k < v->req_len; k++) {
            stm32_uart_rx_push(HAL_UART_CORE, v->req[k]);
        }
        size_t want = v->ans != NULL ? v->ans_len : (size_t)v->body_len + 5u;
        size_t n = run_for_ms(ANSWER_MS, want);
        int ok = v->ans != NULL ? (n == v->ans_len && memcmp(s_out, v->ans, n) == 0) : shape_ok(v, n);
        check(v->id, ok);
        if (!ok) {
            fw_puts("  got ");
            fw_putu((uint32_t)n);
            fw_puts(" bytes, first ");
            fw_putx(n > 0u ? s_out[0] : 0u);
            fw_puts("\n");
        }
        (void)run_for_ms(SETTLE_MS, 0u);
    }
    check("no RX overruns on the core UART", hal_uart_rx_overruns(HAL_UART_CORE) == 0u);
    /* RX (TM-4): the Core UART appends to the deframer's storage; when it
     * is full, further bytes are counted as overruns. */
    app_step(&s_app); /* an idle pass: the storage starts at the front again */
    uint32_t ovr0 = hal_uart_rx_overruns(HAL_UART_CORE);
    size_t room = (size_t)(s_app.core.rx.cap - s_app.core.rx.end);
    for (unsigned k = 0; k < 1100u; k++) {
        stm32_uart_rx_push(HAL_UART_CORE, 0x00u);
    }
    check("RX storage holds >= 1024 bytes, counts the rest as overruns",
          room >= 1024u && stm32_uart_rx_pending(HAL_UART_CORE) == room &&
              hal_uart_rx_overruns(HAL_UART_CORE) - ovr0 == 1100u - room);

    fw_puts("stack high-water mark: ");
    fw_putu(stm32_stack_high_water());
    fw_puts(" bytes\n");
    fw_puts(s_fail == 0u ? "selftest: PASS\n" : "selftest: FAIL\n");
    sh_exit(s_fail == 0u ? 0 : 1);
}
