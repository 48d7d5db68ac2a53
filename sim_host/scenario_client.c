/* SPDX-License-Identifier: MIT */
/* The scenario's scripted Core client: one request outstanding at a time,
 * as with the Core (150 ms timeout), motion commands integrated into
 * odometry, the sensor poll round robin, health collection; and its script
 * commands (docs/simulator.md, "Core client and link"). */
#include "scenario_internal.h"

#include <stdio.h>
#include <string.h>

#include "host_parse.h"
#include "proto/frame.h"

/* ======================================================================
 * Requests and answers
 * ====================================================================== */

static void send_payload(scn_state_t *r, const uint8_t *pl, size_t n)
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

static void send_job(scn_state_t *r, const scn_job_t *j)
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

void scn_client_init(scn_state_t *r)
{
    r->h_period = 200u;
    r->motion_period = 50u;
    r->poll_period = 100u;
    memset(&r->bumpers, 0xFF, sizeof(r->bumpers)); /* none pressed until an answer */
    pipe_init(&r->wire, 115200.0 / 10.0 / 1000.0, &r->p->rng);
}

void scn_client_push(scn_state_t *r, scn_job_t j, bool front)
{
    if (r->njobs >= SCN_JOBS_MAX) {
        return;
    }
    if (front) {
        memmove(&r->jobs[1], &r->jobs[0], (size_t)r->njobs * sizeof(scn_job_t));
        r->jobs[0] = j;
    } else {
        r->jobs[r->njobs] = j;
    }
    r->njobs++;
}

int scn_health_level(uint32_t code)
{
    return (int)(code >> 24);
}

const char *scn_health_level_name(int lb)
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

static void health_done(scn_state_t *r)
{
    for (int i = 0; i < r->ntrack; i++) {
        scn_track_t *t = &r->track[i];
        int lvl = 0;
        for (unsigned k = 0; k < r->h_count && k < 32u; k++) {
            if ((r->h_codes[k] & 0xFFFFFFu) == t->code) {
                lvl = scn_health_level(r->h_codes[k]);
            }
        }
        if (lvl != t->level) {
            t->changes++;
            if (r->opt->verbose) {
                printf("info %8.3f s  health 0x%06X %s -> %s\n", (double)r->now / 1000.0,
                       (unsigned)t->code, scn_health_level_name(t->level), scn_health_level_name(lvl));
            }
            t->level = lvl;
        }
    }
}

/* The answer handlers return true when the request's check (if any) can
 * be evaluated now, false when more requests follow for it. */

static bool on_dead_reckoning(scn_state_t *r, const uint8_t *body, size_t n)
{
    msg_dr_ans_t dr;
    bool legacy = false;
    if (!msg_dr_ans_decode(body, n, &dr, &legacy)) {
        return true;
    }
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
    return true;
}

/* GET_HEALTH: then GET_ERROR for every entry. */
static bool on_health(scn_state_t *r, const scn_job_t *j, const uint8_t *body, size_t n)
{
    msg_health_ans_t h;
    if (!msg_health_ans_decode(body, n, &h)) {
        return true;
    }
    r->h_count = h.error_count > 32u ? 32u : h.error_count;
    r->h_next = 0;
    memset(r->h_codes, 0, sizeof(r->h_codes));
    if (r->h_count == 0u) {
        health_done(r);
        return true;
    }
    scn_client_push(r, (scn_job_t){RQ_ERROR, 0u, 0u, j->check}, true);
    return false;
}

static bool on_error(scn_state_t *r, const scn_job_t *j, const uint8_t *body, size_t n)
{
    msg_error_ans_t e;
    if (msg_error_ans_decode(body, n, &e) && j->arg8 < 32u) {
        r->h_codes[j->arg8] = e.error_code;
    }
    if ((unsigned)j->arg8 + 1u < r->h_count) {
        scn_client_push(r, (scn_job_t){RQ_ERROR, (uint8_t)(j->arg8 + 1u), 0u, j->check}, true);
        return false;
    }
    health_done(r);
    return true;
}

static bool on_base_cmd(scn_state_t *r, const scn_job_t *j, const uint8_t *body, size_t n)
{
    msg_poll_ans_t m;
    if (!msg_poll_ans_decode(body, n, &m) || j->check == NULL) {
        return true;
    }
    scn_checks_base_cmd(r, j->check, &m);
    return false;
}

