/* SPDX-License-Identifier: MIT */
/* The firmware image: board bring-up, then the cooperative loop. */
#include "slambase/app.h"
#include "stm32f4/internal.h"

static app_t s_app;

int main(void)
{
    (void)stm32_board_init();
#ifdef SB_QEMU
    sh_write0("slambase: ready\n"); /* the QEMU wrapper waits for this line */
#endif
    app_init(&s_app, NULL, APP_WATCHDOG_MS);
    for (;;) {
        app_step(&s_app);
        /* idle: nothing received and nothing left of the last read */
        if (app_core_rx_drained(&s_app) && s_app.svc_off >= s_app.svc_len) {
            stm32_idle_wait();
        }
    }
}
