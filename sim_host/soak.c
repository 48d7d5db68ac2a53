/* SPDX-License-Identifier: MIT */
/* Soak runner: see soak.h and docs/simulator.md "Soak".
 *
 * Per simulated millisecond, in this order: plant events and link faults
 * that are due, the Core client, the wire (uart_pipe_step), two firmware
 * passes (app_step) on the painted stack, the plant step. A control tick
 * at time T therefore reads the encoders of the plant as advanced to T - 1,
 * and the truth of a dead-reckoning answer stamped T is the one recorded
 * after plant_step(T - 1).
 *
 * The client is Core-like: one request outstanding at a time, answered or
 * given up after 150 ms (the scenario runner's timeout); no retries. A
 * request counts as faulted when the pipe injected a fault on either
 * direction from PIPE_SETTLE_MS before it was queued until it was resolved,
 * or a frame that reached the client in that time was tainted. */
#include "soak.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "core_req.h"
#include "hal_linux/hal_linux.h"
#include "proto/frame.h"
#include "proto/msg.h"
#include "soak_odom.h"
#include "soak_stack.h"
#include "uart_pipe.h"

#define DEG (M_PI / 180.0)
#define TIMEOUT_MS 150u
#define SETV_PERIOD_MS 20u   /* 50 Hz */
#define SENSOR_PERIOD_MS 33u /* status, bumpers, sonar in turn: 10 Hz each */
#define SLOW_PERIOD_MS 1000u /* health, base-command poll, motor data */
#define TRUTH_RING 1024u
#define JOBS_MAX 48
#define START_MS (0xFFFFFFFFu - 30000u) /* the u32 clock wraps 30 s in */
#define ENC_START_COUNTS (0xFFFFFFFFu - 5u * 6390u) /* 5 m before the u32 wrap */
#define LIVENESS_MS 1000u  /* link.liveness_timeout_ms default (MS-4) */
#define ESTOP_REACT_MS 20u /* SI-1 sampling 5 ms + one tick 10 ms + margin */
#define DROP_STOP_MS 400u  /* SI-2 20 ms debounce, QUICK stop from 0.8 m/s at 3 m/s2 */

/* The request mix (docs/simulator.md "Soak"), in the summary's order. */
static const core_req_kind_t k_mix[] = {
    CORE_REQ_SETV,  CORE_REQ_STATUS, CORE_REQ_BUMPERS,  CORE_REQ_SENSORS,
    CORE_REQ_MOTOR, CORE_REQ_HEALTH, CORE_REQ_ERROR,    CORE_REQ_POLL,
    CORE_REQ_POLL_ACK, CORE_REQ_EVENT, CORE_REQ_CLEAR};

/* ---- health entries the soak can cause, and what causes them ---- */
typedef struct {
    uint32_t code;       /* bits 23:0 */
    const char *cause;
    bool latched;
    uint32_t lag_ms;     /* how long after its cause an entry may still be listed */
    bool have_cause;
    uint32_t cause_ms;   /* last ms the cause held */
    bool listed;
    bool have_clear;
    uint32_t clear_ms;   /* our last CLR_ERROR of it, answered */
    unsigned long raised, cleared, unexplained, stale;
} hcode_t;

enum { HC_ESTOP, HC_LINK_LOST, HC_LINK_ERRORS, HC_BATTERY, HC_BUMPER_L, HC_BUMPER_R, HC_COUNT };

#define OTHER_MAX 8

typedef enum { F_NOISE, F_SILENCE, F_FLIP, F_LOSE, F_CLOSE, F_COUNT } fault_t;
static const char *const k_fault_name[F_COUNT] = {"noise bursts", "2 s silences",
                                                  "flipped bytes", "dropped bytes",
                                                  "port close/reopen"};
typedef enum { E_BUMP, E_CLIFF, E_ESTOP, E_LIFT, E_DOCK, E_EVENT, E_COUNT } event_t;
static const char *const k_event_name[E_COUNT] = {"bumps", "cliffs", "e-stops", "wheel drops",
                                                  "dock visits", "events"};

/* Input lines forced on for a while (a bump, a cliff, an e-stop). */
typedef struct {
    uint32_t mask;
    uint32_t release_ms;
    bool on;
} pulse_t;

typedef struct {
    app_t *app;
    plant_t *p;
    uart_pipe_t wire;
    uint64_t rng;
    uint32_t now;
    uint64_t elapsed_ms;
    /* ---- client ---- */
    bool busy;
    core_req_t cur;
    uint32_t sent_ms;
    bool cur_tainted;
    core_req_queue_t jobs;
    uint32_t next_setv, next_sensor, next_slow;
    unsigned sensor_idx;
    double v_m_s, w_rad_s;
    uint32_t seg_end;
    /* counters */
    unsigned long sent[CORE_REQ_KINDS], answered[CORE_REQ_KINDS], lost[CORE_REQ_KINDS];
    unsigned long requests, answers, answered_faulted, lost_faulted, lost_clean;
    unsigned long rxerr, rxerr_clean, tainted_frames, out_of_order, unsolicited;
    uint32_t first_lost_clean_ms;
    core_req_kind_t first_lost_clean_kind;
    /* odometry */
    core_pose_t pose; /* the client's, from the dead-reckoning answers */
    bool have_ts;
    uint32_t last_ts;
    unsigned long ts_wraps, ts_bad, ts_same;
    sodom_pose_t truth[TRUTH_RING];
    soak_odom_t odom;
    double path_m;
    /* health */
    hcode_t hc[HC_COUNT];
    uint32_t other_code[OTHER_MAX];
    unsigned long other_raised[OTHER_MAX];
    int nother;
    uint32_t h_codes[32];
    unsigned h_count;
    bool h_chain_ok;
    bool have_poll;
    uint32_t last_poll_ms;
    unsigned long polls, polls_incomplete;
    unsigned long basecmds[256];
    /* ---- plant events and faults ---- */
    uint32_t next_fault, next_event[E_COUNT];
    unsigned long faults[F_COUNT], events[E_COUNT];
    pulse_t bump, cliff, estop;
    uint32_t lift_release;
    bool lift_on;
    uint32_t estop_ms, lift_ms;
    uint32_t pressed_since[2];
    bool pressed[2];
    unsigned long estop_late, drop_late;
    bool estop_checked, drop_checked;
    bool docked;
    uint32_t dock_min_end;
    double dock_below_soc;
    double soc_min;
    /* ---- wraps ---- */
    unsigned long clock_wraps, enc_wraps32[2], enc_wraps16[2];
    uint32_t enc_prev[2];
    /* ---- stack ---- */
    size_t stack_base, stack_warm, stack_end, stack_seen;
} soak_t;