/* An answer (status, body) to the outstanding request. */
static void on_answer(scn_state_t *r, uint8_t status, const uint8_t *body, size_t n)
{
    scn_job_t j = r->cur;
    r->busy = RQ_NONE;
    r->res->answers++;
    if (status != FRAME_CMD_ANS) {
        if (j.check != NULL) {
            j.check->due_ms = r->now + 20u; /* retry */
        }
        return;
    }
    bool settled = true;
    switch (j.kind) {
    case RQ_SETV:
        settled = on_dead_reckoning(r, body, n);
        break;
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
    case RQ_HEALTH:
        settled = on_health(r, &j, body, n);
        break;
    case RQ_ERROR:
        settled = on_error(r, &j, body, n);
        break;
    case RQ_BASECMD:
        settled = on_base_cmd(r, &j, body, n);
        break;
    default:
        break;
    }
    if (settled && j.check != NULL) {
        scn_checks_answered(r, j.check, true);
    }
}

static void client_rx(scn_state_t *r)
{
    pipe_frame_t f;
    while (pipe_take_frame(&r->wire, &f)) {
        if (r->busy != RQ_NONE) {
            on_answer(r, f.status, f.body, f.len);
        }
    }
}

static const scn_rq_t k_poll_cycle[] = {RQ_STATUS, RQ_SENSORS, RQ_BUMPERS, RQ_MOTOR};

void scn_client_step(scn_state_t *r)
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
        scn_job_t j = {RQ_SETV, 0u, 0u, NULL};
        send_job(r, &j);
        return;
    }
    if (r->njobs > 0) {
        scn_job_t j = r->jobs[0];
        memmove(&r->jobs[0], &r->jobs[1], (size_t)(r->njobs - 1) * sizeof(scn_job_t));
        r->njobs--;
        send_job(r, &j);
        return;
    }
    if (r->poll_on && (int32_t)(r->now - r->next_poll) >= 0) {
        r->next_poll = r->now + r->poll_period;
        scn_job_t j = {k_poll_cycle[r->poll_idx++ % 4u], 0u, 0u, NULL};
        send_job(r, &j);
        return;
    }
    if (r->ntrack > 0 && (int32_t)(r->now - r->next_health) >= 0) {
        r->next_health = r->now + r->h_period;
        scn_job_t j = {RQ_HEALTH, 0u, 0u, NULL};
        send_job(r, &j);
    }
}


/* ======================================================================
 * Commands
 * ====================================================================== */

/* Starts sending SET_V_AND_GET_DEADRECKON every period_ms (at once when
 * the client was not sending motion commands). */
static void motion_on(scn_state_t *r, uint32_t period_ms)
{
    if (!r->motion_on) {
        r->next_motion = r->now;
    }
    r->motion_on = true;
    r->motion_period = period_ms;
}

static const char *drive_random(scn_state_t *r, const scn_line_t *ln)
{
    double vmax = 0.0;
    double wmax = 0.0;
    uint32_t per = 0;
    if (!host_parse_double(ln->argv[2], &vmax) || !host_parse_double(ln->argv[3], &wmax) ||
        !scn_dur_ms(ln->argv[4], &per) || per == 0u) {
        return "drive random VMAX WMAX PERIOD";
    }
    if (r != NULL) {
        r->wander = true;
        r->wander_v = vmax;
        r->wander_w = wmax;
        r->wander_period = per;
        r->next_wander = r->now;
        motion_on(r, 50u);
    }
    return NULL;
}

/* "drive V W [HZ]" and "stop" (V = W = 0 at 20 Hz). */
static const char *drive_at(scn_state_t *r, double v, double w, double hz)
{
    if (hz < 1.0 || hz > 200.0) {
        return "rate must be 1..200 Hz";
    }
    if (r != NULL) {
        r->wander = false;
        r->v = v;
        r->w = w;
        motion_on(r, (uint32_t)lround(1000.0 / hz));
    }
    return NULL;
}

