/* SPDX-License-Identifier: MIT */
/* The scenario's scripted Core client: one request outstanding at a time,
 * as with the Core (150 ms timeout), motion commands integrated into
 * odometry, the sensor poll round robin, health collection; and its script
 * commands (docs/simulator.md, "Core client and link"). */
#include "scenario_internal.h"

#include <stdio.h>
#include <string.h>

#include "host_parse.h"
#include "msg_text.h"
#include "proto/frame.h"

/* ======================================================================
 * Requests and answers
 * ====================================================================== */

static void send_job(scn_state_t *r, const core_req_t *j)
{
    uint8_t fr[FRAME_MAX_SIZE];
    size_t fn = core_req_frame(j, fr, sizeof(fr));
    if (fn == 0u) {
        return;
    }
    r->cur = *j;
    r->busy = true;
    (void)pipe_send(&r->wire, fr, fn);
    r->sent_ms = r->now;
    r->res->requests++;
}

/* The check waiting for the answer to j, or NULL. */
static scn_pcheck_t *check_of(const core_req_t *j)
{
    return j->tag;
}

void scn_client_init(scn_state_t *r)
{
    r->h_period = 200u;
    r->motion_period = 50u;
    r->poll_period = 100u;
    memset(&r->bumpers, 0xFF, sizeof(r->bumpers)); /* none pressed until an answer */
    pipe_init(&r->wire, 115200.0 / 10.0 / 1000.0, &r->p->rng);
    core_req_queue_init(&r->jobs, SCN_JOBS_MAX);
}

void scn_client_push(scn_state_t *r, core_req_t j, bool front)
{
    (void)core_req_push(&r->jobs, j, front);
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
    core_pose_add(&r->odom, &dr);
    r->have_odom = true;
    r->odom_base_ms = dr.timestamp_ms;
    if (r->opt->odom != NULL) {
        fprintf(r->opt->odom, "%.3f,%u,%.3f,%.3f,%.4f\n", (double)r->now / 1000.0,
                (unsigned)dr.timestamp_ms, r->odom.x_mm, r->odom.y_mm, r->odom.theta_rad / DEG);
    }
    return true;
}

/* GET_HEALTH: then GET_ERROR for every entry. */
static bool on_health(scn_state_t *r, const core_req_t *j, const uint8_t *body, size_t n)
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
    scn_client_push(r, (core_req_t){.kind = CORE_REQ_ERROR, .tag = j->tag}, true);
    return false;
}

static bool on_error(scn_state_t *r, const core_req_t *j, const uint8_t *body, size_t n)
{
    msg_error_ans_t e;
    if (msg_error_ans_decode(body, n, &e) && j->id < 32u) {
        r->h_codes[j->id] = e.error_code;
    }
    if ((unsigned)j->id + 1u < r->h_count) {
        core_req_t next = {.kind = CORE_REQ_ERROR, .id = (uint8_t)(j->id + 1u), .tag = j->tag};
        scn_client_push(r, next, true);
        return false;
    }
    health_done(r);
    return true;
}

static bool on_base_cmd(scn_state_t *r, const core_req_t *j, const uint8_t *body, size_t n)
{
    msg_poll_ans_t m;
    if (!msg_poll_ans_decode(body, n, &m) || check_of(j) == NULL) {
        return true;
    }
    scn_checks_base_cmd(r, check_of(j), &m);
    return false;
}

