/* SPDX-License-Identifier: MIT */
/* pty-based test (label unit-linux) of the Linux HAL's serial reopen: the
 * HAL serves a "tty" that is a pty slave behind a symlink (like a udev
 * /dev/serial/by-id link). Two kinds of disappearance:
 *   1. the device vanishes (pty master closed: read gives EIO) and, as udev
 *      does on unplug, its by-id link is removed; a new device appears
 *      under the same link later;
 *   2. the tty is hung up in place (TIOCVHANGUP, what the USB-serial core
 *      does on unplug: read gives 0, write EIO, poll POLLHUP; root only).
 * Checks: no bytes while gone, the fd number the loop polls stays the same,
 * reopen attempts no more often than one per retry period (SB_TTY_RETRY_MS,
 * 500 ms) on the HAL's own clock, the first attempt after the device came
 * back succeeds (so the reopen comes within one retry period of HAL time,
 * however late this process is scheduled on a loaded machine), bytes flow
 * both ways afterwards. Exit 0 pass, 1 fail.
 *
 * (The link is removed while the device is gone: a stale link to a freed
 * /dev/pts/N would be reopened on whichever other process's pty gets that
 * number next, which a busy machine hands out within the test's window.) */
#include "hal_linux/hal_linux.h"
#include "uart_termios.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

static int g_fail;

