/* SPDX-License-Identifier: MIT */
/* slambase-sim: the firmware as a Linux process. Its Core UART is a
 * pseudo-terminal (default) or a real tty; a simulated robot stands behind
 * the HAL. The first line on stdout is "uart: <path>". */
#include "plant.h"
#include "slambase/app.h"

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: slambase-sim [--link PATH] [--uart PATH --baud N] [--quiet]\n"
            "  default: open a pseudo-terminal and print 'uart: <slave path>'\n"
            "  --link PATH   also create a symlink PATH to the pty slave\n"
            "  --uart PATH   use a real serial port instead of a pty\n"
            "  --baud N      baud rate for --uart (default 115200)\n"
            "  --quiet       no statistics on exit\n");
}

static app_t g_app;
static plant_t g_plant;

int main(int argc, char **argv)
{
    const char *link_path = NULL;
    const char *uart_path = NULL;
    unsigned long baud = 115200;
    bool quiet = false;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--link") == 0 && i + 1 < argc) {
            link_path = argv[++i];
        } else if (strcmp(argv[i], "--uart") == 0 && i + 1 < argc) {
            uart_path = argv[++i];
        } else if (strcmp(argv[i], "--baud") == 0 && i + 1 < argc) {
            char *end = NULL;
            baud = strtoul(argv[++i], &end, 10);
            if (end == NULL || *end != '\0') {
                fprintf(stderr, "slambase-sim: bad baud rate '%s'\n", argv[i]);
                return 1;
            }
        } else if (strcmp(argv[i], "--quiet") == 0) {
            quiet = true;
        } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            usage(stdout);
            return 0;
        } else {
            fprintf(stderr, "slambase-sim: unknown argument '%s'\n", argv[i]);
            usage(stderr);
            return 1;
        }
    }

    char path[256];
    int rc;
    if (uart_path != NULL) {
        rc = hal_linux_uart_open_tty(uart_path, (uint32_t)baud);
        snprintf(path, sizeof(path), "%s", uart_path);
    } else {
        rc = hal_linux_uart_open_pty(path, sizeof(path));
    }
    if (rc != 0) {
        fprintf(stderr, "slambase-sim: cannot open %s: %s\n", uart_path ? uart_path : "a pty",
                rc == -EINVAL ? "unsupported baud rate" : strerror(-rc));
        return 2;
    }
    if (link_path != NULL) {
        (void)unlink(link_path);
        if (symlink(path, link_path) != 0) {
            fprintf(stderr, "slambase-sim: cannot create link %s: %s\n", link_path,
                    strerror(errno));
            hal_linux_uart_close();
            return 2;
        }
    }
    printf("uart: %s\n", path);
    fflush(stdout);

    struct sigaction sa;
    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    plant_init(&g_plant);
    hal_linux_provider_t pr = plant_provider(&g_plant);
    hal_linux_set_provider(&pr);
    plant_step(&g_plant, hal_time_ms());
    app_init(&g_app, NULL, 1000u);

    struct pollfd pfd = {hal_linux_uart_fd(), POLLIN, 0};
    while (!g_stop) {
        /* Wake on bytes, or at least every millisecond (TM-4: <= 2 ms). */
        const uint8_t *p = NULL;
        bool busy = core_tx_peek(&g_app.core, &p) > 0u || frame_rx_peek(&g_app.core.rx) != NULL ||
                    g_app.pend_off < g_app.pend_len;
        (void)poll(&pfd, 1, busy ? 0 : 1);
        plant_step(&g_plant, hal_time_ms());
        app_step(&g_app);
    }

    if (link_path != NULL) {
        (void)unlink(link_path);
    }
    hal_linux_uart_close();
    if (!quiet) {
        const frame_rx_stats_t *st = &g_app.core.rx.stats;
        const link_stats_t *ls = &g_app.core.link;
        fprintf(stderr,
                "slambase-sim: frames %u, answers %u, link errors sent %u, discarded bytes %u, "
                "checksum %u, size %u, truncated %u, cancelled %u, looped back %u, "
                "tick overruns %u\n",
                st->frames_accepted, ls->answers_sent, ls->error_frames_sent, st->bytes_discarded,
                st->checksum_fails, st->size_overflows, st->truncations, st->errors_cancelled,
                ls->looped_back, g_app.tick_overruns);
    }
    return 0;
}
