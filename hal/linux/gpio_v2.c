/* SPDX-License-Identifier: MIT */
/* gpio.h on libgpiod 2.x (uAPI v2, Linux >= 5.10). Built only with
 * -DSB_GPIOD_API=2; Debian 12 ships libgpiod 1.6, so this file is not
 * compiled (nor tested) there. The v2 uAPI carries a debounce period per
 * line: the kernel applies it in the driver when the hardware can, in
 * gpiolib-cdev in software otherwise, so kernel_debounced is true whenever
 * the request with the period succeeds. One request per line keeps the
 * handles independent (an input's fd only wakes for that input). */
#include "hal_linux/gpio.h"

#include <dirent.h>
#include <errno.h>
#include <gpiod.h>
#include <stdio.h>
#include <string.h>

#define EVENT_BUF_CAP 16u

static char g_consumer[32] = "slambase";

const char *sb_gpio_api_name(void)
{
    return "libgpiod 2 (uAPI v2)";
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
    DIR *d = opendir("/dev");
    if (d == NULL) {
        return neg_errno();
    }
    int rc = -ENOENT;
    for (unsigned guard = 0; guard < 4096u; guard++) {
        struct dirent *e = readdir(d);
        if (e == NULL) {
            break;
        }
        if (strncmp(e->d_name, "gpiochip", 8) != 0) {
            continue;
        }
        char path[300];
        snprintf(path, sizeof(path), "/dev/%s", e->d_name);
        struct gpiod_chip *chip = gpiod_chip_open(path);
        if (chip == NULL) {
            continue;
        }
        struct gpiod_chip_info *info = gpiod_chip_get_info(chip);
        bool match = info != NULL && strcmp(gpiod_chip_info_get_label(info), chip_label) == 0;
        if (info != NULL) {
            gpiod_chip_info_free(info);
        }
        if (match) {
            g->chip = chip;
            rc = 0;
            break;
        }
        gpiod_chip_close(chip);
    }
    closedir(d);
    if (rc == 0) {
        g->events = gpiod_edge_event_buffer_new(EVENT_BUF_CAP);
        if (g->events == NULL) {
            gpiod_chip_close(g->chip);
            g->chip = NULL;
            return -ENOMEM;
        }
        snprintf(g->label, sizeof(g->label), "%s", chip_label);
    }
    return rc;
}

/* Builds and submits one single-line request; NULL on error (errno set). */
static struct gpiod_line_request *request_one(sb_gpio_t *g, unsigned offset, bool output,
                                              bool active_low, bool active, uint32_t debounce_us)
{
    struct gpiod_line_settings *s = gpiod_line_settings_new();
    struct gpiod_line_config *lc = gpiod_line_config_new();
    struct gpiod_request_config *rc = gpiod_request_config_new();
    struct gpiod_line_request *req = NULL;
    if (s != NULL && lc != NULL && rc != NULL) {
        gpiod_line_settings_set_active_low(s, active_low);
        int ok = 0;
        if (output) {
            ok |= gpiod_line_settings_set_direction(s, GPIOD_LINE_DIRECTION_OUTPUT);
            ok |= gpiod_line_settings_set_output_value(
                s, active ? GPIOD_LINE_VALUE_ACTIVE : GPIOD_LINE_VALUE_INACTIVE);
        } else {
            ok |= gpiod_line_settings_set_direction(s, GPIOD_LINE_DIRECTION_INPUT);
            ok |= gpiod_line_settings_set_edge_detection(s, GPIOD_LINE_EDGE_BOTH);
            ok |= gpiod_line_settings_set_event_clock(s, GPIOD_LINE_CLOCK_MONOTONIC);
            gpiod_line_settings_set_debounce_period_us(s, (unsigned long)debounce_us);
        }
        gpiod_request_config_set_consumer(rc, g_consumer);
        if (ok == 0 && gpiod_line_config_add_line_settings(lc, &offset, 1, s) == 0) {
            req = gpiod_chip_request_lines(g->chip, rc, lc);
        }
    }
    int saved = errno;
    if (rc != NULL) {
        gpiod_request_config_free(rc);
    }
    if (lc != NULL) {
        gpiod_line_config_free(lc);
    }
    if (s != NULL) {
        gpiod_line_settings_free(s);
    }
    errno = saved;
    return req;
}