/* ======================================================================
 * Helpers
 * ====================================================================== */

static double rnd(soak_t *s)
{
    return plant_rand(&s->rng);
}

static double uniform(soak_t *s, double lo, double hi)
{
    return lo + (hi - lo) * rnd(s);
}

/* An exponentially distributed interval with the given mean, >= 1 ms. */
static uint32_t expo_ms(soak_t *s, double mean_s)
{
    double u = rnd(s);
    double d = -log(1.0 - u) * mean_s * 1000.0;
    return d < 1.0 ? 1u : (d > 1e9 ? 1000000000u : (uint32_t)d);
}

static bool due(uint32_t now, uint32_t at)
{
    return (int32_t)(now - at) >= 0;
}

static uint32_t enc_count(const plant_t *p, int i)
{
    return (uint32_t)(int64_t)floor(p->pos_m[i] * p->counts_per_m);
}

/* ======================================================================
 * Health
 * ====================================================================== */

static void soak_health_init(soak_t *s)
{
    static const struct {
        uint32_t code;
        const char *cause;
        bool latched;
        uint32_t lag_ms;
    } k[HC_COUNT] = {
        /* SI-10: released 500 ms after the input; evaluated every 100 ms */
        {0x010100u, "e-stop pressed", false, 1000u},
        /* MS-4: >= 1 s without a valid frame; latched until cleared */
        {0x018000u, "no clean frame for >= 1 s", true, 0u},
        /* HE-1: > 20 framing errors/s for 5 s, clears after 10 s without */
        {0x018300u, "link faults", false, 16000u},
        /* PW-7: WARN <= 30 %, cleared >= 33 %; the report moves 1 point per
         * 10 s at most (PW-5), so it may trail the true charge for minutes */
        {0x020100u, "true charge <= 34 %", false, 1800000u},
        /* SI-13: pressed >= 10 s, clears on (debounced) release */
        {0x040100u, "left bumper held >= 10 s", false, 1000u},
        {0x040101u, "right bumper held >= 10 s", false, 1000u},
    };
    for (int i = 0; i < HC_COUNT; i++) {
        s->hc[i] = (hcode_t){k[i].code, k[i].cause, k[i].latched, k[i].lag_ms, false, 0u,
                             false, false, 0u, 0, 0, 0, 0};
    }
}

static void cause(soak_t *s, int i)
{
    s->hc[i].have_cause = true;
    s->hc[i].cause_ms = s->now;
}

/* Causes that hold this millisecond. */
static void soak_health_causes(soak_t *s)
{
    const plant_t *p = s->p;
    if ((p->force_on & (1u << PLANT_LINE_ESTOP)) != 0u) {
        cause(s, HC_ESTOP);
    }
    if (!s->wire.have_clean_frame ||
        (uint32_t)(s->now - s->wire.clean_frame_ms) >= LIVENESS_MS - 5u) {
        if (s->elapsed_ms > 2000u) {
            cause(s, HC_LINK_LOST);
        }
    }
    if (pipe_fault_since(&s->wire, s->now)) {
        cause(s, HC_LINK_ERRORS);
    }
    if (p->soc <= 0.34) {
        cause(s, HC_BATTERY);
    }
    for (int b = 0; b < 2; b++) {
        if (s->pressed[b] && (uint32_t)(s->now - s->pressed_since[b]) >= 9900u) {
            cause(s, HC_BUMPER_L + b);
        }
    }
}

/* Whether code i may be listed now: its cause held within lag_ms (level
 * triggered), or happened since our last clear (latched). since_ms: the
 * earliest time a cause may have been (for a raise: the previous poll). */
static bool justified(const soak_t *s, const hcode_t *h, uint32_t since_ms)
{
    if (!h->have_cause) {
        return false;
    }
    if (h->latched) {
        return !h->have_clear || (int32_t)(h->cause_ms - h->clear_ms) > 0;
    }
    (void)s;
    return (int32_t)(h->cause_ms - (since_ms - h->lag_ms)) >= 0;
}

static void push_job(soak_t *s, core_req_t j, bool front)
{
    (void)core_req_push(&s->jobs, j, front);
}