const char *scn_client_drive(scn_state_t *r, plant_t *p, const scn_line_t *ln)
{
    (void)p;
    int argc = ln->argc;
    char *const *a = ln->argv;
    if (argc == 2 && strcmp(a[1], "off") == 0) {
        if (r != NULL) {
            r->motion_on = false;
            r->wander = false;
        }
        return NULL;
    }
    if (argc == 5 && strcmp(a[1], "random") == 0) {
        return drive_random(r, ln);
    }
    if (argc != 3 && argc != 4) {
        return scn_usage(ln);
    }
    double v[3] = {0.0, 0.0, 20.0};
    for (int k = 1; k < argc; k++) {
        if (!host_parse_double(a[k], &v[k - 1])) {
            return "bad number";
        }
    }
    return drive_at(r, v[0], v[1], v[2]);
}

const char *scn_client_stop(scn_state_t *r, plant_t *p, const scn_line_t *ln)
{
    (void)p;
    (void)ln;
    return drive_at(r, 0.0, 0.0, 20.0);
}

const char *scn_client_poll(scn_state_t *r, plant_t *p, const scn_line_t *ln)
{
    (void)p;
    char *const *a = ln->argv;
    if (ln->argc == 2 && strcmp(a[1], "off") == 0) {
        if (r != NULL) {
            r->poll_on = false;
        }
        return NULL;
    }
    double hz = 10.0;
    if (strcmp(a[1], "sensors") != 0 || (ln->argc == 3 && !host_parse_double(a[2], &hz)) ||
        hz < 0.5 || hz > 200.0) {
        return scn_usage(ln);
    }
    if (r != NULL) {
        r->poll_on = true;
        r->poll_period = (uint32_t)lround(1000.0 / hz);
        r->next_poll = r->now;
    }
    return NULL;
}

const char *scn_client_event(scn_state_t *r, plant_t *p, const scn_line_t *ln)
{
    (void)p;
    uint8_t code = 0;
    if (!msg_event_from_name(ln->argv[1], &code)) {
        double v = 0.0;
        if (!host_parse_double(ln->argv[1], &v) || v < 0.0 || v > 255.0) {
            return "unknown event";
        }
        code = (uint8_t)v;
    }
    if (r != NULL) {
        scn_client_push(r, (scn_job_t){RQ_EVENT, code, 0u, NULL}, true);
    }
    return NULL;
}

const char *scn_client_clear(scn_state_t *r, plant_t *p, const scn_line_t *ln)
{
    (void)p;
    uint32_t code = 0;
    if (!host_parse_u32(ln->argv[1], &code)) {
        return scn_usage(ln);
    }
    if (r != NULL) {
        scn_client_push(r, (scn_job_t){RQ_CLEAR, 0u, code, NULL}, false);
    }
    return NULL;
}

const char *scn_client_connect(scn_state_t *r, plant_t *p, const scn_line_t *ln)
{
    (void)p;
    (void)ln;
    if (r != NULL) {
        scn_client_push(r, (scn_job_t){RQ_CONNECT, 0u, 0u, NULL}, false);
    }
    return NULL;
}

const char *scn_client_core(scn_state_t *r, plant_t *p, const scn_line_t *ln)
{
    (void)p;
    const char *what = ln->argv[1];
    if (strcmp(what, "unplug") != 0 && strcmp(what, "plug") != 0) {
        return scn_usage(ln);
    }
    if (r != NULL) {
        r->unplugged = strcmp(what, "unplug") == 0;
        if (!r->unplugged) {
            r->next_motion = r->now;
        }
    }
    return NULL;
}

const char *scn_client_uart(scn_state_t *r, plant_t *p, const scn_line_t *ln)
{
    (void)p;
    const char *what = ln->argv[1];
    uint32_t d = 0;
    if (!scn_dur_ms(ln->argv[2], &d) || (strcmp(what, "noise") != 0 && strcmp(what, "drop") != 0)) {
        return scn_usage(ln);
    }
    if (r != NULL) {
        if (what[0] == 'n') {
            pipe_noise(&r->wire, r->now, d);
        } else {
            pipe_drop(&r->wire, r->now, d);
        }
    }
    return NULL;
}

const char *scn_client_track_health(scn_state_t *r, const scn_line_t *ln)
{
    uint32_t code = 0;
    if (strcmp(ln->argv[1], "health") != 0 || !host_parse_u32(ln->argv[2], &code)) {
        return scn_usage(ln);
    }
    if (r != NULL && r->ntrack < SCN_TRACK_MAX) {
        r->track[r->ntrack++] = (scn_track_t){code & 0xFFFFFFu, 0, 0};
    }
    return NULL;
}
