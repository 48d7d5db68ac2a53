/* SPDX-License-Identifier: MIT */
#include "slambase/service.h"

#include <string.h>

#ifndef SB_FW_TEXT
#define SB_FW_TEXT "0.0.0"
#endif

void service_init(service_t *sv, const config_image_t *running, service_commit_fn commit,
                  void *ctx)
{
    memset(sv, 0, sizeof(*sv));
    config_image_copy(&sv->staging, running);
    sv->commit = commit;
    sv->commit_ctx = ctx;
}

static size_t ans_text(uint8_t *out, size_t cap, const char *text)
{
    size_t n = strlen(text);
    if (n > FRAME_ANS_BODY_MAX || cap < n + FRAME_ANS_OVERHEAD) {
        n = 0;
    }
    memcpy(&out[4], text, n);
    return frame_finish_answer(out, cap, FRAME_CMD_ANS, n);
}

static size_t ans_reject(uint8_t *out, size_t cap, uint16_t code, const char *why)
{
    size_t n = why != NULL ? strlen(why) : 0u;
    if (n > FRAME_ANS_BODY_MAX - 2u) {
        n = FRAME_ANS_BODY_MAX - 2u;
    }
    out[4] = (uint8_t)(code & 0xFFu);
    out[5] = (uint8_t)(code >> 8);
    for (size_t i = 0; i < n; i++) {
        out[6u + i] = (uint8_t)why[i]; /* text without NUL: the frame has its length */
    }
    return frame_finish_answer(out, cap, FRAME_CMD_ANS_RXERR, n + 2u);
}

static size_t put_dec(char *out, size_t cap, uint32_t v)
{
    char tmp[12];
    size_t n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    size_t o = 0;
    while (n > 0u && o + 1u < cap) {
        out[o++] = tmp[--n];
    }
    out[o] = '\0';
    return o;
}

static size_t put_hex32(char *out, size_t cap, uint32_t v)
{
    static const char hx[] = "0123456789ABCDEF";
    size_t o = 0;
    for (int i = 7; i >= 0 && o + 1u < cap; i--) {
        out[o++] = hx[(v >> (4 * i)) & 15u];
    }
    out[o] = '\0';
    return o;
}

/* Appends s to out at *o, bounded. */
static void cat(char *out, size_t cap, size_t *o, const char *s)
{
    while (*s != '\0' && *o + 1u < cap) {
        out[(*o)++] = *s++;
    }
    out[*o] = '\0';
}

typedef struct {
    const char *name;
    uint32_t (*get)(const core_t *c);
} diag_t;

#define DIAG(fn, expr)                         \
    static uint32_t fn(const core_t *c)        \
    {                                          \
        return (uint32_t)(expr);               \
    }
DIAG(d_frames, c->rx.stats.frames_accepted)
DIAG(d_discarded, c->rx.stats.bytes_discarded)
DIAG(d_size, c->rx.stats.size_overflows)
DIAG(d_chk, c->rx.stats.checksum_fails)
DIAG(d_trunc, c->rx.stats.truncations)
DIAG(d_cancel, c->rx.stats.errors_cancelled)
DIAG(d_errsent, c->link.error_frames_sent)
DIAG(d_qover, c->rx.stats.frames_dropped)
DIAG(d_loop, c->link.looped_back)
DIAG(d_answers, c->link.answers_sent)
DIAG(d_apperr, c->link.app_errors_sent)
DIAG(d_lat, c->link.max_latency_ms)
DIAG(d_overrun, c->link.rx_overruns)
DIAG(d_sessions, c->link.session_resets)
DIAG(d_wd, c->motion.wd_expiries)
DIAG(d_live, c->motion.link_expiries)
DIAG(d_vy, c->motion.vy_ignored)
DIAG(d_hover, c->health.overflows)
DIAG(d_bqdrop, c->bq.dropped_full)
DIAG(d_bqexp, c->bq.expired)
DIAG(d_events, c->events_seen)
DIAG(d_evunk, c->events_unknown)
DIAG(d_rej_l, odom_rejected_total(&c->odom, 0))
DIAG(d_rej_r, odom_rejected_total(&c->odom, 1))

static const diag_t k_diag[] = {
    {"link.frames_accepted", d_frames},     {"link.bytes_discarded", d_discarded},
    {"link.size_overflows", d_size},        {"link.checksum_fails", d_chk},
    {"link.truncations", d_trunc},          {"link.errors_cancelled", d_cancel},
    {"link.error_frames_sent", d_errsent},  {"link.queue_overflows", d_qover},
    {"link.looped_back", d_loop},           {"link.answers_sent", d_answers},
    {"link.app_errors_sent", d_apperr},     {"link.max_latency_ms", d_lat},
    {"link.rx_overruns", d_overrun},        {"link.session_resets", d_sessions},
    {"motion.watchdog_expiries", d_wd},     {"motion.link_expiries", d_live},
    {"motion.vy_ignored", d_vy},            {"health.overflows", d_hover},
    {"basecmd.dropped_full", d_bqdrop},     {"basecmd.expired", d_bqexp},
    {"events.seen", d_events},              {"events.unknown", d_evunk},
    {"odom.rejected_l", d_rej_l},           {"odom.rejected_r", d_rej_r},
};