/* A complete GET_HEALTH + GET_ERROR round. */
static void health_poll_done(soak_t *s)
{
    uint32_t since = s->have_poll ? s->last_poll_ms : s->now - 2000u;
    bool seen[HC_COUNT] = {false};
    for (unsigned k = 0; k < s->h_count; k++) {
        uint32_t id = s->h_codes[k] & 0xFFFFFFu;
        bool known = false;
        for (int i = 0; i < HC_COUNT; i++) {
            if (s->hc[i].code == id) {
                seen[i] = true;
                known = true;
            }
        }
        if (known) {
            continue;
        }
        int o = 0;
        while (o < s->nother && s->other_code[o] != id) {
            o++;
        }
        if (o == s->nother && s->nother < OTHER_MAX) {
            s->other_code[s->nother] = id;
            s->other_raised[s->nother] = 1;
            s->nother++;
            printf("info %9.1f s  health 0x%06X listed, no cause injected\n",
                   (double)s->elapsed_ms / 1000.0, (unsigned)id);
        }
    }
    for (int i = 0; i < HC_COUNT; i++) {
        hcode_t *h = &s->hc[i];
        if (seen[i] && !h->listed) {
            h->raised++;
            if (!justified(s, h, since)) {
                h->unexplained++;
                printf("info %9.1f s  health 0x%06X raised without a cause (%s)\n",
                       (double)s->elapsed_ms / 1000.0, (unsigned)h->code, h->cause);
            }
        } else if (seen[i] && h->listed && !justified(s, h, s->now)) {
            if (h->stale == 0u) {
                printf("info %9.1f s  health 0x%06X still listed, cause gone (%s)\n",
                       (double)s->elapsed_ms / 1000.0, (unsigned)h->code, h->cause);
            }
            h->stale++;
        } else if (!seen[i] && h->listed) {
            h->cleared++;
        }
        h->listed = seen[i];
        if (seen[i] && h->latched) {
            push_job(s, (core_req_t){.kind = CORE_REQ_CLEAR, .code = h->code}, false); /* the Core dismisses it */
        }
    }
    s->have_poll = true;
    s->last_poll_ms = s->now;
    s->polls++;
}

/* ======================================================================
 * Core client
 * ====================================================================== */

static void send_job(soak_t *s, const core_req_t *j)
{
    uint8_t fr[FRAME_MAX_SIZE];
    size_t fn = core_req_frame(j, fr, sizeof(fr));
    if (fn == 0u || pipe_send(&s->wire, fr, fn) != fn) {
        return;
    }
    s->cur = *j;
    s->busy = true;
    s->sent_ms = s->now;
    s->cur_tainted = false;
    s->sent[j->kind]++;
    s->requests++;
}

static bool cur_faulted(const soak_t *s)
{
    return s->cur_tainted || pipe_fault_since(&s->wire, s->sent_ms - PIPE_SETTLE_MS);
}

/* Drops the queued GET_ERRORs of a health round that cannot complete. */
static void abort_health_chain(soak_t *s)
{
    int k = 0;
    for (int i = 0; i < s->jobs.n; i++) {
        if (s->jobs.q[i].kind != CORE_REQ_ERROR) {
            s->jobs.q[k++] = s->jobs.q[i];
        }
    }
    s->jobs.n = k;
    s->h_chain_ok = false;
    s->polls_incomplete++;
}

static void on_dr(soak_t *s, const uint8_t *body, size_t n)
{
    msg_dr_ans_t dr;
    bool legacy = false;
    if (!msg_dr_ans_decode(body, n, &dr, &legacy) || legacy) {
        s->out_of_order++;
        sodom_break(&s->odom);
        return;
    }
    /* the increment closes at the last tick before the request was handled:
     * not before the request was queued minus one tick, not after now */
    uint32_t ts = dr.timestamp_ms;
    bool in_time = (int32_t)(ts - (s->sent_ms - 10u)) >= 0 && (int32_t)(s->now - ts) >= 0;
    /* OD-7: the time of the last tick included. Two requests handled within
     * one tick interval (a late one, then the next on schedule) close the
     * same tick: the second increment includes no tick, so it is empty. */
    bool forward = !s->have_ts || (int32_t)(ts - s->last_ts) > 0 ||
                   (ts == s->last_ts && dr.dx_mm_q16 == 0 && dr.dy_mm_q16 == 0 &&
                    dr.dtheta_deg_q16 == 0);
    if (s->have_ts && ts == s->last_ts && forward) {
        s->ts_same++;
    }
    if (!in_time || !forward) {
        if (s->ts_bad < 10u) {
            printf("info %9.1f s  dead-reckoning answer stamped %+d ms from the previous one, "
                   "%+d ms from the request (sent %u ms ago%s)\n",
                   (double)s->elapsed_ms / 1000.0, (int)(int32_t)(ts - s->last_ts),
                   (int)(int32_t)(ts - s->sent_ms), (unsigned)(s->now - s->sent_ms),
                   cur_faulted(s) ? ", faulted" : "");
        }
        s->ts_bad++;
        s->out_of_order++;
        sodom_break(&s->odom);
        return;
    }
    if (s->have_ts && ts < s->last_ts) {
        s->ts_wraps++;
    }
    s->have_ts = true;
    s->last_ts = ts;
    core_pose_add(&s->pose, &dr);
    sodom_pose_t cl = {s->pose.x_mm, s->pose.y_mm, s->pose.theta_rad};
    /* encoders read at tick ts saw the plant as advanced to ts - 1 */
    const sodom_pose_t *tr = &s->truth[(ts - 1u) % TRUTH_RING];
    sodom_answer(&s->odom, ts, &cl, tr);
}

