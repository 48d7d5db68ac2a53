/* SPDX-License-Identifier: MIT */
/* Scenario runner: see scenario.h and docs/simulator.md. */
#include "scenario.h"

#include "host_parse.h"
#include "msg_text.h"
#include <ctype.h>
#include <stdarg.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hal_linux/hal_linux.h"
#include "proto/frame.h"
#include "proto/msg.h"
#include "uart_pipe.h"

#define DEG (M_PI / 180.0)
#define EPS_SPEED 0.001 /* m/s: "0" for a wheel speed */

/* ======================================================================
 * Parsing helpers
 * ====================================================================== */

static bool num(const char *s, double *v)
{
    return host_parse_double(s, v);
}

/* "1.5", "1.5s", "50ms" -> milliseconds */
static bool dur_ms(const char *s, uint32_t *ms)
{
    if (s == NULL) {
        return false;
    }
    char tmp[64];
    snprintf(tmp, sizeof(tmp), "%s", s);
    size_t n = strlen(tmp);
    double scale = 1000.0;
    if (n > 2u && strcmp(&tmp[n - 2u], "ms") == 0) {
        tmp[n - 2u] = '\0';
        scale = 1.0;
    } else if (n > 1u && tmp[n - 1u] == 's') {
        tmp[n - 1u] = '\0';
    }
    double v = 0.0;
    if (!num(tmp, &v) || v < 0.0 || v * scale > 4.0e9) {
        return false;
    }
    *ms = (uint32_t)llround(v * scale);
    return true;
}

static bool code32(const char *s, uint32_t *v)
{
    if (s == NULL || *s == '\0') {
        return false;
    }
    char *end = NULL;
    errno = 0;
    unsigned long long x = strtoull(s, &end, 0);
    if (errno != 0 || end == s || *end != '\0' || x > 0xFFFFFFFFull) {
        return false;
    }
    *v = (uint32_t)x;
    return true;
}

typedef enum { OP_LT, OP_LE, OP_GT, OP_GE, OP_EQ, OP_NE } op_t;

static bool parse_op(const char *s, op_t *op)
{
    static const struct {
        const char *t;
        op_t op;
    } k[] = {{"<", OP_LT}, {"<=", OP_LE}, {">", OP_GT}, {">=", OP_GE}, {"==", OP_EQ}, {"!=", OP_NE}};
    for (size_t i = 0; s != NULL && i < sizeof(k) / sizeof(k[0]); i++) {
        if (strcmp(s, k[i].t) == 0) {
            *op = k[i].op;
            return true;
        }
    }
    return false;
}

/* Comparisons with a tolerance eps for ==, <= and >= (speeds near zero). */
static bool cmp(double a, op_t op, double b, double eps)
{
    switch (op) {
    case OP_LT:
        return a < b;
    case OP_LE:
        return a <= b + eps;
    case OP_GT:
        return a > b;
    case OP_GE:
        return a >= b - eps;
    case OP_EQ:
        return fabs(a - b) <= eps;
    case OP_NE:
    default:
        return fabs(a - b) > eps;
    }
}

static int wheel_sel(const char *s)
{
    if (s == NULL) {
        return -1;
    }
    if (strcmp(s, "left") == 0) {
        return 1;
    }
    if (strcmp(s, "right") == 0) {
        return 2;
    }
    if (strcmp(s, "both") == 0) {
        return 3;
    }
    return -1;
}

static int onoff(const char *s)
{
    if (s == NULL) {
        return -1;
    }
    if (strcmp(s, "on") == 0 || strcmp(s, "yes") == 0 || strcmp(s, "true") == 0) {
        return 1;
    }
    if (strcmp(s, "off") == 0 || strcmp(s, "no") == 0 || strcmp(s, "false") == 0) {
        return 0;
    }
    if (strcmp(s, "auto") == 0) {
        return 2;
    }
    return -1;
}

/* ======================================================================
 * Runner state
 * ====================================================================== */

typedef enum {
    RQ_NONE,
    RQ_SETV,
    RQ_STATUS,
    RQ_SENSORS,
    RQ_BUMPERS,
    RQ_MOTOR,
    RQ_HEALTH,  /* GET_HEALTH then GET_ERROR for every id */
    RQ_ERROR,
    RQ_BASECMD, /* POLL_BASE_CMD (+ ANS) */
    RQ_BASEACK,
    RQ_EVENT,
    RQ_CLEAR,
    RQ_CONNECT,
} rq_t;

#define CHECKS_MAX SCN_LINES_MAX
#define JOBS_MAX 64
#define TRACK_MAX 8

typedef struct {
    const scn_line_t *ln;
    rq_t kind;
    uint32_t due_ms;
    int tries;
    bool done;
    int basecmd_polls;
} pcheck_t; /* a check that needs an answer from the base */

typedef struct {
    rq_t kind;
    uint8_t arg8;
    uint32_t arg32;
    pcheck_t *check;
} job_t;

typedef struct {
    uint32_t code;       /* bits 23:0 */
    int level;           /* last seen level byte, 0 = absent */
    int changes;
} track_t;

typedef struct {
    const scn_t *s;
    const scn_opts_t *opt;
    app_t *app;
    plant_t *p;
    scn_result_t *res;
    uint32_t now;
    /* wire */
    uart_pipe_t wire;
    /* client */
    bool unplugged;
    bool motion_on;
    bool wander;
    double wander_v, wander_w;
    uint32_t wander_period, next_wander;
    double v;
    double w;
    uint32_t motion_period;
    uint32_t next_motion;
    bool poll_on;
    uint32_t poll_period;
    uint32_t next_poll;
    unsigned poll_idx;
    rq_t busy;
    job_t cur;
    uint32_t sent_ms;
    job_t jobs[JOBS_MAX];
    int njobs;
    /* health collection */
    uint8_t h_count;
    uint8_t h_next;
    uint32_t h_codes[32];
    uint32_t h_period;
    uint32_t next_health;
    track_t track[TRACK_MAX];
    int ntrack;
    /* odometry */
    double ox, oy, oth; /* mm, rad */
    bool have_odom;
    uint32_t odom_base_ms;
    /* last decoded answers */
    msg_status_ans_t status;
    msg_bumper_ans_t bumpers;
    msg_sensor_data_ans_t sensors;
    msg_motor_data_ans_t motor;
    /* checks */
    pcheck_t checks[CHECKS_MAX];
    int nchecks;
    /* ranged checks in progress: index into lines, failed flag */
    bool range_failed[SCN_LINES_MAX];
    bool range_done[SCN_LINES_MAX];
    /* button releases */
    uint32_t release_at[32];
    /* start pose for path length */
    double last_x, last_y;
} run_t;

