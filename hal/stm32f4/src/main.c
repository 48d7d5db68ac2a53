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
        /* idle: nothing received waits to be examined */
        if (app_core_rx_drained(&s_app) && app_svc_rx_drained(&s_app)) {
            stm32_idle_wait();
        }
    }
}