/* A clean ANS for the outstanding request. */
static void on_answer(soak_t *s, const uint8_t *body, size_t n)
{
    core_req_t j = s->cur;
    bool faulted = cur_faulted(s);
    s->busy = false;
    s->answers++;
    s->answered[j.kind]++;
    if (faulted) {
        s->answered_faulted++;
    }
    if (j.kind == CORE_REQ_SETV) {
        on_dr(s, body, n);
        return;
    }
    core_ans_t a;
    bool ok = core_ans_decode(j.kind, body, n, &a);
    switch (j.kind) {
    case CORE_REQ_HEALTH:
        if (ok) {
            s->h_count = a.m.health.error_count > 32u ? 32u : a.m.health.error_count;
            s->h_chain_ok = true;
            memset(s->h_codes, 0, sizeof(s->h_codes));
            if (s->h_count == 0u) {
                health_poll_done(s);
            } else {
                push_job(s, (core_req_t){.kind = CORE_REQ_ERROR}, true);
            }
        }
        break;
    case CORE_REQ_ERROR:
        if (ok && s->h_chain_ok && j.id < 32u) {
            s->h_codes[j.id] = a.m.error.error_code;
            if ((unsigned)j.id + 1u < s->h_count) {
                push_job(s, (core_req_t){.kind = CORE_REQ_ERROR, .id = (uint8_t)(j.id + 1u)}, true);
            } else {
                health_poll_done(s);
            }
        }
        break;
    case CORE_REQ_POLL:
        if (ok && a.m.poll.present) {
            s->basecmds[a.m.poll.code]++;
            push_job(s, (core_req_t){.kind = CORE_REQ_POLL_ACK}, true);
        }
        break;
    case CORE_REQ_CLEAR:
        for (int i = 0; ok && i < HC_COUNT; i++) {
            if (s->hc[i].code == j.code) {
                s->hc[i].have_clear = true;
                s->hc[i].clear_ms = s->now;
            }
        }
        break;
    default: /* status, bumpers, sensors, motor, event, poll ack: decoded is all */
        break;
    }
    if (!ok) {
        s->out_of_order++; /* a clean answer that is not one to this request */
    }
}

static void give_up(soak_t *s)
{
    core_req_t j = s->cur;
    s->busy = false;
    s->lost[j.kind]++;
    if (cur_faulted(s)) {
        s->lost_faulted++;
    } else {
        if (s->lost_clean == 0u) {
            s->first_lost_clean_ms = s->now;
            s->first_lost_clean_kind = j.kind;
        }
        s->lost_clean++;
    }
    if (j.kind == CORE_REQ_SETV) {
        sodom_break(&s->odom); /* its increment may be gone with the answer */
    }
    if (j.kind == CORE_REQ_HEALTH || j.kind == CORE_REQ_ERROR) {
        abort_health_chain(s);
    }
    pipe_client_flush(&s->wire);
}

static void client_rx(soak_t *s)
{
    pipe_frame_t f;
    while (pipe_take_frame(&s->wire, &f)) {
        if (f.tainted) {
            /* not a verbatim firmware frame: a fault made or changed it */
            s->tainted_frames++;
            s->cur_tainted = s->cur_tainted || s->busy;
            continue;
        }
        if (!s->busy) {
            s->unsolicited++;
            s->out_of_order++;
            continue;
        }
        if (f.status == FRAME_CMD_ANS_RXERR) {
            /* the base saw a broken frame; it answers ours separately */
            s->rxerr++;
            if (!cur_faulted(s)) {
                s->rxerr_clean++;
            }
            continue;
        }
        if (f.status != FRAME_CMD_ANS) {
            s->out_of_order++;
            continue;
        }
        on_answer(s, f.body, f.len);
    }
}

static void new_segment(soak_t *s)
{
    s->seg_end = s->now + (uint32_t)uniform(s, 500.0, 6000.0);
    if (s->docked || rnd(s) < 0.2) {
        s->v_m_s = 0.0;
        s->w_rad_s = 0.0;
        return;
    }
    /* within motion.v_max_mm_s 500 and w_max_mrad_s 2000 (CF-5) */
    s->v_m_s = uniform(s, -0.2, 0.45);
    s->w_rad_s = uniform(s, -1.8, 1.8);
}

static const core_req_kind_t k_sensor_cycle[] = {CORE_REQ_STATUS, CORE_REQ_BUMPERS,
                                                 CORE_REQ_SENSORS};

static void client_step(soak_t *s)
{
    client_rx(s);
    if (s->busy && (uint32_t)(s->now - s->sent_ms) >= TIMEOUT_MS) {
        give_up(s);
    }
    if (due(s->now, s->seg_end)) {
        new_segment(s);
    }
    if (s->busy || pipe_is_closed(&s->wire) || pipe_client_queued(&s->wire) > 0u) {
        return;
    }
    core_req_t j;
    if (due(s->now, s->next_setv)) {
        s->next_setv += SETV_PERIOD_MS;
        if (due(s->now, s->next_setv)) {
            s->next_setv = s->now + SETV_PERIOD_MS;
        }
        j = (core_req_t){.kind = CORE_REQ_SETV, .v_m_s = s->v_m_s, .w_rad_s = s->w_rad_s};
    } else if (core_req_pop(&s->jobs, &j)) {
        /* the queued request */
    } else if (due(s->now, s->next_sensor)) {
        s->next_sensor = s->now + SENSOR_PERIOD_MS;
        j = (core_req_t){.kind = k_sensor_cycle[s->sensor_idx++ % 3u]};
    } else if (due(s->now, s->next_slow)) {
        s->next_slow = s->now + SLOW_PERIOD_MS;
        j = (core_req_t){.kind = CORE_REQ_HEALTH};
        push_job(s, (core_req_t){.kind = CORE_REQ_POLL}, false);
        push_job(s, (core_req_t){.kind = CORE_REQ_MOTOR}, false);
    } else {
        return;
    }
    send_job(s, &j);
}

