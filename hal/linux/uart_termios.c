/* SPDX-License-Identifier: MIT */
/* termios2 directly: <asm/termbits.h> and glibc's <termios.h> define
 * conflicting struct termios, so this file uses only the kernel's. */
#include "uart_termios.h"

#include <asm/termbits.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

static const struct {
    uint32_t baud;
    uint32_t code;
} k_rates[] = {
    {50u, B50},         {75u, B75},           {110u, B110},         {134u, B134},
    {150u, B150},       {200u, B200},         {300u, B300},         {600u, B600},
    {1200u, B1200},     {1800u, B1800},       {2400u, B2400},       {4800u, B4800},
    {9600u, B9600},     {19200u, B19200},     {38400u, B38400},     {57600u, B57600},
    {115200u, B115200}, {230400u, B230400},   {460800u, B460800},   {500000u, B500000},
    {576000u, B576000}, {921600u, B921600},   {1000000u, B1000000}, {1152000u, B1152000},
    {1500000u, B1500000}, {2000000u, B2000000}, {2500000u, B2500000}, {3000000u, B3000000},
    {3500000u, B3500000}, {4000000u, B4000000},
};

int sb_tty_rate_select(uint32_t baud, sb_tty_rate_kind_t *kind, uint32_t *code)
{
    if (baud < SB_TTY_BAUD_MIN || baud > SB_TTY_BAUD_MAX) {
        return -EINVAL;
    }
    for (size_t i = 0; i < sizeof(k_rates) / sizeof(k_rates[0]); i++) {
        if (k_rates[i].baud == baud) {
            *kind = SB_TTY_RATE_STANDARD;
            *code = k_rates[i].code;
            return 0;
        }
    }
    *kind = SB_TTY_RATE_CUSTOM;
    *code = BOTHER;
    return 0;
}

bool sb_tty_err_gone(int err)
{
    return err == EIO || err == ENODEV || err == ENXIO;
}

int sb_tty_get_rate(int fd, uint32_t *baud)
{
    struct termios2 t;
    if (ioctl(fd, TCGETS2, &t) != 0) {
        return -errno;
    }
    *baud = (uint32_t)t.c_ospeed;
    return 0;
}

int sb_tty_configure(int fd, uint32_t baud)
{
    sb_tty_rate_kind_t kind;
    uint32_t code = 0;
    if (sb_tty_rate_select(baud, &kind, &code) != 0) {
        return -EINVAL;
    }
    struct termios2 t;
    if (ioctl(fd, TCGETS2, &t) != 0) {
        return -errno;
    }
    /* cfmakeraw(), spelled out for the kernel's struct. */
    t.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON |
                             IXOFF | IXANY | INPCK);
    t.c_oflag &= ~(tcflag_t)OPOST;
    t.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    t.c_cflag &= ~(tcflag_t)(CSIZE | PARENB | CSTOPB | CRTSCTS | CBAUD | (CBAUD << IBSHIFT));
    t.c_cflag |= (tcflag_t)(CS8 | CLOCAL | CREAD);
    t.c_cflag |= (tcflag_t)code;          /* output rate */
    t.c_cflag |= (tcflag_t)code << IBSHIFT; /* input rate alike */
    t.c_ispeed = (speed_t)baud;
    t.c_ospeed = (speed_t)baud;
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    if (ioctl(fd, TCSETS2, &t) != 0) {
        return -errno;
    }
    uint32_t got = 0;
    int rc = sb_tty_get_rate(fd, &got);
    if (rc != 0) {
        return rc;
    }
    /* protocol.md §1: clock error <= 2 %. The driver rounds to what its
     * divider can make and reports that back. */
    uint64_t diff = got > baud ? (uint64_t)got - baud : (uint64_t)baud - got;
    if (diff * 50u > baud) {
        return -EIO;
    }
    return 0;
}

int sb_tty_open_fd(const char *path, uint32_t baud)
{
    int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        return -errno;
    }
    /* One owner: a second process on the Core link would corrupt frames. */
    (void)ioctl(fd, TIOCEXCL);
    int rc = sb_tty_configure(fd, baud);
    if (rc != 0) {
        close(fd);
        return rc;
    }
    (void)ioctl(fd, TCFLSH, TCIOFLUSH);
    return fd;
}

int sb_tty_port_open(sb_tty_port_t *p, const char *path, uint32_t baud)
{
    memset(p, 0, sizeof(*p));
    p->fd = -1;
    p->placeholder_w = -1;
    if (strlen(path) >= sizeof(p->path)) {
        return -ENAMETOOLONG;
    }
    int fd = sb_tty_open_fd(path, baud);
    if (fd < 0) {
        return fd;
    }
    snprintf(p->path, sizeof(p->path), "%s", path);
    p->baud = baud;
    p->fd = fd;
    return 0;
}

void sb_tty_port_lost(sb_tty_port_t *p, uint32_t now_ms)
{
    if (p->fd < 0 || p->lost) {
        return;
    }
    p->lost = true;
    p->losses++;
    p->retry_at_ms = now_ms + SB_TTY_RETRY_MS;
    int pfd[2];
    if (pipe2(pfd, O_CLOEXEC | O_NONBLOCK) == 0) {
        /* dup2 closes the dead tty and puts the pipe's read end in its
         * place in one step; the write end stays open so it never polls
         * as hung up. */
        if (dup2(pfd[0], p->fd) >= 0) {
            close(pfd[0]);
            p->placeholder_w = pfd[1];
            return;
        }
        close(pfd[0]);
        close(pfd[1]);
    }
    /* No pipe (fd exhaustion): keep the dead tty open; poll() on it
     * returns at once, which costs CPU but nothing else. */
}

bool sb_tty_port_ready(sb_tty_port_t *p, uint32_t now_ms)
{
    if (p->fd < 0) {
        return false;
    }
    if (!p->lost) {
        return true;
    }
    if ((int32_t)(now_ms - p->retry_at_ms) < 0) {
        return false;
    }
    p->attempts++;
    p->retry_at_ms = now_ms + SB_TTY_RETRY_MS;
    int fd = sb_tty_open_fd(p->path, p->baud);
    if (fd < 0) {
        return false;
    }
    if (fd != p->fd) {
        if (dup2(fd, p->fd) < 0) {
            close(fd);
            return false;
        }
        close(fd);
    }
    if (p->placeholder_w >= 0) {
        close(p->placeholder_w);
        p->placeholder_w = -1;
    }
    p->lost = false;
    p->reopens++;
    return true;
}

bool sb_tty_port_hung_up(const sb_tty_port_t *p)
{
    if (p->fd < 0 || p->lost) {
        return false;
    }
    struct pollfd pf = {p->fd, POLLIN, 0};
    if (poll(&pf, 1, 0) <= 0) {
        return false;
    }
    return (pf.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0;
}

void sb_tty_port_close(sb_tty_port_t *p)
{
    if (p->fd >= 0) {
        close(p->fd);
    }
    if (p->placeholder_w >= 0) {
        close(p->placeholder_w);
    }
    p->fd = -1;
    p->placeholder_w = -1;
    p->lost = false;
}