bool service_diag_item(const core_t *c, size_t idx, char *out, size_t cap)
{
    size_t o = 0;
    out[0] = '\0';
    if (idx < SB_ARRAY_LEN(k_diag)) {
        cat(out, cap, &o, k_diag[idx].name);
        cat(out, cap, &o, "=");
        char num[12];
        put_dec(num, sizeof(num), k_diag[idx].get(c));
        cat(out, cap, &o, num);
        return true;
    }
    idx -= SB_ARRAY_LEN(k_diag);
    /* HE-10: occurrence count and first/last raise times per tracked entry. */
    if (idx < c->health.n_conds) {
        const health_cond_t *hc = &c->health.conds[idx];
        char num[12];
        cat(out, cap, &o, "health.");
        put_hex32(num, sizeof(num), health_code(&c->health, (health_cond_id_t)hc->cat,
                                                hc->instance, (hc_level_t)hc->level));
        cat(out, cap, &o, num);
        cat(out, cap, &o, "=count:");
        put_dec(num, sizeof(num), hc->count);
        cat(out, cap, &o, num);
        cat(out, cap, &o, ",first_ms:");
        put_dec(num, sizeof(num), hc->first_ms);
        cat(out, cap, &o, num);
        cat(out, cap, &o, ",last_ms:");
        put_dec(num, sizeof(num), hc->last_ms);
        cat(out, cap, &o, num);
        cat(out, cap, &o, hc->listed ? ",listed" : "");
        return true;
    }
    return false;
}