/* ======================================================================
 * Plant events and link faults
 * ====================================================================== */

static void force_lines(plant_t *p, uint32_t mask, bool on)
{
    if (on) {
        p->force_on |= mask;
    } else {
        p->force_on &= ~mask;
    }
    p->force_off &= ~mask;
}

static void inject_fault(soak_t *s)
{
    fault_t f = (fault_t)(unsigned)(rnd(s) * (double)F_COUNT);
    pipe_dir_t d = rnd(s) < 0.5 ? PIPE_TO_FW : PIPE_TO_CLIENT;
    switch (f) {
    case F_NOISE: /* mostly short bursts; one in ten long enough for LINK_ERRORS */
        pipe_noise(&s->wire, s->now,
                   rnd(s) < 0.1 ? (uint32_t)uniform(s, 5500.0, 7000.0)
                                : (uint32_t)uniform(s, 20.0, 400.0));
        break;
    case F_SILENCE:
        pipe_drop(&s->wire, s->now, 2000u);
        break;
    case F_FLIP:
        pipe_flip(&s->wire, d, 1u + (unsigned)(rnd(s) * 3.0));
        break;
    case F_LOSE:
        pipe_lose(&s->wire, d, 1u + (unsigned)(rnd(s) * 3.0));
        break;
    case F_CLOSE:
    case F_COUNT:
    default:
        f = F_CLOSE;
        pipe_close(&s->wire, s->now, (uint32_t)uniform(s, 50.0, 1500.0));
        break;
    }
    s->faults[f]++;
}

static void dock_enter(soak_t *s)
{
    plant_t *p = s->p;
    p->dock_present = true;
    p->dock_x = p->x_m;
    p->dock_y = p->y_m;
    p->dock_th = p->th_rad;
    p->dock_powered = true;
    s->docked = true;
    s->dock_min_end = s->now + 60000u;
    s->events[E_DOCK]++;
    s->v_m_s = 0.0;
    s->w_rad_s = 0.0;
}

static void pulse_start(soak_t *s, pulse_t *q, uint32_t mask, double hold_ms)
{
    q->mask = mask;
    q->release_ms = s->now + (uint32_t)hold_ms;
    force_lines(s->p, mask, true);
    q->on = true;
}

/* Gives the lines back to the plant when the hold time is over. */
static void pulse_step(soak_t *s, pulse_t *q)
{
    if (q->on && due(s->now, q->release_ms)) {
        force_lines(s->p, q->mask, false);
        q->on = false;
    }
}

static void plant_events(soak_t *s)
{
    plant_t *p = s->p;
    uint32_t now = s->now;
    if (due(now, s->next_fault)) {
        inject_fault(s);
        s->next_fault = now + expo_ms(s, 20.0);
    }
    if (due(now, s->next_event[E_BUMP]) && !s->bump.on) {
        unsigned which = (unsigned)(rnd(s) * 3.0);
        uint32_t mask = which == 0u ? 1u << PLANT_LINE_BUMPER_L
                        : which == 1u ? 1u << PLANT_LINE_BUMPER_R
                                      : (1u << PLANT_LINE_BUMPER_L) | (1u << PLANT_LINE_BUMPER_R);
        double hold = rnd(s) < 0.05 ? uniform(s, 10500.0, 13000.0) : uniform(s, 30.0, 500.0);
        pulse_start(s, &s->bump, mask, hold);
        s->events[E_BUMP]++;
        s->next_event[E_BUMP] = now + expo_ms(s, 30.0);
    }
    pulse_step(s, &s->bump);
    if (due(now, s->next_event[E_CLIFF]) && !s->cliff.on) {
        uint32_t mask = 1u << (PLANT_LINE_CLIFF0 + (unsigned)(rnd(s) * 4.0));
        pulse_start(s, &s->cliff, mask, uniform(s, 50.0, 800.0));
        s->events[E_CLIFF]++;
        s->next_event[E_CLIFF] = now + expo_ms(s, 60.0);
    }
    pulse_step(s, &s->cliff);
    if (due(now, s->next_event[E_ESTOP]) && !s->estop.on) {
        pulse_start(s, &s->estop, 1u << PLANT_LINE_ESTOP, uniform(s, 1000.0, 6000.0));
        s->estop_ms = now;
        s->estop_checked = false;
        s->events[E_ESTOP]++;
        s->next_event[E_ESTOP] = now + expo_ms(s, 900.0);
    }
    pulse_step(s, &s->estop);
    if (due(now, s->next_event[E_LIFT]) && !s->lift_on) {
        unsigned which = (unsigned)(rnd(s) * 3.0);
        p->lifted[0] = which != 1u;
        p->lifted[1] = which != 0u;
        s->lift_release = now + (uint32_t)uniform(s, 300.0, 3000.0);
        s->lift_on = true;
        s->lift_ms = now;
        s->drop_checked = false;
        s->events[E_LIFT]++;
        s->next_event[E_LIFT] = now + expo_ms(s, 600.0);
    }
    if (s->lift_on && due(now, s->lift_release)) {
        p->lifted[0] = p->lifted[1] = false;
        s->lift_on = false;
    }
    /* dock visits: when the charge falls below a threshold drawn per
     * cycle (sometimes below the 30 % warning), until 95 % */
    if (!s->docked && p->soc < s->dock_below_soc) {
        dock_enter(s);
    }
    if (s->docked && (fabs(p->v_m_s) > 0.0005 || fabs(p->w_rad_s) > 0.005)) {
        /* still ramping down after the stop: the dock is where it stops */
        p->dock_x = p->x_m;
        p->dock_y = p->y_m;
        p->dock_th = p->th_rad;
    }
    if (s->docked && p->soc >= 0.95 && due(now, s->dock_min_end)) {
        p->dock_present = false;
        s->docked = false;
        s->dock_below_soc = uniform(s, 0.22, 0.5);
    }
    if (due(now, s->next_event[E_EVENT])) {
        static const uint8_t k_events[] = {
            MSG_EVENT_LIDAR_CONN_FAIL, MSG_EVENT_LIDAR_RAMPUP_FAIL, MSG_EVENT_SYSTEM_UP_OK,
            MSG_EVENT_CORE_DISCONNECT, MSG_EVENT_START_SWEEP,       MSG_EVENT_END_SWEEP,
            MSG_EVENT_START_VACUUM,    MSG_EVENT_END_VACUUM,        0x42u /* unknown: counted */};
        uint8_t code = k_events[(unsigned)(rnd(s) * (double)sizeof(k_events))];
        push_job(s, (core_req_t){.kind = CORE_REQ_EVENT, .id = code}, false);
        s->events[E_EVENT]++;
        s->next_event[E_EVENT] = now + expo_ms(s, 20.0);
    }
    /* bumper hold times for SI-13 */
    for (int b = 0; b < 2; b++) {
        bool on = (p->force_on & (1u << (PLANT_LINE_BUMPER_L + (unsigned)b))) != 0u;
        if (on && !s->pressed[b]) {
            s->pressed_since[b] = now;
        }
        s->pressed[b] = on;
    }
}