static int add_line(sb_gpio_t *g, const char *line_name, bool output, bool active_low,
                    bool active, uint32_t debounce_us, unsigned *handle)
{
    if (g->chip == NULL) {
        return -EBADF;
    }
    if (g->n >= SB_GPIO_LINES_MAX) {
        return -ENOSPC;
    }
    errno = 0;
    int off = gpiod_chip_get_line_offset_from_name(g->chip, line_name);
    if (off < 0) {
        return errno == 0 ? -ENOENT : -errno;
    }
    errno = 0;
    struct gpiod_line_request *req =
        request_one(g, (unsigned)off, output, active_low, active, debounce_us);
    if (req == NULL) {
        return neg_errno();
    }
    unsigned h = g->n++;
    g->line[h] = req;
    g->offset[h] = (unsigned)off;
    g->kernel_debounce[h] = !output && debounce_us > 0u;
    *handle = h;
    return 0;
}

int sb_gpio_add_input(sb_gpio_t *g, const char *line_name, bool active_low, uint32_t debounce_us,
                      unsigned *handle, bool *kernel_debounced)
{
    int rc = add_line(g, line_name, false, active_low, false, debounce_us, handle);
    if (rc == 0 && kernel_debounced != NULL) {
        *kernel_debounced = g->kernel_debounce[*handle];
    }
    return rc;
}

int sb_gpio_add_output(sb_gpio_t *g, const char *line_name, bool active_low, bool active,
                       unsigned *handle)
{
    return add_line(g, line_name, true, active_low, active, 0u, handle);
}

int sb_gpio_get(sb_gpio_t *g, unsigned handle)
{
    if (handle >= g->n) {
        return -EBADF;
    }
    enum gpiod_line_value v = gpiod_line_request_get_value(g->line[handle], g->offset[handle]);
    if (v == GPIOD_LINE_VALUE_ERROR) {
        return neg_errno();
    }
    return v == GPIOD_LINE_VALUE_ACTIVE ? 1 : 0;
}

int sb_gpio_set(sb_gpio_t *g, unsigned handle, bool active)
{
    if (handle >= g->n) {
        return -EBADF;
    }
    int r = gpiod_line_request_set_value(g->line[handle], g->offset[handle],
                                         active ? GPIOD_LINE_VALUE_ACTIVE
                                                : GPIOD_LINE_VALUE_INACTIVE);
    return r == 0 ? 0 : neg_errno();
}

int sb_gpio_read_event(sb_gpio_t *g, unsigned handle, sb_gpio_event_t *ev)
{
    if (handle >= g->n || g->events == NULL) {
        return -EBADF;
    }
    int w = gpiod_line_request_wait_edge_events(g->line[handle], 0);
    if (w <= 0) {
        return w == 0 ? 0 : neg_errno();
    }
    /* One at a time: the caller's loop is bounded by its own count. */
    int n = gpiod_line_request_read_edge_events(g->line[handle], g->events, 1);
    if (n <= 0) {
        return n == 0 ? 0 : neg_errno();
    }
    struct gpiod_edge_event *e = gpiod_edge_event_buffer_get_event(g->events, 0);
    if (e == NULL) {
        return -EIO;
    }
    ev->ts_ns = gpiod_edge_event_get_timestamp_ns(e);
    ev->active = gpiod_edge_event_get_event_type(e) == GPIOD_EDGE_EVENT_RISING_EDGE;
    return 1;
}

int sb_gpio_fd(sb_gpio_t *g, unsigned handle)
{
    return handle < g->n ? gpiod_line_request_get_fd(g->line[handle]) : -1;
}

void sb_gpio_close(sb_gpio_t *g)
{
    for (unsigned i = 0; i < g->n && i < SB_GPIO_LINES_MAX; i++) {
        if (g->line[i] != NULL) {
            gpiod_line_request_release(g->line[i]);
            g->line[i] = NULL;
        }
    }
    if (g->events != NULL) {
        gpiod_edge_event_buffer_free(g->events);
        g->events = NULL;
    }
    if (g->chip != NULL) {
        gpiod_chip_close(g->chip);
        g->chip = NULL;
    }
    g->n = 0;
}