/* An answer (status, body) to the outstanding request. */
static void on_answer(scn_state_t *r, uint8_t status, const uint8_t *body, size_t n)
{
    core_req_t j = r->cur;
    scn_pcheck_t *check = check_of(&j);
    r->busy = false;
    r->res->answers++;
    if (status != FRAME_CMD_ANS) {
        if (check != NULL) {
            check->due_ms = r->now + 20u; /* retry */
        }
        return;
    }
    bool settled = true;
    switch (j.kind) {
    case CORE_REQ_SETV:
        settled = on_dead_reckoning(r, body, n);
        break;
    case CORE_REQ_STATUS:
        (void)msg_status_ans_decode(body, n, &r->status);
        break;
    case CORE_REQ_SENSORS:
        (void)msg_sensor_data_ans_decode(body, n, &r->sensors);
        break;
    case CORE_REQ_BUMPERS:
        (void)msg_bumper_ans_decode(body, n, &r->bumpers);
        break;
    case CORE_REQ_MOTOR:
        (void)msg_motor_data_ans_decode(body, n, &r->motor);
        break;
    case CORE_REQ_HEALTH:
        settled = on_health(r, &j, body, n);
        break;
    case CORE_REQ_ERROR:
        settled = on_error(r, &j, body, n);
        break;
    case CORE_REQ_POLL:
        settled = on_base_cmd(r, &j, body, n);
        break;
    default:
        break;
    }
    if (settled && check != NULL) {
        scn_checks_answered(r, check, true);
    }
}

static void client_rx(scn_state_t *r)
{
    pipe_frame_t f;
    while (pipe_take_frame(&r->wire, &f)) {
        if (r->busy) {
            on_answer(r, f.status, f.body, f.len);
        }
    }
}

static const core_req_kind_t k_poll_cycle[] = {CORE_REQ_STATUS, CORE_REQ_SENSORS,
                                               CORE_REQ_BUMPERS, CORE_REQ_MOTOR};

void scn_client_step(scn_state_t *r)
{
    client_rx(r);
    if (r->busy && (uint32_t)(r->now - r->sent_ms) >= 150u) {
        r->res->timeouts++;
        if (check_of(&r->cur) != NULL) {
            check_of(&r->cur)->due_ms = r->now; /* retry at once */
        }
        r->busy = false;
        pipe_client_flush(&r->wire);
    }
    if (r->wander && (int32_t)(r->now - r->next_wander) >= 0) {
        r->next_wander = r->now + r->wander_period;
        r->v = r->wander_v * (0.2 + 0.8 * plant_rand(&r->p->rng));
        r->w = r->wander_w * (2.0 * plant_rand(&r->p->rng) - 1.0);
    }
    if (r->unplugged || r->busy || pipe_client_queued(&r->wire) > 0u) {
        return;
    }
    if (r->motion_on && (int32_t)(r->now - r->next_motion) >= 0) {
        r->next_motion += r->motion_period;
        if ((int32_t)(r->now - r->next_motion) > 0) {
            r->next_motion = r->now + r->motion_period;
        }
        send_job(r, &(core_req_t){.kind = CORE_REQ_SETV, .v_m_s = r->v, .w_rad_s = r->w});
        return;
    }
    core_req_t j;
    if (core_req_pop(&r->jobs, &j)) {
        send_job(r, &j);
        return;
    }
    if (r->poll_on && (int32_t)(r->now - r->next_poll) >= 0) {
        r->next_poll = r->now + r->poll_period;
        send_job(r, &(core_req_t){.kind = k_poll_cycle[r->poll_idx++ % 4u]});
        return;
    }
    if (r->ntrack > 0 && (int32_t)(r->now - r->next_health) >= 0) {
        r->next_health = r->now + r->h_period;
        send_job(r, &(core_req_t){.kind = CORE_REQ_HEALTH});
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
        scn_client_push(r, (core_req_t){.kind = CORE_REQ_EVENT, .id = code}, true);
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
        scn_client_push(r, (core_req_t){.kind = CORE_REQ_CLEAR, .code = code}, false);
    }
    return NULL;
}

const char *scn_client_connect(scn_state_t *r, plant_t *p, const scn_line_t *ln)
{
    (void)p;
    (void)ln;
    if (r != NULL) {
        scn_client_push(r, (core_req_t){.kind = CORE_REQ_CONNECT}, false);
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
