/* SPDX-License-Identifier: MIT */
/* GPIO backend of the Linux HAL (docs/linux-gpio.md): character-device lines
 * found by chip label and line name, through libgpiod. Two implementations
 * sit behind this one header, chosen at build time:
 *   gpio_v1.c  libgpiod 1.6 (Debian 12), the default (SB_GPIOD_API=1);
 *   gpio_v2.c  libgpiod 2.x (SB_GPIOD_API=2; does not build on Debian 12).
 * Only those two files include <gpiod.h>.
 *
 * Values at this interface are logical: true = active. Active-low lines are
 * inverted by the kernel (the request carries the flag), never here.
 * Calling context: the main loop only; no function blocks. The backend
 * allocates through libgpiod when lines are requested (start-up), never in
 * the per-cycle calls (sb_gpio_get/set/read_event). */
#ifndef HAL_LINUX_GPIO_H
#define HAL_LINUX_GPIO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define SB_GPIO_LINES_MAX 48u /* 32 inputs + outputs, with room to spare */

typedef struct {
    void *chip;                       /* backend chip object, NULL when closed */
    void *line[SB_GPIO_LINES_MAX];    /* backend per-line request */
    unsigned offset[SB_GPIO_LINES_MAX];
    bool kernel_debounce[SB_GPIO_LINES_MAX];
    void *events;                     /* backend event buffer (v2), or NULL */
    unsigned n;                       /* handles 0..n-1 are valid */
    char label[64];
} sb_gpio_t;

typedef struct {
    uint64_t ts_ns; /* kernel timestamp, CLOCK_MONOTONIC */
    bool active;    /* level after the edge (rising = became active) */
} sb_gpio_event_t;

/* "libgpiod 1.6 (uAPI v1)" or "libgpiod 2 (uAPI v2)"; for logs. */
const char *sb_gpio_api_name(void);

/* Opens the gpiochip whose label is chip_label. 0, -ENOENT when no chip has
 * that label, or -errno. */
int sb_gpio_open(sb_gpio_t *g, const char *chip_label, const char *consumer);

/* Requests line_name as an input with edge events on both edges and, where
 * the backend supports it, a kernel debounce period of debounce_us
 * (*kernel_debounced tells whether it was applied; the caller filters in
 * software otherwise). Writes the handle. 0, -ENOENT (no such line on the
 * chip), -ENOSPC (SB_GPIO_LINES_MAX), or -errno (line busy: -EBUSY). */
int sb_gpio_add_input(sb_gpio_t *g, const char *line_name, bool active_low, uint32_t debounce_us,
                      unsigned *handle, bool *kernel_debounced);

/* Requests line_name as an output driven to `active` at once. */
int sb_gpio_add_output(sb_gpio_t *g, const char *line_name, bool active_low, bool active,
                       unsigned *handle);

/* Current logical level: 1 active, 0 inactive, or -errno. One ioctl. */
int sb_gpio_get(sb_gpio_t *g, unsigned handle);

/* Drives an output. 0 or -errno. One ioctl. */
int sb_gpio_set(sb_gpio_t *g, unsigned handle, bool active);

/* Takes one queued edge event of an input without waiting: 1 with *ev
 * filled, 0 when none is queued, or -errno. */
int sb_gpio_read_event(sb_gpio_t *g, unsigned handle, sb_gpio_event_t *ev);

/* The file descriptor to poll() for an input's events, or -1. */
int sb_gpio_fd(sb_gpio_t *g, unsigned handle);

/* Releases every line (outputs keep their last level, per the kernel) and
 * the chip. Safe on a closed or zeroed object. */
void sb_gpio_close(sb_gpio_t *g);

#endif
