/* SPDX-License-Identifier: MIT */
/* gpio.h on libgpiod 1.6 (Debian 12). That library speaks the kernel's v1
 * GPIO uAPI, which has no debounce attribute: every input reports
 * kernel_debounced = false and the provider filters on the event
 * timestamps (docs/linux-gpio.md). Since Linux 5.7 the v1 event timestamps
 * are CLOCK_MONOTONIC, the clock the provider compares them with. */
#include "hal_linux/gpio.h"

#include <errno.h>
#include <gpiod.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

static char g_consumer[32] = "slambase";

const char *sb_gpio_api_name(void)
{
    return "libgpiod 1.6 (uAPI v1)";
}

static int neg_errno(void)
{
    return errno != 0 ? -errno : -EIO;
}

int sb_gpio_open(sb_gpio_t *g, const char *chip_label, const char *consumer)
{
    memset(g, 0, sizeof(*g));
    if (consumer != NULL) {
        snprintf(g_consumer, sizeof(g_consumer), "%s", consumer);
    }
    errno = 0;
    struct gpiod_chip *chip = gpiod_chip_open_by_label(chip_label);
    if (chip == NULL) {
        return errno == 0 ? -ENOENT : -errno;
    }
    g->chip = chip;
    snprintf(g->label, sizeof(g->label), "%s", chip_label);
    return 0;
}

static int find_line(sb_gpio_t *g, const char *line_name, struct gpiod_line **out)
{
    if (g->chip == NULL) {
        return -EBADF;
    }
    if (g->n >= SB_GPIO_LINES_MAX) {
        return -ENOSPC;
    }
    errno = 0;
    struct gpiod_line *l = gpiod_chip_find_line(g->chip, line_name);
    if (l == NULL) {
        return errno == 0 ? -ENOENT : -errno;
    }
    *out = l;
    return 0;
}

int sb_gpio_add_input(sb_gpio_t *g, const char *line_name, bool active_low, uint32_t debounce_us,
                      unsigned *handle, bool *kernel_debounced)
{
    (void)debounce_us; /* no v1 uAPI attribute for it */
    struct gpiod_line *l = NULL;
    int rc = find_line(g, line_name, &l);
    if (rc != 0) {
        return rc;
    }
    int flags = active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
    if (gpiod_line_request_both_edges_events_flags(l, g_consumer, flags) != 0) {
        return neg_errno();
    }
    unsigned h = g->n++;
    g->line[h] = l;
    g->offset[h] = gpiod_line_offset(l);
    g->kernel_debounce[h] = false;
    *handle = h;
    if (kernel_debounced != NULL) {
        *kernel_debounced = false;
    }
    return 0;
}

int sb_gpio_add_output(sb_gpio_t *g, const char *line_name, bool active_low, bool active,
                       unsigned *handle)
{
    struct gpiod_line *l = NULL;
    int rc = find_line(g, line_name, &l);
    if (rc != 0) {
        return rc;
    }
    int flags = active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
    if (gpiod_line_request_output_flags(l, g_consumer, flags, active ? 1 : 0) != 0) {
        return neg_errno();
    }
    unsigned h = g->n++;
    g->line[h] = l;
    g->offset[h] = gpiod_line_offset(l);
    *handle = h;
    return 0;
}

static struct gpiod_line *line_of(const sb_gpio_t *g, unsigned handle)
{
    return handle < g->n ? g->line[handle] : NULL;
}

int sb_gpio_get(sb_gpio_t *g, unsigned handle)
{
    struct gpiod_line *l = line_of(g, handle);
    if (l == NULL) {
        return -EBADF;
    }
    int v = gpiod_line_get_value(l);
    return v < 0 ? neg_errno() : (v != 0 ? 1 : 0);
}

int sb_gpio_set(sb_gpio_t *g, unsigned handle, bool active)
{
    struct gpiod_line *l = line_of(g, handle);
    if (l == NULL) {
        return -EBADF;
    }
    return gpiod_line_set_value(l, active ? 1 : 0) == 0 ? 0 : neg_errno();
}

int sb_gpio_read_event(sb_gpio_t *g, unsigned handle, sb_gpio_event_t *ev)
{
    struct gpiod_line *l = line_of(g, handle);
    if (l == NULL) {
        return -EBADF;
    }
    const struct timespec zero = {0, 0};
    int w = gpiod_line_event_wait(l, &zero);
    if (w <= 0) {
        return w == 0 ? 0 : neg_errno();
    }
    struct gpiod_line_event e;
    if (gpiod_line_event_read(l, &e) != 0) {
        return errno == EAGAIN ? 0 : neg_errno();
    }
    ev->ts_ns = (uint64_t)e.ts.tv_sec * 1000000000u + (uint64_t)e.ts.tv_nsec;
    ev->active = e.event_type == GPIOD_LINE_EVENT_RISING_EDGE;
    return 1;
}

int sb_gpio_fd(sb_gpio_t *g, unsigned handle)
{
    struct gpiod_line *l = line_of(g, handle);
    return l != NULL ? gpiod_line_event_get_fd(l) : -1;
}

void sb_gpio_close(sb_gpio_t *g)
{
    for (unsigned i = 0; i < g->n && i < SB_GPIO_LINES_MAX; i++) {
        if (g->line[i] != NULL) {
            gpiod_line_release(g->line[i]);
            g->line[i] = NULL;
        }
    }
    if (g->chip != NULL) {
        gpiod_chip_close(g->chip);
        g->chip = NULL;
    }
    g->n = 0;
}