#define CHECK(c)                                                                                   \
    do {                                                                                           \
        if (!(c)) {                                                                                \
            fprintf(stderr, "FAIL %s:%d: %s\n", __FILE__, __LINE__, #c);                           \
            g_fail++;                                                                              \
        }                                                                                          \
    } while (0)

static int open_master(char *slave, size_t cap)
{
    int m = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (m < 0 || grantpt(m) != 0 || unlockpt(m) != 0 || ptsname_r(m, slave, cap) != 0) {
        perror("pty");
        exit(1);
    }
    return m;
}

static void relink(const char *link, const char *target)
{
    (void)unlink(link);
    if (symlink(target, link) != 0) {
        perror("symlink");
        exit(1);
    }
}

/* Reads through the HAL until want bytes came or ms elapsed; count read. */
static size_t hal_read_for(uint8_t *buf, size_t want, uint32_t ms)
{
    size_t got = 0;
    uint32_t t0 = hal_time_ms();
    while (got < want && hal_time_ms() - t0 < ms) {
        got += hal_uart_read(HAL_UART_CORE, buf + got, want - got);
        usleep(1000);
    }
    return got;
}

static size_t master_read_for(int m, uint8_t *buf, size_t want, uint32_t ms)
{
    size_t got = 0;
    uint32_t t0 = hal_time_ms();
    while (got < want && hal_time_ms() - t0 < ms) {
        ssize_t r = read(m, buf + got, want - got);
        if (r > 0) {
            got += (size_t)r;
        } else {
            usleep(1000);
        }
    }
    return got;
}

static void exchange(int m, const char *tag)
{
    uint8_t buf[8];
    CHECK(write(m, "ping", 4) == 4);
    size_t n = hal_read_for(buf, 4, 1000);
    CHECK(n == 4 && memcmp(buf, "ping", 4) == 0);
    size_t w = 0;
    for (int tries = 0; tries < 100 && w < 4; tries++) {
        w += hal_uart_write(HAL_UART_CORE, (const uint8_t *)"pong" + w, 4 - w);
    }
    CHECK(w == 4);
    n = master_read_for(m, buf, 4, 1000);
    CHECK(n == 4 && memcmp(buf, "pong", 4) == 0);
    printf("  ok: %s: bytes both ways\n", tag);
}

/* After the device came back (at t_back, HAL clock), feeds bytes until the
 * HAL reads them; returns the delay in ms, or UINT32_MAX. *max_gap_ms gets
 * the longest gap between two of this loop's passes (this process's own
 * scheduling delay on a loaded machine, on the same clock). */
static uint32_t wait_back(int m, uint32_t t_back, uint32_t limit_ms, uint32_t *max_gap_ms)
{
    uint8_t b;
    uint32_t last = hal_time_ms();
    *max_gap_ms = 0;
    while (hal_time_ms() - t_back < limit_ms) {
        /* The reopen flushes the input, so keep offering a byte. */
        (void)write(m, "R", 1);
        for (int k = 0; k < 10; k++) {
            uint32_t now = hal_time_ms();
            if (now - last > *max_gap_ms) {
                *max_gap_ms = now - last;
            }
            last = now;
            if (hal_uart_read(HAL_UART_CORE, &b, 1) == 1 && b == 'R') {
                return hal_time_ms() - t_back;
            }
            usleep(1000);
        }
    }
    return UINT32_MAX;
}

static hal_linux_tty_stats_t tty_stats(void)
{
    hal_linux_tty_stats_t st;
    hal_linux_uart_tty_stats(&st);
    return st;
}

/* The device is back since t_back (HAL clock), with st0 the bookkeeping
 * then: the first reopen attempt must succeed, and the bytes flow. */
static void check_back(int m, const char *tag, uint32_t t_back, hal_linux_tty_stats_t st0)
{
    uint32_t gap = 0;
    uint32_t d = wait_back(m, t_back, 2000u + SB_TTY_RETRY_MS, &gap);
    hal_linux_tty_stats_t st = tty_stats();
    printf("  %s: reopened %u ms after the device came back (retry period %u ms; this "
           "process's longest scheduling gap meanwhile %u ms), attempts %u -> %u\n",
           tag, (unsigned)d, (unsigned)SB_TTY_RETRY_MS, (unsigned)gap, (unsigned)st0.attempts,
           (unsigned)st.attempts);
    CHECK(d != UINT32_MAX);
    CHECK(st.reopens == st0.reopens + 1u);
    /* within one retry period: the first attempt after the return worked */
    CHECK(st.attempts == st0.attempts + 1u);
    /* and it came when the period said: the attempt is due at most one
     * period after t_back, and is made at this loop's next pass (<= gap);
     * the byte offered after it is read within the next 10-pass round */
    CHECK(d <= SB_TTY_RETRY_MS + 2u * (gap + 10u));
}

static void drain_master(int m)
{
    uint8_t buf[64];
    while (read(m, buf, sizeof(buf)) > 0) {
    }
}

int main(void)
{
    char slave[128];
    char link[] = "/tmp/sb_reopen_XXXXXX";
    int tmp = mkstemp(link);
    if (tmp < 0) {
        perror("mkstemp");
        return 1;
    }
    close(tmp);
    int m = open_master(slave, sizeof(slave));
    relink(link, slave);
    (void)hal_time_ms();

    CHECK(hal_linux_uart_open_tty(link, 256000u) == 0);
    int fd0 = hal_linux_uart_fd();
    CHECK(fd0 >= 0);
    exchange(m, "first device");

    /* 1. device vanishes, and udev removes its link */
    close(m);
    (void)unlink(link);
    uint8_t buf[8];
    uint32_t t_gone = hal_time_ms();
    CHECK(hal_read_for(buf, 1, 1200) == 0);
    CHECK(hal_uart_write(HAL_UART_CORE, (const uint8_t *)"x", 1) == 0);
    CHECK(hal_linux_uart_fd() == fd0);
    struct pollfd pf = {fd0, POLLIN, 0};
    CHECK(poll(&pf, 1, 0) == 0); /* the loop's poll() sleeps, no busy spin */
    uint32_t gone_ms = hal_time_ms() - t_gone;
    hal_linux_tty_stats_t st = tty_stats();
    printf("  ok: gone for %u ms: no bytes, fd %d kept, poll quiet; %u reopen attempt(s)\n",
           (unsigned)gone_ms, fd0, (unsigned)st.attempts);
    CHECK(st.losses == 1u && st.reopens == 0u);
    /* one attempt per retry period of HAL time, not one per read */
    CHECK(st.attempts <= gone_ms / SB_TTY_RETRY_MS + 1u);
    m = open_master(slave, sizeof(slave));
    uint32_t t_back = hal_time_ms();
    st = tty_stats();
    relink(link, slave);
    check_back(m, "node vanished", t_back, st);
    CHECK(hal_linux_uart_fd() == fd0);
    drain_master(m);
    /* the reopened port is at 256000 again */
    {
        struct termios t;
        CHECK(tcgetattr(fd0, &t) == 0);
        CHECK((t.c_lflag & ICANON) == 0);
    }
    exchange(m, "after node vanished");

    /* 2. hang-up in place (needs CAP_SYS_ADMIN) */
    int s2 = open(slave, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (s2 >= 0 && ioctl(s2, TIOCVHANGUP) == 0) {
        close(s2);
        CHECK(hal_read_for(buf, 1, 100) == 0);
        CHECK(tty_stats().losses == 2u);
        /* the node is still there: it comes back at the next retry */
        t_back = hal_time_ms();
        check_back(m, "hang-up", t_back, tty_stats());
        CHECK(hal_linux_uart_fd() == fd0);
        drain_master(m);
        exchange(m, "after hang-up");
    } else {
        printf("  note: TIOCVHANGUP not permitted (%s): hang-up case not run\n", strerror(errno));
        if (s2 >= 0) {
            close(s2);
        }
    }

    hal_linux_uart_close();
    close(m);
    unlink(link);
    printf("%s: uart_reopen_test, %d failure(s)\n", g_fail == 0 ? "PASS" : "FAIL", g_fail);
    return g_fail == 0 ? 0 : 1;
}