static void report(run_t *r, const scn_line_t *ln, bool ok, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void report(run_t *r, const scn_line_t *ln, bool ok, const char *fmt, ...)
{
    char detail[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(detail, sizeof(detail), fmt, ap);
    va_end(ap);
    if (ok) {
        r->res->passed++;
    } else {
        r->res->failed++;
    }
    printf("%s %8.3f s  line %d: %s  (%s)\n", ok ? "PASS" : "FAIL", (double)r->now / 1000.0,
           ln->line_no, ln->text, detail);
    fflush(stdout);
}

/* ======================================================================
 * Core client
 * ====================================================================== */

static void send_payload(run_t *r, const uint8_t *pl, size_t n)
{
    uint8_t fr[FRAME_MAX_SIZE];
    size_t fn = frame_encode(fr, sizeof(fr), true, FRAME_CMD_CTRL_BUS, pl, n);
    (void)pipe_send(&r->wire, fr, fn);
    r->sent_ms = r->now;
    r->res->requests++;
}

static int32_t q16(double v)
{
    return (int32_t)llround(v * 65536.0);
}

static void send_job(run_t *r, const job_t *j)
{
    uint8_t pl[32];
    cur_w_t w = cur_w_init(pl, sizeof(pl));
    switch (j->kind) {
    case RQ_SETV: {
        msg_setv_req_t m = {q16(r->v), 0, q16(r->w)};
        (void)msg_setv_req_encode(&w, &m);
        break;
    }
    case RQ_STATUS:
        (void)msg_req_encode_simple(&w, MSG_SUB_GET_BASE_STATUS);
        break;
    case RQ_SENSORS:
        (void)msg_req_encode_simple(&w, MSG_SUB_GET_BASE_SENSOR_DATA);
        break;
    case RQ_BUMPERS:
        (void)msg_req_encode_simple(&w, MSG_SUB_GET_BASE_BUMPER_DATA);
        break;
    case RQ_MOTOR:
        (void)msg_req_encode_simple(&w, MSG_SUB_GET_BASE_MOTOR_DATA);
        break;
    case RQ_HEALTH: {
        msg_health_req_t m = {MSG_HEALTH_GET_HEALTH, 0u, 0u};
        (void)msg_health_req_encode(&w, &m);
        break;
    }
    case RQ_ERROR: {
        msg_health_req_t m = {MSG_HEALTH_GET_ERROR, j->arg8, 0u};
        (void)msg_health_req_encode(&w, &m);
        break;
    }
    case RQ_CLEAR: {
        msg_health_req_t m = {MSG_HEALTH_CLR_ERROR, 0u, j->arg32};
        (void)msg_health_req_encode(&w, &m);
        break;
    }
    case RQ_BASECMD:
        (void)msg_req_encode_simple(&w, MSG_SUB_POLL_BASE_CMD);
        break;
    case RQ_BASEACK:
        (void)msg_req_encode_simple(&w, MSG_SUB_POLL_BASE_ANS_CMD);
        break;
    case RQ_EVENT: {
        msg_event_req_t m = {j->arg8};
        (void)msg_event_req_encode(&w, &m);
        break;
    }
    case RQ_CONNECT: {
        msg_connect_req_t m = {MSG_PROTOCOL_VERSION};
        (void)msg_connect_req_encode(&w, &m);
        break;
    }
    case RQ_NONE:
    default:
        return;
    }
    r->cur = *j;
    r->busy = j->kind;
    send_payload(r, pl, w.used);
}

static void push_job(run_t *r, job_t j, bool front)
{
    if (r->njobs >= JOBS_MAX) {
        return;
    }
    if (front) {
        memmove(&r->jobs[1], &r->jobs[0], (size_t)r->njobs * sizeof(job_t));
        r->jobs[0] = j;
    } else {
        r->jobs[r->njobs] = j;
    }
    r->njobs++;
}

static void eval_check(run_t *r, pcheck_t *c, bool answered);

static int level_of(uint32_t code)
{
    return (int)(code >> 24);
}

static const char *level_name(int lb)
{
    switch (lb) {
    case 0:
        return "absent";
    case 1:
        return "WARN";
    case 2:
        return "ERROR";
    case 3:
    case 4:
        return "FATAL";
    default:
        return "?";
    }
}

static void health_done(run_t *r)
{
    for (int i = 0; i < r->ntrack; i++) {
        track_t *t = &r->track[i];
        int lvl = 0;
        for (unsigned k = 0; k < r->h_count && k < 32u; k++) {
            if ((r->h_codes[k] & 0xFFFFFFu) == t->code) {
                lvl = level_of(r->h_codes[k]);
            }
        }
        if (lvl != t->level) {
            t->changes++;
            if (r->opt->verbose) {
                printf("info %8.3f s  health 0x%06X %s -> %s\n", (double)r->now / 1000.0,
                       (unsigned)t->code, level_name(t->level), level_name(lvl));
            }
            t->level = lvl;
        }
    }
}

/* An answer (status, body) to the outstanding request. */
static void on_answer(run_t *r, uint8_t status, const uint8_t *body, size_t n)
{
    job_t j = r->cur;
    r->busy = RQ_NONE;
    r->res->answers++;
    if (status != FRAME_CMD_ANS) {
        if (j.check != NULL) {
            j.check->due_ms = r->now + 20u; /* retry */
        }
        return;
    }
    switch (j.kind) {
    case RQ_SETV: {
        msg_dr_ans_t dr;
        bool legacy = false;
        if (msg_dr_ans_decode(body, n, &dr, &legacy)) {
            double dx = (double)dr.dx_mm_q16 / 65536.0;
            double dy = (double)dr.dy_mm_q16 / 65536.0;
            double dth = (double)dr.dtheta_deg_q16 / 65536.0 * DEG;
            double c = cos(r->oth);
            double s = sin(r->oth);
            r->ox += dx * c - dy * s;
            r->oy += dx * s + dy * c;
            r->oth = remainder(r->oth + dth, 2.0 * M_PI);
            r->have_odom = true;
            r->odom_base_ms = dr.timestamp_ms;
            if (r->opt->odom != NULL) {
                fprintf(r->opt->odom, "%.3f,%u,%.3f,%.3f,%.4f\n", (double)r->now / 1000.0,
                        (unsigned)dr.timestamp_ms, r->ox, r->oy, r->oth / DEG);
            }
        }
        break;
    }
    case RQ_STATUS:
        (void)msg_status_ans_decode(body, n, &r->status);
        break;
    case RQ_SENSORS:
        (void)msg_sensor_data_ans_decode(body, n, &r->sensors);
        break;
    case RQ_BUMPERS:
        (void)msg_bumper_ans_decode(body, n, &r->bumpers);
        break;
    case RQ_MOTOR:
        (void)msg_motor_data_ans_decode(body, n, &r->motor);
        break;
    case RQ_HEALTH: {
        msg_health_ans_t h;
        if (!msg_health_ans_decode(body, n, &h)) {
            break;
        }
        r->h_count = h.error_count > 32u ? 32u : h.error_count;
        r->h_next = 0;
        memset(r->h_codes, 0, sizeof(r->h_codes));
        if (r->h_count == 0u) {
            health_done(r);
            if (j.check != NULL) {
                eval_check(r, j.check, true);
            }
        } else {
            job_t e = {RQ_ERROR, 0u, 0u, j.check};
            push_job(r, e, true);
        }
        return;
    }
    case RQ_ERROR: {
        msg_error_ans_t e;
        if (msg_error_ans_decode(body, n, &e) && j.arg8 < 32u) {
            r->h_codes[j.arg8] = e.error_code;
        }
        if ((unsigned)j.arg8 + 1u < r->h_count) {
            job_t nx = {RQ_ERROR, (uint8_t)(j.arg8 + 1u), 0u, j.check};
            push_job(r, nx, true);
            return;
        }
        health_done(r);
        break;
    }
    case RQ_BASECMD: {
        msg_poll_ans_t m;
        if (!msg_poll_ans_decode(body, n, &m) || j.check == NULL) {
            break;
        }
        pcheck_t *c = j.check;
        const char *want = c->ln->argv[c->ln->argc - 1];
        bool none = strcmp(want, "none") == 0;
        if (!m.present) {
            report(r, c->ln, none, "queue empty");
            c->done = true;
            return;
        }
        const char *name = msg_basecmd_name(m.code);
        job_t ack = {RQ_BASEACK, 0u, 0u, NULL};
        push_job(r, ack, true);
        if (!none && name != NULL && strcmp(name, want) == 0) {
            report(r, c->ln, true, "polled %s", name);
            c->done = true;
        } else if (++c->basecmd_polls >= 8 || none) {
            report(r, c->ln, false, "polled %s", name != NULL ? name : "unknown");
            c->done = true;
        } else {
            job_t again = {RQ_BASECMD, 0u, 0u, c};
            push_job(r, again, false);
        }
        return;
    }
    default:
        break;
    }
    if (j.check != NULL) {
        eval_check(r, j.check, true);
    }
}

static void client_rx(run_t *r)
{
    pipe_frame_t f;
    while (pipe_take_frame(&r->wire, &f)) {
        if (r->busy != RQ_NONE) {
            on_answer(r, f.status, f.body, f.len);
        }
    }
}

static const rq_t k_poll_cycle[] = {RQ_STATUS, RQ_SENSORS, RQ_BUMPERS, RQ_MOTOR};

static void client_step(run_t *r)
{
    client_rx(r);
    if (r->busy != RQ_NONE && (uint32_t)(r->now - r->sent_ms) >= 150u) {
        r->res->timeouts++;
        if (r->cur.check != NULL) {
            r->cur.check->due_ms = r->now; /* retry at once */
        }
        r->busy = RQ_NONE;
        pipe_client_flush(&r->wire);
    }
    if (r->wander && (int32_t)(r->now - r->next_wander) >= 0) {
        r->next_wander = r->now + r->wander_period;
        r->v = r->wander_v * (0.2 + 0.8 * plant_rand(&r->p->rng));
        r->w = r->wander_w * (2.0 * plant_rand(&r->p->rng) - 1.0);
    }
    if (r->unplugged || r->busy != RQ_NONE || pipe_client_queued(&r->wire) > 0u) {
        return;
    }
    if (r->motion_on && (int32_t)(r->now - r->next_motion) >= 0) {
        r->next_motion += r->motion_period;
        if ((int32_t)(r->now - r->next_motion) > 0) {
            r->next_motion = r->now + r->motion_period;
        }
        job_t j = {RQ_SETV, 0u, 0u, NULL};
        send_job(r, &j);
        return;
    }
    if (r->njobs > 0) {
        job_t j = r->jobs[0];
        memmove(&r->jobs[0], &r->jobs[1], (size_t)(r->njobs - 1) * sizeof(job_t));
        r->njobs--;
        send_job(r, &j);
        return;
    }
    if (r->poll_on && (int32_t)(r->now - r->next_poll) >= 0) {
        r->next_poll = r->now + r->poll_period;
        job_t j = {k_poll_cycle[r->poll_idx++ % 4u], 0u, 0u, NULL};
        send_job(r, &j);
        return;
    }
    if (r->ntrack > 0 && (int32_t)(r->now - r->next_health) >= 0) {
        r->next_health = r->now + r->h_period;
        job_t j = {RQ_HEALTH, 0u, 0u, NULL};
        send_job(r, &j);
    }
}

/* ======================================================================
 * Checks
 * ====================================================================== */

static rq_t check_kind(const scn_line_t *ln)
{
    const char *what = ln->argc > 1 ? ln->argv[1] : "";
    if (strcmp(what, "health") == 0) {
        return ln->argc > 3 && strcmp(ln->argv[3], "changes") == 0 ? RQ_NONE : RQ_HEALTH;
    }
    if (strcmp(what, "battery") == 0 || strcmp(what, "power") == 0) {
        return RQ_STATUS;
    }
    if (strcmp(what, "bumpers") == 0) {
        return RQ_BUMPERS;
    }
    if (strcmp(what, "range") == 0) {
        return RQ_SENSORS;
    }
    if (strcmp(what, "motor") == 0) {
        return RQ_MOTOR;
    }
    if (strcmp(what, "basecmd") == 0) {
        return RQ_BASECMD;
    }
    return RQ_NONE;
}

static double wheel_val(const double v[2], const char *which, bool *ok)
{
    *ok = true;
    if (strcmp(which, "left") == 0) {
        return v[0];
    }
    if (strcmp(which, "right") == 0) {
        return v[1];
    }
    if (strcmp(which, "forward") == 0) {
        return v[0] > v[1] ? v[0] : v[1];
    }
    if (strcmp(which, "reverse") == 0) {
        return v[0] < v[1] ? v[0] : v[1];
    }
    if (strcmp(which, "abs") == 0) {
        return fabs(v[0]) > fabs(v[1]) ? fabs(v[0]) : fabs(v[1]);
    }
    *ok = false;
    return 0.0;
}

static const struct {
    const char *name;
    uint8_t bit;
} k_power_bits[] = {
    {"CHARGING", MSG_POWER_CHARGING},           {"DC_CONNECTED", MSG_POWER_DC_CONNECTED},
    {"ON_DOCK", MSG_POWER_ON_DOCK},             {"DOCK_DETECTED", MSG_POWER_DOCK_DETECTED},
    {"DOCK_CONTACTED", MSG_POWER_DOCK_CONTACTED}, {"DOCK_NEGOTIATING", MSG_POWER_DOCK_NEGOTIATING},
};

/* Evaluates a check that reads only local state (plant, client counters).
 * Returns true when it holds; detail gets the observed values. */
static bool local_check(run_t *r, const scn_line_t *ln, char *detail, size_t cap, bool *valid)
{
    *valid = true;
    int argc = ln->argc;
    char *const *a = ln->argv;
    const char *what = argc > 1 ? a[1] : "";
    const plant_t *p = r->p;
    op_t op = OP_EQ;
    double v = 0.0;
    if (strcmp(what, "pose") == 0 && argc == 5) {
        double x = 0.0;
        double y = 0.0;
        double tol = 0.0;
        *valid = num(a[2], &x) && num(a[3], &y) && num(a[4], &tol);
        double e = hypot(p->x_m - x, p->y_m - y) * 1000.0;
        snprintf(detail, cap, "true pose %.4f %.4f m, off by %.1f mm", p->x_m, p->y_m, e);
        return e <= tol;
    }
    if (strcmp(what, "heading") == 0 && argc == 4) {
        double d = 0.0;
        double tol = 0.0;
        *valid = num(a[2], &d) && num(a[3], &tol);
        double e = fabs(remainder(p->th_rad - d * DEG, 2.0 * M_PI)) / DEG;
        snprintf(detail, cap, "true heading %.2f deg", p->th_rad / DEG);
        return e <= tol;
    }
    if (strcmp(what, "odom") == 0 && argc == 5) {
        double x = 0.0;
        double y = 0.0;
        double tol = 0.0;
        *valid = num(a[2], &x) && num(a[3], &y) && num(a[4], &tol);
        double e = hypot(r->ox / 1000.0 - x, r->oy / 1000.0 - y) * 1000.0;
        snprintf(detail, cap, "odometry %.4f %.4f m", r->ox / 1000.0, r->oy / 1000.0);
        return r->have_odom && e <= tol;
    }
    if (strcmp(what, "odom_error") == 0 && argc == 4) {
        *valid = parse_op(a[2], &op) && num(a[3], &v);
        double e = hypot(r->ox / 1000.0 - p->x_m, r->oy / 1000.0 - p->y_m) * 1000.0;
        snprintf(detail, cap, "odometry vs truth %.2f mm", e);
        return cmp(e, op, v, 1e-9);
    }
    if ((strcmp(what, "wheels") == 0 || strcmp(what, "setpoint") == 0) && argc == 5) {
        const double *w = strcmp(what, "wheels") == 0 ? p->speed_m_s : p->set_m_s;
        *valid = parse_op(a[3], &op) && num(a[4], &v);
        bool ok = true;
        if (strcmp(a[2], "both") == 0) {
            snprintf(detail, cap, "left %.4f right %.4f m/s", w[0], w[1]);
            return cmp(w[0], op, v, EPS_SPEED) && cmp(w[1], op, v, EPS_SPEED);
        }
        double x = wheel_val(w, a[2], &ok);
        *valid = *valid && ok;
        snprintf(detail, cap, "left %.4f right %.4f m/s", w[0], w[1]);
        return cmp(x, op, v, EPS_SPEED);
    }
    if ((strcmp(what, "speed") == 0 || strcmp(what, "omega") == 0) && argc == 4) {
        *valid = parse_op(a[2], &op) && num(a[3], &v);
        double x = strcmp(what, "speed") == 0 ? p->v_m_s : p->w_rad_s;
        snprintf(detail, cap, "%s %.4f", what, x);
        return cmp(x, op, v, EPS_SPEED);
    }
    if (strcmp(what, "enabled") == 0 && argc == 3) {
        int want = onoff(a[2]);
        *valid = want == 0 || want == 1;
        snprintf(detail, cap, "drives %s", p->enabled ? "enabled" : "disabled");
        return p->enabled == (want == 1);
    }
    if (strcmp(what, "input") == 0 && argc == 4) {
        *valid = num(a[2], &v) && v >= 0.0 && v < 32.0 && onoff(a[3]) >= 0 && onoff(a[3]) < 2;
        bool on = (p->inputs >> (unsigned)v & 1u) != 0u;
        snprintf(detail, cap, "lines 0x%08X", (unsigned)p->inputs);
        return on == (onoff(a[3]) == 1);
    }
    if (strcmp(what, "health") == 0 && argc == 6 && strcmp(a[3], "changes") == 0) {
        uint32_t code = 0;
        *valid = code32(a[2], &code) && parse_op(a[4], &op) && num(a[5], &v);
        for (int i = 0; i < r->ntrack; i++) {
            if (r->track[i].code == (code & 0xFFFFFFu)) {
                snprintf(detail, cap, "%d changes, now %s", r->track[i].changes,
                         level_name(r->track[i].level));
                return cmp((double)r->track[i].changes, op, v, 0.0);
            }
        }
        snprintf(detail, cap, "code not tracked (add 'track health CODE')");
        return false;
    }
    if (strcmp(what, "replies") == 0 && argc == 4) {
        *valid = parse_op(a[2], &op) && num(a[3], &v);
        double pct = r->res->requests > 0u
                         ? 100.0 * (double)r->res->answers / (double)r->res->requests
                         : 0.0;
        snprintf(detail, cap, "%lu of %lu answered (%.1f %%), %lu timeouts", r->res->answers,
                 r->res->requests, pct, r->res->timeouts);
        return cmp(pct, op, v, 1e-9);
    }
    if (strcmp(what, "docked") == 0 && argc == 3) {
        int want = onoff(a[2]);
        *valid = want == 0 || want == 1;
        bool dk = p->dock_present && hypot(p->x_m - p->dock_x, p->y_m - p->dock_y) <= p->dock_tol_m;
        snprintf(detail, cap, "pose %.3f %.3f", p->x_m, p->y_m);
        return dk == (want == 1);
    }
    *valid = false;
    snprintf(detail, cap, "unknown check");
    return false;
}

/* Evaluates a check that needed an answer (the answer is in r). */
static bool remote_check(run_t *r, const scn_line_t *ln, char *detail, size_t cap, bool *valid)
{
    *valid = true;
    int argc = ln->argc;
    char *const *a = ln->argv;
    const char *what = a[1];
    op_t op = OP_EQ;
    double v = 0.0;
    if (strcmp(what, "health") == 0 && argc >= 4) {
        uint32_t code = 0;
        *valid = code32(a[2], &code);
        bool want_present = strcmp(a[3], "present") == 0;
        *valid = *valid && (want_present || strcmp(a[3], "absent") == 0);
        int want_level = 0;
        if (argc == 6 && strcmp(a[4], "level") == 0) {
            want_level = strcmp(a[5], "warn") == 0 ? 1 : strcmp(a[5], "error") == 0 ? 2 : 4;
        } else if ((code >> 24) != 0u) {
            want_level = (int)(code >> 24);
        }
        int found = 0;
        char list[160] = "";
        size_t off = 0;
        for (unsigned k = 0; k < r->h_count; k++) {
            off += (size_t)snprintf(&list[off], off < sizeof(list) ? sizeof(list) - off : 0u,
                                    "%s0x%08X", k > 0u ? " " : "", (unsigned)r->h_codes[k]);
            if (off >= sizeof(list)) {
                off = sizeof(list) - 1u;
            }
            if ((r->h_codes[k] & 0xFFFFFFu) == (code & 0xFFFFFFu)) {
                found = level_of(r->h_codes[k]);
            }
        }
        snprintf(detail, cap, "health list [%s]", list);
        bool present = found != 0 && (want_level == 0 || found == want_level ||
                                      (want_level == 4 && found == 3));
        return want_present ? present : found == 0;
    }
    if (strcmp(what, "battery") == 0 && argc == 4) {
        *valid = parse_op(a[2], &op) && num(a[3], &v);
        snprintf(detail, cap, "battery %u %%, power 0x%02X (true soc %.1f %%)",
                 (unsigned)r->status.battery_pct, (unsigned)r->status.power_status,
                 r->p->soc * 100.0);
        return cmp((double)r->status.battery_pct, op, v, 0.0);
    }
    if (strcmp(what, "power") == 0 && argc == 4) {
        uint8_t bit = 0;
        for (size_t i = 0; i < sizeof(k_power_bits) / sizeof(k_power_bits[0]); i++) {
            if (strcmp(k_power_bits[i].name, a[3]) == 0) {
                bit = k_power_bits[i].bit;
            }
        }
        *valid = bit != 0u && (strcmp(a[2], "has") == 0 || strcmp(a[2], "lacks") == 0);
        bool has = (r->status.power_status & bit) != 0u;
        snprintf(detail, cap, "power 0x%02X", (unsigned)r->status.power_status);
        return strcmp(a[2], "has") == 0 ? has : !has;
    }
    if (strcmp(what, "bumpers") == 0 && argc >= 3) {
        uint32_t trig = ~r->bumpers.bitmap_active_low;
        snprintf(detail, cap, "bitmap 0x%08X", (unsigned)r->bumpers.bitmap_active_low);
        if (strcmp(a[2], "none") == 0) {
            return trig == 0u;
        }
        *valid = argc == 4 && num(a[3], &v) && v >= 0.0 && v < 32.0 &&
                 (strcmp(a[2], "has") == 0 || strcmp(a[2], "lacks") == 0);
        bool has = (trig >> (unsigned)v & 1u) != 0u;
        return strcmp(a[2], "has") == 0 ? has : !has;
    }
    if (strcmp(what, "range") == 0 && argc == 5) {
        double k = 0.0;
        *valid = num(a[2], &k) && k >= 0.0 && k < 16.0 && parse_op(a[3], &op) && num(a[4], &v);
        double mm = (double)r->sensors.range_mm_q16[(unsigned)k] / 65536.0;
        snprintf(detail, cap, "range %u = %.1f mm", (unsigned)k, mm);
        return cmp(mm, op, v, 1e-6);
    }
    if (strcmp(what, "motor") == 0 && argc == 4) {
        uint8_t bit = strcmp(a[3], "STALL") == 0           ? MSG_MOTOR_STALL
                      : strcmp(a[3], "TRACTION_LOST") == 0 ? MSG_MOTOR_TRACTION_LOST
                                                           : 0u;
        *valid = bit != 0u && (strcmp(a[2], "has") == 0 || strcmp(a[2], "lacks") == 0);
        bool has = (r->motor.motor_status & bit) != 0u;
        snprintf(detail, cap, "motor status 0x%02X", (unsigned)r->motor.motor_status);
        return strcmp(a[2], "has") == 0 ? has : !has;
    }
    *valid = false;
    snprintf(detail, cap, "unknown check");
    return false;
}

static void eval_check(run_t *r, pcheck_t *c, bool answered)
{
    if (c->done) {
        return;
    }
    if (!answered) {
        report(r, c->ln, false, "no answer from the base after %d tries", c->tries);
        c->done = true;
        return;
    }
    char detail[256];
    bool valid = true;
    bool ok = remote_check(r, c->ln, detail, sizeof(detail), &valid);
    report(r, c->ln, ok && valid, "%s", detail);
    c->done = true;
}

/* ======================================================================
 * Actions
 * ====================================================================== */

static bool line_for(const char *s, uint32_t *mask)
{
    if (strcmp(s, "left") == 0) {
        *mask = 1u << PLANT_LINE_BUMPER_L;
    } else if (strcmp(s, "right") == 0) {
        *mask = 1u << PLANT_LINE_BUMPER_R;
    } else if (strcmp(s, "both") == 0) {
        *mask = (1u << PLANT_LINE_BUMPER_L) | (1u << PLANT_LINE_BUMPER_R);
    } else {
        return false;
    }
    return true;
}

static void force(plant_t *p, uint32_t mask, int mode)
{
    if (mode == 1) {
        p->force_on |= mask;
        p->force_off &= ~mask;
    } else if (mode == 0) {
        p->force_on &= ~mask;
        p->force_off |= mask;
    } else {
        p->force_on &= ~mask;
        p->force_off &= ~mask;
    }
}

/* Executes (or with r == NULL only validates against p) one command.
 * Returns NULL on success or an error text. */
static const char *exec_line(run_t *r, plant_t *p, const scn_line_t *ln)
{
    int argc = ln->argc;
    char *const *a = ln->argv;
    const char *c = a[0];
    double v[8] = {0};
    bool dry = r == NULL;
#define NUMS(first, n)                                   \
    do {                                                 \
        if (argc != (first) + (n)) {                     \
            return "wrong number of arguments";          \
        }                                                \
        for (int k_ = 0; k_ < (n); k_++) {               \
            if (!num(a[(first) + k_], &v[k_])) {         \
                return "bad number";                     \
            }                                            \
        }                                                \
    } while (0)

    if (strcmp(c, "end") == 0) {
        return NULL;
    }
    if (strcmp(c, "pose") == 0) {
        if (argc == 3) {
            NUMS(1, 2);
        } else {
            NUMS(1, 3);
        }
        if (!dry || p != NULL) {
            p->x_m = v[0];
            p->y_m = v[1];
            p->th_rad = v[2] * DEG;
        }
        return NULL;
    }
    if (strcmp(c, "wall") == 0 || strcmp(c, "box") == 0) {
        NUMS(1, 4);
        if (p != NULL) {
            if (c[0] == 'w') {
                plant_add_wall(p, v[0], v[1], v[2], v[3]);
            } else {
                plant_add_box(p, v[0], v[1], v[2], v[3]);
            }
        }
        return NULL;
    }
    if (strcmp(c, "cliff") == 0) {
        if (argc >= 2 && strcmp(a[1], "clear") == 0) {
            if (p != NULL) {
                p->cliff_n = 0;
            }
            return NULL;
        }
        if (argc == 6 && strcmp(a[1], "add") == 0) {
            NUMS(2, 4);
            if (p != NULL) {
                plant_add_cliff_rect(p, v[0], v[1], v[2], v[3]);
            }
            return NULL;
        }
        if (argc >= 8 && strcmp(a[1], "poly") == 0 && (argc - 2) % 2 == 0 &&
            argc - 2 <= 2 * PLANT_POLY_MAX) {
            double xy[2 * PLANT_POLY_MAX];
            for (int k = 2; k < argc; k++) {
                if (!num(a[k], &xy[k - 2])) {
                    return "bad number";
                }
            }
            if (p != NULL) {
                (void)plant_add_cliff_poly(p, xy, (argc - 2) / 2);
            }
            return NULL;
        }
        return "cliff add X0 Y0 X1 Y1 | cliff poly X Y X Y X Y ... | cliff clear";
    }
    if (strcmp(c, "cliffsensor") == 0) {
        if (argc != 3 || !num(a[1], &v[0]) || v[0] < 0.0 || v[0] > 3.0) {
            return "cliffsensor 0..3 on|off|auto|invalid|valid";
        }
        uint32_t m = 1u << (PLANT_LINE_CLIFF0 + (unsigned)v[0]);
        if (strcmp(a[2], "invalid") == 0 || strcmp(a[2], "valid") == 0) {
            if (p != NULL) {
                p->invalid = a[2][0] == 'i' ? (p->invalid | m) : (p->invalid & ~m);
            }
            return NULL;
        }
        if (onoff(a[2]) < 0) {
            return "cliffsensor 0..3 on|off|auto|invalid|valid";
        }
        if (p != NULL) {
            force(p, m, onoff(a[2]));
        }
        return NULL;
    }
    if (strcmp(c, "dock") == 0) {
        if (argc == 2 && strcmp(a[1], "off") == 0) {
            if (p != NULL) {
                p->dock_present = false;
            }
            return NULL;
        }
        if (argc < 4 || argc > 5 ||
            (argc == 5 && strcmp(a[4], "powered") != 0 && strcmp(a[4], "unpowered") != 0)) {
            return "dock X Y THETA_DEG [powered|unpowered] | dock off";
        }
        for (int k = 0; k < 3; k++) {
            if (!num(a[1 + k], &v[k])) {
                return "bad number";
            }
        }
        if (p != NULL) {
            p->dock_present = true;
            p->dock_x = v[0];
            p->dock_y = v[1];
            p->dock_th = v[2] * DEG;
            p->dock_powered = !(argc == 5 && strcmp(a[4], "unpowered") == 0);
        }
        return NULL;
    }
    if (strcmp(c, "dc") == 0) {
        int m = argc == 2 ? onoff(a[1]) : -1;
        if (m < 0 || m > 1) {
            return "dc on|off";
        }
        if (p != NULL) {
            p->dc_jack = m == 1;
        }
        return NULL;
    }
    if (strcmp(c, "battery") == 0) {
        if (argc == 2) {
            NUMS(1, 1);
            if (p != NULL) {
                plant_set_battery_v(p, v[0]);
            }
            return NULL;
        }
        if (argc != 3 || !num(a[2], &v[0])) {
            return "battery V | battery soc|capacity|load|motion|charge|noise|force VALUE";
        }
        if (p == NULL) {
            return NULL;
        }
        if (strcmp(a[1], "soc") == 0) {
            p->soc = v[0] / 100.0;
        } else if (strcmp(a[1], "capacity") == 0) {
            p->capacity_as = v[0] * 3600.0;
        } else if (strcmp(a[1], "load") == 0) {
            p->base_load_a = v[0];
        } else if (strcmp(a[1], "motion") == 0) {
            p->motion_a_per_m_s = v[0];
        } else if (strcmp(a[1], "charge") == 0) {
            p->charge_a = v[0];
        } else if (strcmp(a[1], "noise") == 0) {
            p->v_noise = v[0];
        } else if (strcmp(a[1], "force") == 0) {
            p->v_override = v[0];
        } else {
            return "battery soc|capacity|load|motion|charge|noise|force VALUE";
        }
        return NULL;
    }
    if (strcmp(c, "temp") == 0) {
        if (argc == 2 && strcmp(a[1], "none") == 0) {
            if (p != NULL) {
                p->temp_c = (double)NAN;
            }
            return NULL;
        }
        NUMS(1, 1);
        if (p != NULL) {
            p->temp_c = v[0];
        }
        return NULL;
    }
    if (strcmp(c, "bumper") == 0) {
        uint32_t m = 0;
        if (argc != 3 || !line_for(a[1], &m) || onoff(a[2]) < 0) {
            return "bumper left|right|both on|off|auto";
        }
        if (p != NULL) {
            force(p, m, onoff(a[2]));
        }
        return NULL;
    }
    if (strcmp(c, "input") == 0) {
        if (argc != 3 || !num(a[1], &v[0]) || v[0] < 0.0 || v[0] > 31.0 || onoff(a[2]) < 0) {
            return "input LINE on|off|auto";
        }
        if (p != NULL) {
            force(p, 1u << (unsigned)v[0], onoff(a[2]));
        }
        return NULL;
    }
    if (strcmp(c, "estop") == 0 || strcmp(c, "brake") == 0) {
        int m = argc == 2 ? onoff(a[1]) : -1;
        if (m < 0 || m > 1) {
            return "estop|brake on|off";
        }
        if (p != NULL) {
            force(p, 1u << (c[0] == 'e' ? PLANT_LINE_ESTOP : PLANT_LINE_BRAKE), m == 1 ? 1 : 2);
        }
        return NULL;
    }
    if (strcmp(c, "lift") == 0) {
        int w = argc == 3 ? wheel_sel(a[1]) : -1;
        int m = argc == 3 ? onoff(a[2]) : -1;
        if (w < 0 || m < 0 || m > 1) {
            return "lift left|right|both on|off";
        }
        if (p != NULL) {
            if (w & 1) {
                p->lifted[0] = m == 1;
            }
            if (w & 2) {
                p->lifted[1] = m == 1;
            }
        }
        return NULL;
    }
    if (strcmp(c, "button") == 0) {
        if (argc < 2 || argc > 3) {
            return "button home|info|LINE [HOLD]";
        }
        unsigned line;
        if (strcmp(a[1], "home") == 0) {
            line = PLANT_LINE_BTN_HOME;
        } else if (strcmp(a[1], "info") == 0) {
            line = PLANT_LINE_BTN_INFO;
        } else if (num(a[1], &v[0]) && v[0] >= 0.0 && v[0] < 32.0) {
            line = (unsigned)v[0];
        } else {
            return "button home|info|LINE [HOLD]";
        }
        uint32_t hold = 200u;
        if (argc == 3 && !dur_ms(a[2], &hold)) {
            return "bad hold time";
        }
        if (r != NULL) {
            force(p, 1u << line, 1);
            r->release_at[line] = r->now + (hold == 0u ? 1u : hold);
        }
        return NULL;
    }
    if (strcmp(c, "slip") == 0 || strcmp(c, "wheelscale") == 0) {
        int w = argc == 3 ? wheel_sel(a[1]) : -1;
        if (w < 0 || !num(a[2], &v[0])) {
            return "slip|wheelscale left|right|both VALUE";
        }
        if (p != NULL) {
            double *t = c[0] == 's' ? p->slip : p->wheel_scale;
            if (w & 1) {
                t[0] = v[0];
            }
            if (w & 2) {
                t[1] = v[0];
            }
        }
        return NULL;
    }
    if (strcmp(c, "track") == 0 && argc == 3 && strcmp(a[1], "health") == 0) {
        uint32_t code = 0;
        if (!code32(a[2], &code)) {
            return "track health CODE";
        }
        if (r != NULL && r->ntrack < TRACK_MAX) {
            r->track[r->ntrack++] = (track_t){code & 0xFFFFFFu, 0, 0};
        }
        return NULL;
    }
    if (strcmp(c, "track") == 0 || strcmp(c, "cpm") == 0) {
        NUMS(1, 1);
        if (p != NULL) {
            if (c[0] == 't') {
                p->track_m = v[0];
            } else {
                p->counts_per_m = v[0];
            }
        }
        return NULL;
    }
    if (strcmp(c, "motor") == 0) {
        if (argc == 2 && strcmp(a[1], "ok") == 0) {
            if (p != NULL) {
                p->fault[0] = p->fault[1] = false;
                p->offline[0] = p->offline[1] = false;
            }
            return NULL;
        }
        int w = argc == 3 ? wheel_sel(a[2]) : -1;
        if (w < 0 || (strcmp(a[1], "fault") != 0 && strcmp(a[1], "offline") != 0)) {
            return "motor fault|offline left|right|both | motor ok";
        }
        if (p != NULL) {
            bool *t = a[1][0] == 'f' ? p->fault : p->offline;
            if (w & 1) {
                t[0] = true;
            }
            if (w & 2) {
                t[1] = true;
            }
        }
        return NULL;
    }
    if (strcmp(c, "board") == 0) {
        if (argc != 3 || !num(a[1], &v[0]) || v[0] < 0.0 || v[0] > 3.0 ||
            (strcmp(a[2], "ok") != 0 && strcmp(a[2], "down") != 0)) {
            return "board 0..3 ok|down";
        }
        if (p != NULL) {
            p->board_ok[(unsigned)v[0]] = a[2][0] == 'o';
        }
        return NULL;
    }
    /* ---- client ---- */
    if (strcmp(c, "drive") == 0 || strcmp(c, "stop") == 0) {
        if (strcmp(c, "drive") == 0 && argc == 2 && strcmp(a[1], "off") == 0) {
            if (r != NULL) {
                r->motion_on = false;
                r->wander = false;
            }
            return NULL;
        }
        if (strcmp(c, "drive") == 0 && argc == 5 && strcmp(a[1], "random") == 0) {
            uint32_t per = 0;
            if (!num(a[2], &v[0]) || !num(a[3], &v[1]) || !dur_ms(a[4], &per) || per == 0u) {
                return "drive random VMAX WMAX PERIOD";
            }
            if (r != NULL) {
                r->wander = true;
                r->wander_v = v[0];
                r->wander_w = v[1];
                r->wander_period = per;
                r->next_wander = r->now;
                if (!r->motion_on) {
                    r->next_motion = r->now;
                }
                r->motion_on = true;
                r->motion_period = 50u;
            }
            return NULL;
        }
        double hz = 20.0;
        if (strcmp(c, "stop") == 0) {
            if (argc != 1) {
                return "stop takes no arguments";
            }
        } else if (argc == 4) {
            NUMS(1, 3);
            hz = v[2];
        } else {
            NUMS(1, 2);
        }
        if (hz < 1.0 || hz > 200.0) {
            return "rate must be 1..200 Hz";
        }
        if (r != NULL) {
            bool was = r->motion_on;
            r->wander = false;
            r->motion_on = true;
            r->v = v[0];
            r->w = v[1];
            r->motion_period = (uint32_t)lround(1000.0 / hz);
            if (!was) {
                r->next_motion = r->now;
            }
        }
        return NULL;
    }
    if (strcmp(c, "poll") == 0) {
        if (argc == 2 && strcmp(a[1], "off") == 0) {
            if (r != NULL) {
                r->poll_on = false;
            }
            return NULL;
        }
        double hz = 10.0;
        if (argc < 2 || strcmp(a[1], "sensors") != 0 || argc > 3 ||
            (argc == 3 && !num(a[2], &hz)) || hz < 0.5 || hz > 200.0) {
            return "poll sensors [HZ] | poll off";
        }
        if (r != NULL) {
            r->poll_on = true;
            r->poll_period = (uint32_t)lround(1000.0 / hz);
            r->next_poll = r->now;
        }
        return NULL;
    }
    if (strcmp(c, "event") == 0) {
        uint8_t code = 0;
        if (argc != 2) {
            return "event NAME|CODE";
        }
        if (!msg_event_from_name(a[1], &code)) {
            if (!num(a[1], &v[0]) || v[0] < 0.0 || v[0] > 255.0) {
                return "unknown event";
            }
            code = (uint8_t)v[0];
        }
        if (r != NULL) {
            push_job(r, (job_t){RQ_EVENT, code, 0u, NULL}, true);
        }
        return NULL;
    }
    if (strcmp(c, "clear") == 0) {
        uint32_t code = 0;
        if (argc != 2 || !code32(a[1], &code)) {
            return "clear CODE";
        }
        if (r != NULL) {
            push_job(r, (job_t){RQ_CLEAR, 0u, code, NULL}, false);
        }
        return NULL;
    }
    if (strcmp(c, "connect") == 0) {
        if (r != NULL) {
            push_job(r, (job_t){RQ_CONNECT, 0u, 0u, NULL}, false);
        }
        return NULL;
    }
    if (strcmp(c, "core") == 0) {
        if (argc != 2 || (strcmp(a[1], "unplug") != 0 && strcmp(a[1], "plug") != 0)) {
            return "core unplug|plug";
        }
        if (r != NULL) {
            r->unplugged = strcmp(a[1], "unplug") == 0;
            if (!r->unplugged) {
                r->next_motion = r->now;
            }
        }
        return NULL;
    }
    if (strcmp(c, "uart") == 0) {
        uint32_t d = 0;
        if (argc != 3 || !dur_ms(a[2], &d) ||
            (strcmp(a[1], "noise") != 0 && strcmp(a[1], "drop") != 0)) {
            return "uart noise|drop DURATION";
        }
        if (r != NULL) {
            if (a[1][0] == 'n') {
                pipe_noise(&r->wire, r->now, d);
            } else {
                pipe_drop(&r->wire, r->now, d);
            }
        }
        return NULL;
    }
    if (strcmp(c, "expect") == 0) {
        if (argc < 2) {
            return "expect WHAT ...";
        }
        if (dry) {
            return NULL; /* validated in scn_load by a local evaluation */
        }
        rq_t k = check_kind(ln);
        if (k != RQ_NONE) {
            if (r->nchecks < CHECKS_MAX) {
                pcheck_t *pc = &r->checks[r->nchecks++];
                *pc = (pcheck_t){ln, k, r->now, 0, false, 0};
            }
            return NULL;
        }
        char detail[256];
        bool valid = true;
        bool ok = local_check(r, ln, detail, sizeof(detail), &valid);
        if (ln->ranged) {
            if (!ok && !r->range_failed[ln - r->s->lines]) {
                r->range_failed[ln - r->s->lines] = true;
                report(r, ln, false, "at %.3f s: %s", (double)r->now / 1000.0, detail);
            }
            if (r->now >= ln->t_end_ms && !r->range_failed[ln - r->s->lines] &&
                !r->range_done[ln - r->s->lines]) {
                r->range_done[ln - r->s->lines] = true;
                report(r, ln, true, "held; last: %s", detail);
            }
        } else {
            report(r, ln, ok && valid, "%s", detail);
        }
        return NULL;
    }
    return "unknown command";
#undef NUMS
}

static bool is_world_cmd(const char *c)
{
    static const char *const k[] = {"pose", "wall", "box", "cliff", "dock", "dc", "battery",
                                    "temp", "slip", "wheelscale", "cpm", "board", "track"};
    for (size_t i = 0; i < sizeof(k) / sizeof(k[0]); i++) {
        if (strcmp(c, k[i]) == 0) {
            return true;
        }
    }
    return false;
}

/* ======================================================================
 * Loading
 * ====================================================================== */

static const char *k_known_checks[] = {
    "pose",  "heading", "odom",    "odom_error", "wheels", "setpoint", "speed",   "omega",
    "enabled", "input", "health",  "battery",    "power",  "bumpers",  "range",   "motor",
    "basecmd", "replies", "docked"};

int scn_load(scn_t *s, const char *path, char *err, size_t cap)
{
    memset(s, 0, sizeof(*s));
    s->path = path;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        snprintf(err, cap, "cannot open %s: %s", path, strerror(errno));
        return -1;
    }
    char line[400];
    int no = 0;
    uint32_t last = 0;
    while (fgets(line, sizeof(line), f) != NULL) {
        no++;
        char *hash = strchr(line, '#');
        if (hash != NULL) {
            *hash = '\0';
        }
        size_t L = strlen(line);
        while (L > 0u && isspace((unsigned char)line[L - 1u])) {
            line[--L] = '\0';
        }
        char *st = line;
        while (isspace((unsigned char)*st)) {
            st++;
        }
        if (*st == '\0') {
            continue;
        }
        if (s->n >= SCN_LINES_MAX) {
            snprintf(err, cap, "%s:%d: too many lines", path, no);
            fclose(f);
            return -1;
        }
        scn_line_t *ln = &s->lines[s->n];
        memset(ln, 0, sizeof(*ln));
        ln->line_no = no;
        if (strlen(st) >= sizeof(ln->buf)) {
            snprintf(err, cap, "%s:%d: line too long", path, no);
            fclose(f);
            return -1;
        }
        memcpy(ln->buf, st, strlen(st) + 1u);
        char *tok[SCN_ARGS_MAX + 4] = {NULL};
        int nt = 0;
        char *save = NULL;
        for (char *t = strtok_r(ln->buf, " \t", &save); t != NULL;
             t = strtok_r(NULL, " \t", &save)) {
            if (nt >= SCN_ARGS_MAX + 4) {
                snprintf(err, cap, "%s:%d: too many words", path, no);
                fclose(f);
                return -1;
            }
            tok[nt++] = t;
        }
        if (nt == 0) {
            continue; /* blank after trimming (cannot happen: checked above) */
        }
        int first = 0;
        if (strcmp(tok[0], "at") == 0) {
            if (nt < 3 || !dur_ms(tok[1], &ln->t_ms)) {
                snprintf(err, cap, "%s:%d: 'at TIME COMMAND ...'", path, no);
                fclose(f);
                return -1;
            }
            ln->timed = true;
            first = 2;
        } else if (strcmp(tok[0], "from") == 0) {
            if (nt < 6 || !dur_ms(tok[1], &ln->t_ms) || strcmp(tok[2], "to") != 0 ||
                !dur_ms(tok[3], &ln->t_end_ms) || ln->t_end_ms < ln->t_ms ||
                strcmp(tok[4], "expect") != 0) {
                snprintf(err, cap, "%s:%d: 'from T1 to T2 expect ...'", path, no);
                fclose(f);
                return -1;
            }
            ln->timed = true;
            ln->ranged = true;
            first = 4;
        }
        ln->argc = nt - first;
        for (int i = 0; i < ln->argc; i++) {
            ln->argv[i] = tok[first + i];
        }
        /* the text for reports: the command part */
        size_t off = 0;
        for (int i = 0; i < ln->argc && off < sizeof(ln->text); i++) {
            off += (size_t)snprintf(&ln->text[off], sizeof(ln->text) - off, "%s%s", i ? " " : "",
                                    ln->argv[i]);
        }
        if (strcmp(ln->argv[0], "end") == 0) {
            uint32_t t = ln->t_ms;
            if (!ln->timed && (ln->argc != 2 || !dur_ms(ln->argv[1], &t))) {
                snprintf(err, cap, "%s:%d: 'end TIME' or 'at TIME end'", path, no);
                fclose(f);
                return -1;
            }
            s->end_ms = t;
            s->end_given = true;
            continue;
        }
        if (strcmp(ln->argv[0], "expect") == 0) {
            bool known = false;
            for (size_t i = 0; ln->argc > 1 && i < sizeof(k_known_checks) / sizeof(char *); i++) {
                known = known || strcmp(ln->argv[1], k_known_checks[i]) == 0;
            }
            if (!known) {
                snprintf(err, cap, "%s:%d: unknown check '%s'", path, no,
                         ln->argc > 1 ? ln->argv[1] : "");
                fclose(f);
                return -1;
            }
            if (ln->ranged && check_kind(ln) != RQ_NONE) {
                snprintf(err, cap, "%s:%d: 'from ... to' works with local checks only", path,
                         no);
                fclose(f);
                return -1;
            }
        } else {
            plant_t scratch;
            plant_init(&scratch);
            const char *e = exec_line(NULL, &scratch, ln);
            if (e != NULL) {
                snprintf(err, cap, "%s:%d: %s: %s", path, no, ln->text, e);
                fclose(f);
                return -1;
            }
        }
        uint32_t t_last = ln->ranged ? ln->t_end_ms : ln->t_ms;
        if (t_last > last) {
            last = t_last;
        }
        s->n++;
    }
    fclose(f);
    if (!s->end_given) {
        s->end_ms = last + 500u;
    }
    return 0;
}

void scn_apply_world(const scn_t *s, plant_t *p)
{
    for (int i = 0; i < s->n; i++) {
        const scn_line_t *ln = &s->lines[i];
        if (!ln->timed && is_world_cmd(ln->argv[0])) {
            (void)exec_line(NULL, p, ln);
        }
    }
}

/* ======================================================================
 * Running
 * ====================================================================== */

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void truth_row(FILE *f, uint32_t ms, const plant_t *p)
{
    fprintf(f, "%.3f,%.6f,%.6f,%.6f,%.5f,%.5f,%.6f,%.6f\n", (double)ms / 1000.0, p->x_m, p->y_m,
            p->th_rad, p->speed_m_s[0], p->speed_m_s[1], p->pos_m[0], p->pos_m[1]);
}

int scn_run(const scn_t *s, app_t *app, plant_t *plant, const scn_opts_t *opt, scn_result_t *res)
{
    static run_t run;
    run_t *r = &run;
    memset(r, 0, sizeof(*r));
    memset(res, 0, sizeof(*res));
    r->s = s;
    r->opt = opt;
    r->app = app;
    r->p = plant;
    r->res = res;
    r->h_period = 200u;
    r->motion_period = 50u;
    r->poll_period = 100u;
    memset(&r->bumpers, 0xFF, sizeof(r->bumpers));
    if (opt->seed != 0u) {
        plant->rng = opt->seed;
    }
    pipe_init(&r->wire, 115200.0 / 10.0 / 1000.0, &plant->rng);

    /* setup lines first (untimed), then the firmware starts at t = 0 */
    for (int i = 0; i < s->n; i++) {
        if (!s->lines[i].timed && strcmp(s->lines[i].argv[0], "expect") != 0) {
            (void)exec_line(r, plant, &s->lines[i]);
        }
    }
    pipe_attach(&r->wire);
    hal_linux_time_sim(true, 0u);
    hal_linux_provider_t pr = plant_provider(plant);
    hal_linux_set_provider(&pr);
    app_init(app, NULL, 1000u);
    if (opt->truth != NULL) {
        fprintf(opt->truth, "t_s,x_m,y_m,theta_rad,v_left_m_s,v_right_m_s,pos_left_m,pos_right_m\n");
    }
    if (opt->odom != NULL) {
        fprintf(opt->odom, "t_s,base_ms,x_mm,y_mm,theta_deg\n");
    }
    r->last_x = plant->x_m;
    r->last_y = plant->y_m;
    for (int i = 0; i < s->n; i++) { /* untimed checks run at t = 0 */
        if (!s->lines[i].timed && strcmp(s->lines[i].argv[0], "expect") == 0) {
            (void)exec_line(r, plant, &s->lines[i]);
        }
    }

    double w0 = wall_now();
    int next_line = 0;
    for (uint32_t t = 0; t <= s->end_ms; t++) {
        r->now = t;
        hal_linux_time_sim(true, t);
        if (opt->realtime) {
            double target = w0 + (double)t / 1000.0;
            double wn = wall_now();
            if (target > wn) {
                double d = target - wn;
                struct timespec ts = {(time_t)d, (long)((d - floor(d)) * 1e9)};
                nanosleep(&ts, NULL);
            }
        }
        /* timed lines in file order, each when its time has come */
        for (int i = 0; i < s->n; i++) {
            const scn_line_t *ln = &s->lines[i];
            if (!ln->timed) {
                continue;
            }
            if (ln->ranged) {
                if (t >= ln->t_ms && t <= ln->t_end_ms) {
                    (void)exec_line(r, plant, ln);
                }
            } else if (ln->t_ms == t) {
                (void)exec_line(r, plant, ln);
            }
        }
        (void)next_line;
        for (unsigned b = 0; b < 32u; b++) {
            if (r->release_at[b] != 0u && r->release_at[b] == t) {
                force(plant, 1u << b, 2);
                r->release_at[b] = 0u;
            }
        }
        /* remote checks due: enqueue their request */
        for (int i = 0; i < r->nchecks; i++) {
            pcheck_t *c = &r->checks[i];
            if (c->done || c->due_ms != t) {
                continue;
            }
            if (c->tries >= 6) {
                eval_check(r, c, false);
                continue;
            }
            c->tries++;
            c->due_ms = t + 400u; /* retried if nothing answers */
            bool queued = false;
            for (int k = 0; k < r->njobs; k++) {
                queued = queued || r->jobs[k].check == c;
            }
            if (!queued && !(r->busy != RQ_NONE && r->cur.check == c)) {
                push_job(r, (job_t){c->kind, 0u, 0u, c}, false);
            }
        }
        client_step(r);
        pipe_step(&r->wire, t);
        app_step(app);
        app_step(app);
        plant_step(plant, t);
        res->path_m += hypot(plant->x_m - r->last_x, plant->y_m - r->last_y);
        r->last_x = plant->x_m;
        r->last_y = plant->y_m;
        if (opt->truth != NULL && t % 10u == 0u) {
            truth_row(opt->truth, t, plant);
        }
    }
    for (int i = 0; i < r->nchecks; i++) {
        if (!r->checks[i].done) {
            report(r, r->checks[i].ln, false, "scenario ended before the base answered");
            r->checks[i].done = true;
        }
    }
    pipe_attach(NULL);
    res->sim_ms = s->end_ms;
    res->wall_s = wall_now() - w0;
    res->odom_err_mm = hypot(r->ox / 1000.0 - plant->x_m, r->oy / 1000.0 - plant->y_m) * 1000.0;
    /* encoder quantisation: one count of distance, plus the heading error of
     * two counts over the track acting over the whole path */
    double count_m = 1.0 / plant->counts_per_m;
    res->quant_bound_mm = (count_m + res->path_m * 2.0 * count_m / plant->track_m) * 1000.0;
    printf("%d passed, %d failed\n", res->passed, res->failed);
    fflush(stdout);
    return res->failed == 0 && res->passed > 0 ? 0 : 1;
}