/* Physical reactions the plant can see, independent of any answer. */
static void safety_watch(soak_t *s)
{
    const plant_t *p = s->p;
    if (s->estop.on && !s->estop_checked && (uint32_t)(s->now - s->estop_ms) >= ESTOP_REACT_MS) {
        s->estop_checked = true;
        if (p->enabled) {
            s->estop_late++; /* SI-10: drives disabled */
        }
    }
    if (s->lift_on && !s->drop_checked && (uint32_t)(s->now - s->lift_ms) >= DROP_STOP_MS) {
        s->drop_checked = true;
        if (fabs(p->set_m_s[0]) > 0.001 || fabs(p->set_m_s[1]) > 0.001) {
            s->drop_late++; /* SI-9: both wheels at zero */
        }
    }
}

/* ======================================================================
 * Running
 * ====================================================================== */

static void fw_pass(void *arg)
{
    app_t *a = arg;
    app_step(a);
    app_step(a);
}

static void nothing(void *arg)
{
    (void)arg;
}

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int g_passed;
static int g_failed;

static void check(bool ok, const char *what, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static void check(bool ok, const char *what, const char *fmt, ...)
{
    char detail[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(detail, sizeof(detail), fmt, ap);
    va_end(ap);
    if (ok) {
        g_passed++;
    } else {
        g_failed++;
    }
    printf("%s  %s  (%s)\n", ok ? "PASS" : "FAIL", what, detail);
}

static void track_wraps(soak_t *s)
{
    for (int i = 0; i < 2; i++) {
        uint32_t c = enc_count(s->p, i);
        int32_t d = (int32_t)(c - s->enc_prev[i]);
        if ((d > 0 && c < s->enc_prev[i]) || (d < 0 && c > s->enc_prev[i])) {
            s->enc_wraps32[i]++;
        }
        if ((d > 0 && (c & 0xFFFFu) < (s->enc_prev[i] & 0xFFFFu)) ||
            (d < 0 && (c & 0xFFFFu) > (s->enc_prev[i] & 0xFFFFu))) {
            s->enc_wraps16[i]++;
        }
        s->enc_prev[i] = c;
    }
}

static void summary(soak_t *s, double hours, double wall_s)
{
    const app_t *a = s->app;
    printf("soak: %.2f h of robot time in %.1f s wall (%.0fx), path %.2f km\n", hours, wall_s,
           wall_s > 0.0 ? hours * 3600.0 / wall_s : 0.0, s->path_m / 1000.0);
    printf("requests: %lu sent, %lu answered (%lu of them after a fault), %lu lost "
           "(%lu with a fault injected, %lu without), %lu ANS_RXERR, %lu tainted frames "
           "dropped, %lu out of order (%lu unsolicited)\n",
           s->requests, s->answers, s->answered_faulted, s->lost_faulted + s->lost_clean,
           s->lost_faulted, s->lost_clean, s->rxerr, s->tainted_frames, s->out_of_order,
           s->unsolicited);
    for (size_t i = 0; i < sizeof(k_mix) / sizeof(k_mix[0]); i++) {
        core_req_kind_t k = k_mix[i];
        printf("  %-26s %9lu sent %9lu answered %7lu lost\n", core_req_name(k), s->sent[k],
               s->answered[k], s->lost[k]);
    }
    printf("faults injected:");
    for (int f = 0; f < F_COUNT; f++) {
        printf(" %lu %s%s", s->faults[f], k_fault_name[f], f + 1 < F_COUNT ? "," : "\n");
    }
    printf("  wire: %lu noise bytes, %lu bytes lost, %lu bytes flipped, %lu closes\n",
           s->wire.noise_bytes, s->wire.dropped_bytes, s->wire.flipped_bytes, s->wire.closes);
    printf("plant events:");
    for (int e = 0; e < E_COUNT; e++) {
        printf(" %lu %s%s", s->events[e], k_event_name[e], e + 1 < E_COUNT ? "," : "\n");
    }
    printf("odometry: %lu windows of >= %.0f s checked (%.2f km), %lu abandoned; worst "
           "%.3f mm of a %.3f mm bound (%.0f %%), heading %.4f of %.4f mrad; largest window "
           "error %.3f mm\n",
           s->odom.windows, s->odom.window_ms / 1000.0, s->odom.sum_path_m / 1000.0,
           s->odom.broken, s->odom.worst_err_mm, s->odom.worst_bound_mm,
           100.0 * s->odom.worst_ratio, s->odom.worst_th_err_rad * 1000.0,
           s->odom.worst_th_bound_rad * 1000.0, s->odom.max_err_mm);
    printf("  accumulated over the run (lost increments included, not bounded): %.1f mm, "
           "heading %.2f deg\n",
           hypot(s->pose.x_mm - s->p->x_m * 1000.0, s->pose.y_mm - s->p->y_m * 1000.0),
           fabs(remainder(s->pose.theta_rad - s->p->th_rad, 2.0 * M_PI)) / DEG);
    printf("health: %lu complete polls (%lu incomplete)\n", s->polls, s->polls_incomplete);
    for (int i = 0; i < HC_COUNT; i++) {
        const hcode_t *h = &s->hc[i];
        printf("  0x%06X %-28s raised %5lu cleared %5lu%s  without cause %lu, stale %lu\n",
               (unsigned)h->code, h->cause, h->raised, h->cleared, h->listed ? " (listed)" : "",
               h->unexplained, h->stale);
    }
    for (int o = 0; o < s->nother; o++) {
        printf("  0x%06X (not injected)              raised\n", (unsigned)s->other_code[o]);
    }
    printf("  base commands polled: 0x90 GET_HEALTH %lu\n", s->basecmds[0x90]);
    printf("wraps: u32 ms clock %lu (dead-reckoning timestamps %lu), u32 encoder counts "
           "left %lu right %lu, low 16 bits left %lu right %lu\n",
           s->clock_wraps, s->ts_wraps, s->enc_wraps32[0], s->enc_wraps32[1],
           s->enc_wraps16[0], s->enc_wraps16[1]);
    printf("stack: firmware pass on a painted %u B stack: %zu B after warm-up, %zu B at the "
           "end (%zu B of them the context switch)\n",
           SOAK_STACK_BYTES, s->stack_warm, s->stack_end, s->stack_base);
    printf("firmware: frames %u, answers %u, link errors sent %u, checksum %u, tick overruns %u\n",
           a->core.rx.stats.frames_accepted, a->core.link.answers_sent,
           a->core.link.error_frames_sent, a->core.rx.stats.checksum_fails, a->tick_overruns);
}

static void checks(soak_t *s)
{
    check(s->lost_clean == 0u, "no request lost without a fault",
          "%lu lost without, %lu with a fault injected%s%s", s->lost_clean, s->lost_faulted,
          s->lost_clean > 0u ? "; first: " : "",
          s->lost_clean > 0u ? core_req_name(s->first_lost_clean_kind) : "");
    check(s->rxerr_clean == 0u, "no error frame without a fault", "%lu of %lu ANS_RXERR",
          s->rxerr_clean, s->rxerr);
    check(s->out_of_order == 0u, "answers in order",
          "%lu out of order (%lu unsolicited, %lu timestamps off; %lu empty answers "
          "closing the same tick)", s->out_of_order, s->unsolicited, s->ts_bad, s->ts_same);
    bool faults_all = true;
    for (int f = 0; f < F_COUNT; f++) {
        faults_all = faults_all && s->faults[f] > 0u;
    }
    check(faults_all && s->answered_faulted > 0u, "every fault kind injected, answers after faults",
          "%lu answered after a fault", s->answered_faulted);
    check(s->odom.windows > 0u && s->odom.failed == 0u, "odometry within the encoder bound",
          "%lu of %lu windows over the bound, worst %.0f %% of it", s->odom.failed,
          s->odom.windows, 100.0 * s->odom.worst_ratio);
    unsigned long unexplained = 0;
    unsigned long stale = 0;
    unsigned long left = 0;
    for (int i = 0; i < HC_COUNT; i++) {
        unexplained += s->hc[i].unexplained;
        stale += s->hc[i].stale;
        if (s->hc[i].listed && !justified(s, &s->hc[i], s->now)) {
            left++;
        }
    }
    unexplained += (unsigned long)s->nother;
    check(unexplained == 0u, "every health entry raised had a cause",
          "%lu without (%d codes never injected)", unexplained, s->nother);
    check(stale == 0u && left == 0u, "health entries cleared with their causes",
          "%lu polls listed an entry after its cause, %lu left at the end without one", stale,
          left);
    check(s->clock_wraps >= 1u && s->ts_wraps >= 1u, "u32 ms clock wrap passed",
          "clock %lu, answer timestamps %lu", s->clock_wraps, s->ts_wraps);
    check(s->enc_wraps32[0] + s->enc_wraps32[1] >= 1u, "u32 encoder wrap passed",
          "left %lu, right %lu", s->enc_wraps32[0], s->enc_wraps32[1]);
    check(s->estop_late == 0u && s->drop_late == 0u, "e-stop and wheel drop stop the wheels",
          "%lu e-stops not disabled after %u ms, %lu drops not at zero after %u ms",
          s->estop_late, ESTOP_REACT_MS, s->drop_late, DROP_STOP_MS);
    check(s->stack_end == s->stack_warm && s->stack_end < SOAK_STACK_BYTES,
          "stack high-water mark constant after warm-up", "%zu B after warm-up, %zu B at the end",
          s->stack_warm, s->stack_end);
}

int soak_run(app_t *app, plant_t *plant, double hours, uint64_t seed)
{
    static soak_t soak;
    soak_t *s = &soak;
    memset(s, 0, sizeof(*s));
    s->app = app;
    s->p = plant;
    s->rng = seed != 0u ? seed * 0x9E3779B97F4A7C15ull : 0x5EED5EED5EEDull;
    if (seed != 0u) {
        plant->rng = seed;
    }
    /* the plant: the wheels 5 m before the u32 count wrap, a fast charger
     * (6 A) so that the robot spends most of its time driving */
    double start_m = (double)ENC_START_COUNTS / plant->counts_per_m + 0.5 / plant->counts_per_m;
    plant->pos_m[0] = start_m;
    plant->pos_m[1] = start_m;
    plant->charge_a = 6.0;
    s->dock_below_soc = 0.4;
    pipe_init(&s->wire, 115200.0 / 10.0 / 1000.0, &plant->rng);
    core_req_queue_init(&s->jobs, JOBS_MAX);
    soak_health_init(s);
    /* CF-5 default geom.um_per_count: 156.4945 um */
    sodom_init(&s->odom, 1.0 / plant->counts_per_m, 156.4945e-6, plant->track_m);

    s->now = START_MS;
    pipe_attach(&s->wire);
    hal_linux_time_sim(true, s->now);
    hal_linux_provider_t pr = plant_provider(plant);
    hal_linux_set_provider(&pr);
    plant_step(plant, s->now - 1u);
    app_init(app, NULL, 1000u);
    s->enc_prev[0] = enc_count(plant, 0);
    s->enc_prev[1] = enc_count(plant, 1);

    soak_stack_init(nothing, NULL);
    soak_stack_run();
    s->stack_base = soak_stack_mark();
    soak_stack_init(fw_pass, app);

    uint64_t total_ms = (uint64_t)llround(hours * 3600.0 * 1000.0);
    uint64_t warm_ms = total_ms / 10u;
    s->next_setv = s->now;
    s->next_sensor = s->now + 5u;
    s->next_slow = s->now + 500u;
    s->next_fault = s->now + expo_ms(s, 20.0);
    for (int e = 0; e < E_COUNT; e++) {
        s->next_event[e] = s->now + expo_ms(s, 30.0);
    }
    new_segment(s);
    double w0 = wall_now();
    double px = plant->x_m;
    double py = plant->y_m;
    double pth = plant->th_rad;
    uint64_t report_every = 3600000u; /* an info line per hour of robot time */
    for (s->elapsed_ms = 0; s->elapsed_ms < total_ms; s->elapsed_ms++) {
        uint32_t t = START_MS + (uint32_t)s->elapsed_ms;
        if (t < s->now) {
            s->clock_wraps++;
        }
        s->now = t;
        hal_linux_time_sim(true, t);
        plant_events(s);
        client_step(s);
        pipe_step(&s->wire, t);
        soak_stack_run();
        plant_step(plant, t);
        double ds = hypot(plant->x_m - px, plant->y_m - py);
        double dth = remainder(plant->th_rad - pth, 2.0 * M_PI);
        px = plant->x_m;
        py = plant->y_m;
        pth = plant->th_rad;
        s->path_m += ds;
        s->truth[t % TRUTH_RING] = (sodom_pose_t){plant->x_m * 1000.0, plant->y_m * 1000.0,
                                                  plant->th_rad};
        sodom_truth_ms(&s->odom, plant->v_m_s, plant->w_rad_s, plant->speed_m_s, ds, dth);
        if (plant->lifted[0] || plant->lifted[1] || plant->stalled) {
            sodom_break(&s->odom); /* the body does not follow the wheels */
        }
        soak_health_causes(s);
        safety_watch(s);
        track_wraps(s);
        if ((s->elapsed_ms + 1u) % 1000u == 0u) {
            size_t mk = soak_stack_mark();
            if (mk != s->stack_seen) {
                printf("info %9.1f s  stack high-water mark %zu B (%s%s%s%s)\n",
                       (double)(s->elapsed_ms + 1u) / 1000.0, mk, s->docked ? "docked " : "",
                       plant->charging ? "charging " : "", s->estop.on ? "e-stop " : "",
                       s->lift_on ? "wheel drop" : "");
                s->stack_seen = mk;
            }
        }
        if (s->elapsed_ms + 1u == warm_ms) {
            s->stack_warm = soak_stack_mark();
        }
        if ((s->elapsed_ms + 1u) % report_every == 0u) {
            printf("info %9.1f s  %lu requests, %lu lost, stack %zu B, charge %.0f %%, %.0f s wall,"
                   " command %.2f m/s %.2f rad/s, pose %.2f %.2f m\n",
                   (double)(s->elapsed_ms + 1u) / 1000.0, s->requests,
                   s->lost_clean + s->lost_faulted, soak_stack_mark(), plant->soc * 100.0,
                   wall_now() - w0, s->v_m_s, s->w_rad_s, plant->x_m, plant->y_m);
            fflush(stdout);
        }
    }
    s->stack_end = soak_stack_mark();
    if (warm_ms == 0u) {
        s->stack_warm = s->stack_end;
    }
    pipe_attach(NULL);
    double wall_s = wall_now() - w0;
    summary(s, hours, wall_s);
    checks(s);
    printf("%d passed, %d failed\n", g_passed, g_failed);
    fflush(stdout);
    return g_failed == 0 ? 0 : 1;
}
