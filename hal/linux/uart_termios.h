/* SPDX-License-Identifier: MIT */
/* Serial ports for the Linux HAL (docs/linux-gpio.md, "UART"): raw 8N1,
 * non-blocking, any rate of protocol.md §1 (9600..921600, 256000 included)
 * through the termios2 ioctls (TCSETS2 with BOTHER for rates that have no
 * Bnnn constant), and a port object that survives a USB-serial adapter
 * being unplugged and plugged in again.
 *
 * The port keeps one file descriptor number for its whole life: while the
 * device is gone a never-readable placeholder (a pipe) sits on that number,
 * and the reopened device is dup2()ed back onto it. Whoever poll()s the fd
 * (slambase-sim's loop) needs no update, and the firmware above the HAL
 * keeps its state: it only sees a link without bytes for a while. */
#ifndef HAL_LINUX_UART_TERMIOS_H
#define HAL_LINUX_UART_TERMIOS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define SB_TTY_RETRY_MS 500u
#define SB_TTY_BAUD_MIN 50u
#define SB_TTY_BAUD_MAX 4000000u

typedef enum {
    SB_TTY_RATE_STANDARD = 0, /* a Bnnn constant exists */
    SB_TTY_RATE_CUSTOM = 1,   /* BOTHER with c_ispeed/c_ospeed */
} sb_tty_rate_kind_t;

/* Chooses how to program baud: *kind and, for a standard rate, its Bnnn
 * code in *code (the termbits value). 0, or -EINVAL outside
 * SB_TTY_BAUD_MIN..SB_TTY_BAUD_MAX. Pure; no ioctl. */
int sb_tty_rate_select(uint32_t baud, sb_tty_rate_kind_t *kind, uint32_t *code);

/* Programs an open tty: raw, 8N1, no flow control, CLOCAL|CREAD, VMIN=0
 * VTIME=0, rate baud (TCSETS2), then reads it back (TCGETS2) and fails with
 * -EIO when the driver did not take the rate within 2 %. 0 or -errno. */
int sb_tty_configure(int fd, uint32_t baud);

/* Reads back the output rate in baud (TCGETS2). 0 or -errno. */
int sb_tty_get_rate(int fd, uint32_t *baud);

/* Opens path O_RDWR|O_NOCTTY|O_NONBLOCK|O_CLOEXEC, takes TIOCEXCL and
 * configures it. Returns the fd or -errno. */
int sb_tty_open_fd(const char *path, uint32_t baud);

/* True for errors that mean "the device went away" (EIO, ENODEV, ENXIO). */
bool sb_tty_err_gone(int err);

typedef struct {
    char path[256];
    uint32_t baud;
    int fd;            /* stable number; -1 before the first open */
    int placeholder_w; /* write end of the placeholder pipe while lost, else -1 */
    bool lost;
    uint32_t retry_at_ms;
    uint32_t losses;   /* disappearances seen */
    uint32_t reopens;  /* successful reopens */
    uint32_t attempts; /* reopen attempts, failed or not */
} sb_tty_port_t;

/* Opens the port the first time. 0 or -errno (nothing kept on error). */
int sb_tty_port_open(sb_tty_port_t *p, const char *path, uint32_t baud);

/* Marks the device as gone at now_ms: closes it (the fd number now holds
 * the placeholder) and schedules a reopen SB_TTY_RETRY_MS later. */
void sb_tty_port_lost(sb_tty_port_t *p, uint32_t now_ms);

/* While lost: tries a reopen when due (at most one open per
 * SB_TTY_RETRY_MS). Returns true when the device is usable now. */
bool sb_tty_port_ready(sb_tty_port_t *p, uint32_t now_ms);

/* True when the tty hung up (POLLHUP/POLLERR/POLLNVAL without waiting):
 * a hung-up tty reads 0 like an idle raw tty, so read() alone cannot tell. */
bool sb_tty_port_hung_up(const sb_tty_port_t *p);

void sb_tty_port_close(sb_tty_port_t *p);

#endif