static uint16_t arg_u16(const uint8_t *p, size_t n)
{
    if (n < 2u) {
        return 0u;
    }
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

/* Copies the payload as a NUL-terminated string; false if too long or it
 * holds a NUL. */
static bool arg_text(const uint8_t *p, size_t n, char *out, size_t cap)
{
    if (n + 1u > cap) {
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        if (p[i] == 0u) {
            return false;
        }
        out[i] = (char)p[i];
    }
    out[n] = '\0';
    return true;
}

static size_t do_get(const service_t *sv, const char *arg, uint8_t *out, size_t cap)
{
    char name[64];
    size_t off = 0;
    const char *at = strchr(arg, '@');
    size_t nlen = at != NULL ? (size_t)(at - arg) : strlen(arg);
    if (nlen + 1u > sizeof(name)) {
        return ans_reject(out, cap, SVC_ERR_REJECTED, "unknown key");
    }
    memcpy(name, arg, nlen);
    name[nlen] = '\0';
    if (at != NULL) {
        for (const char *p = at + 1; *p != '\0'; p++) {
            if (*p < '0' || *p > '9' || off > 100000u) {
                return ans_reject(out, cap, SVC_ERR_REJECTED, "bad offset");
            }
            off = off * 10u + (size_t)(*p - '0');
        }
    }
    static char value[2u * FRAME_ANS_BODY_MAX + 2u];
    if (config_get_text(&sv->staging, name, value, sizeof(value)) != SB_OK) {
        return ans_reject(out, cap, SVC_ERR_REJECTED, "unknown key");
    }
    size_t total = strlen(value);
    size_t start = off < total ? off : total;
    size_t n = SB_MIN(total - start, (size_t)SVC_CHUNK_MAX);
    out[4] = (uint8_t)(total & 0xFFu);
    out[5] = (uint8_t)(total >> 8);
    memcpy(&out[6], &value[start], n);
    return frame_finish_answer(out, cap, FRAME_CMD_ANS, n + 2u);
}

static size_t do_set(service_t *sv, char *arg, uint8_t *out, size_t cap)
{
    char *eq = strchr(arg, '=');
    if (eq == NULL) {
        return ans_reject(out, cap, SVC_ERR_REJECTED, "expected name=value");
    }
    bool append = eq > arg && eq[-1] == '+';
    eq[append ? -1 : 0] = '\0';
    const char *value = eq + 1;
    const char *why = NULL;
    sb_err_t rc;
    if (append) {
        if (strcmp(arg, "binconf.blob") != 0) {
            return ans_reject(out, cap, SVC_ERR_REJECTED, "+= is for binconf.blob only");
        }
        static char joined[2u * FRAME_ANS_BODY_MAX + 2u];
        if (config_get_text(&sv->staging, arg, joined, sizeof(joined)) != SB_OK ||
            strlen(joined) + strlen(value) + 1u > sizeof(joined)) {
            return ans_reject(out, cap, SVC_ERR_REJECTED, "blob must be 1..507 bytes of hex");
        }
        size_t jl = strlen(joined);
        memcpy(&joined[jl], value, strlen(value) + 1u);
        rc = config_set_text(&sv->staging, arg, joined, &why);
    } else {
        rc = config_set_text(&sv->staging, arg, value, &why);
    }
    if (rc != SB_OK) {
        return ans_reject(out, cap, SVC_ERR_REJECTED, why);
    }
    return ans_text(out, cap, "");
}

static size_t do_identity(const service_t *sv, const core_t *c, uint8_t *out, size_t cap)
{
    char t[160];
    size_t o = 0;
    char num[12];
    t[0] = '\0';
    cat(t, sizeof(t), &o, "model=");
    char model[12];
    memcpy(model, c->cfg.model, sizeof(model));
    model[11] = '\0';
    cat(t, sizeof(t), &o, model);
    cat(t, sizeof(t), &o, "\nfirmware=" SB_FW_TEXT "\nhw_version=0x");
    put_hex32(num, sizeof(num), c->cfg.hw_version);
    cat(t, sizeof(t), &o, &num[4]);
    cat(t, sizeof(t), &o, "\nserial=");
    for (unsigned i = 0; i < 3u; i++) {
        put_hex32(num, sizeof(num), c->serial[i]);
        cat(t, sizeof(t), &o, num);
        cat(t, sizeof(t), &o, i < 2u ? "-" : "");
    }
    cat(t, sizeof(t), &o, "\nconfig=");
    cat(t, sizeof(t), &o, sv->config_defaults ? "defaults" : "stored");
    cat(t, sizeof(t), &o, "\nconfig_seq=");
    put_dec(num, sizeof(num), sv->config_seq);
    cat(t, sizeof(t), &o, num);
    return ans_text(out, cap, t);
}

size_t service_handle(service_t *sv, core_t *c, const frame_t *f, uint8_t *out, size_t cap,
                      uint32_t now_ms)
{
    if (cap < FRAME_MAX_SIZE) {
        return 0;
    }
    const uint8_t *pl = frame_payload(f);
    size_t n = frame_payload_len(f);
    static char arg[FRAME_LONG_LEN_MAX + 1u];
    switch (f->cmd) {
    case FRAME_CMD_ANS:
    case FRAME_CMD_ANS_RXERR:
        return 0; /* looped back */
    case SVC_CMD_ECHO:
    case FRAME_CMD_SYNC:
        memcpy(out, f->raw, f->raw_len);
        return f->raw_len;
    case SVC_CMD_IDENTITY:
        return do_identity(sv, c, out, cap);
    case SVC_CMD_CONFIG_LIST: {
        char name[64];
        if (n < 2u) {
            return ans_reject(out, cap, FRAME_ERR_BAD_CMD, "index missing");
        }
        if (!config_item_name(&sv->staging, arg_u16(pl, n), name, sizeof(name))) {
            return ans_text(out, cap, "");
        }
        return ans_text(out, cap, name);
    }
    case SVC_CMD_CONFIG_GET:
        if (!arg_text(pl, n, arg, sizeof(arg))) {
            return ans_reject(out, cap, FRAME_ERR_BAD_CMD, "bad name");
        }
        return do_get(sv, arg, out, cap);
    case SVC_CMD_CONFIG_SET:
        if (!arg_text(pl, n, arg, sizeof(arg))) {
            return ans_reject(out, cap, FRAME_ERR_BAD_CMD, "bad argument");
        }
        return do_set(sv, arg, out, cap);
    case SVC_CMD_CONFIG_RESET:
        config_image_defaults(&sv->staging);
        return ans_text(out, cap, "");
    case SVC_CMD_CONFIG_COMMIT: {
        const char *why = NULL;
        if (config_validate(&sv->staging.s, &why) != SB_OK) {
            return ans_reject(out, cap, SVC_ERR_REJECTED, why);
        }
        if (sv->commit == NULL) {
            return ans_reject(out, cap, SVC_ERR_REJECTED, "no storage");
        }
        if (sv->commit(sv->commit_ctx, &sv->staging, &why) != SB_OK) {
            return ans_reject(out, cap, SVC_ERR_REJECTED, why != NULL ? why : "write failed");
        }
        return ans_text(out, cap, "");
    }
    case SVC_CMD_DIAG: {
        char item[96];
        if (n < 2u) {
            return ans_reject(out, cap, FRAME_ERR_BAD_CMD, "index missing");
        }
        if (!service_diag_item(c, arg_u16(pl, n), item, sizeof(item))) {
            return ans_text(out, cap, "");
        }
        return ans_text(out, cap, item);
    }
    case SVC_CMD_RESTART:
        sv->restart_requested = true;
        return ans_text(out, cap, "");
    case SVC_CMD_POST_BASECMD: {
        if (n < 1u) {
            return ans_reject(out, cap, FRAME_ERR_BAD_CMD, "code missing");
        }
        sb_err_t rc = bq_post(&c->bq, pl[0], n > 1u ? &pl[1] : NULL, n - 1u, now_ms);
        if (rc == SB_ERR_FULL) {
            return ans_reject(out, cap, SVC_ERR_REJECTED, "base-command queue full");
        }
        if (rc != SB_OK) {
            return ans_reject(out, cap, SVC_ERR_REJECTED, "unknown code or bad data");
        }
        return ans_text(out, cap, "");
    }
    default:
        return ans_reject(out, cap, FRAME_ERR_NOT_SUPPORT, "unknown service command");
    }
}
