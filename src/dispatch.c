/* SPDX-License-Identifier: MIT */
/* The ctrl-bus dispatcher (protocol.md §3, §6, §8, §9): one accepted frame
 * in, exactly one answer queued (or none for looped-back status frames). */
#include "slambase/core.h"

#include <string.h>

#ifndef SB_FW_MAJOR
#define SB_FW_MAJOR 0
#endif
#ifndef SB_FW_MINOR
#define SB_FW_MINOR 0
#endif
#ifndef SB_FW_TEXT
#define SB_FW_TEXT "0.0.0"
#endif

typedef struct {
    core_t *c;
    uint8_t *frame; /* room for FRAME_MAX_SIZE bytes in the transmit queue */
    cur_w_t body;   /* cursor over the answer body */
    size_t size;    /* the answer frame written, 0 until sent */
} answer_t;

static SB_HOT_INLINE void answer_begin(answer_t *a, core_t *c, uint8_t *out)
{
    SB_ASSERT(out != NULL); /* core_service checked the room */
    a->c = c;
    a->frame = out;
    a->body = cur_w_init(&a->frame[4], FRAME_ANS_BODY_MAX);
    a->size = 0;
}

static void answer_send(answer_t *a, uint8_t status)
{
    SB_ASSERT(a->body.ok); /* every answer fits 507 bytes by construction */
    a->size = frame_finish_answer(a->frame, FRAME_MAX_SIZE, status, a->body.used);
    a->c->link.answers_sent++;
}

/* As answer_send, the body's XOR known from the codec. */
static SB_HOT_INLINE void answer_send_xor(answer_t *a, uint8_t status, uint8_t body_xor)
{
    SB_ASSERT(a->body.ok);
    a->size = frame_finish_answer_xor(a->frame, FRAME_MAX_SIZE, status, a->body.used, body_xor);
    a->c->link.answers_sent++;
}

static void send_ok(answer_t *a)
{
    answer_send(a, FRAME_CMD_ANS);
}

/* Any body written so far is replaced by the error code. */
static void send_error(answer_t *a, uint16_t code)
{
    a->c->link.app_errors_sent++;
    a->c->link.answers_sent++;
    a->size = frame_encode_error(a->frame, FRAME_MAX_SIZE, code);
}

static void do_connect(answer_t *a, const uint8_t *args, size_t n)
{
    msg_connect_req_t req;
    (void)msg_connect_req_decode(args, n, &req); /* length checked by the table */
    if (req.protocol_version != MSG_PROTOCOL_VERSION) {
        send_error(a, FRAME_ERR_NOT_SUPPORT);
        return;
    }
    const core_t *c = a->c;
    /* The text fields are read up to their last byte but one, or a NUL,
     * where they are: the model from the settings, the suffix from
     * SB_FW_TEXT. */
    static const char suffix[] = SB_FW_TEXT;
    msg_connect_view_t v = {c->cfg->model,
                            (uint16_t)(((unsigned)SB_FW_MAJOR << 8) | (unsigned)SB_FW_MINOR),
                            c->cfg->hw_version, c->serial, suffix};
    (void)msg_connect_ans_encode_from(&a->body, &v, c->cfg->legacy_lengths);
    send_ok(a);
}

static void do_base_conf(answer_t *a)
{
    const settings_t *s = a->c->cfg;
    msg_base_conf_head_t h = {s->base_type, (uint32_t)s->radius_mm * 256u, 0u,
                              (uint8_t)SB_MIN(s->range_sensor_num, MSG_POSES_MAX),
                              (uint8_t)SB_MIN(s->bumper_num, MSG_POSES_MAX)};
    (void)msg_base_conf_ans_encode_from(&a->body, &h, s->range_sensors, s->bumpers);
    send_ok(a);
}

static void do_sensor_data(answer_t *a, uint32_t now_ms)
{
    const core_t *c = a->c;
    msg_sensor_data_ans_t ans;
    memset(&ans, 0, sizeof(ans));
    for (unsigned k = 0; k < c->cfg->range_sensor_num && k < SB_RANGE_SENSORS_MAX; k++) {
        ans.range_mm_q16[k] = sensors_range(&c->sensors, k, now_ms);
    }
    (void)msg_sensor_data_ans_encode(&a->body, &ans);
    send_ok(a);
}

static void do_autohome(answer_t *a, const uint8_t *args, size_t n, uint32_t now_ms)
{
    msg_autohome_req_t req;
    (void)msg_autohome_req_decode(args, n, &req);
    if (req.data_type != 0u) {
        send_error(a, FRAME_ERR_NOT_SUPPORT);
        return;
    }
    const core_t *c = a->c;
    msg_autohome_ans_t ans;
    memset(&ans, 0, sizeof(ans));
    ans.beacon_count = c->cfg->home_beacons;
    ans.probe_count = (uint8_t)SB_MIN(c->cfg->home_probes, MSG_PROBES_MAX);
    for (unsigned p = 0; p < ans.probe_count; p++) {
        ans.probes[p] = sensors_probe(&c->sensors, p, now_ms);
    }
    (void)msg_autohome_ans_encode(&a->body, &ans);
    send_ok(a);
}

static void do_setv(answer_t *a, const uint8_t *args, size_t n, uint32_t now_ms)
{
    core_t *c = a->c;
    msg_setv_req_t req;
    (void)msg_setv_req_decode(args, n, &req);
    /* §9.10 order: close the interval and build the answer, then apply the
     * command through the limits, then feed the watchdog. */
    odom_delta_t d;
    odom_take_increment(&c->odom, &d);
    msg_dr_ans_t ans = {d.dx_mm_q16, d.dy_mm_q16, d.dtheta_deg_q16, odom_motor_status(&c->odom),
                        d.timestamp_ms};
    (void)msg_dr_ans_encode(&a->body, &ans, c->cfg->legacy_lengths);
    answer_send_xor(a, FRAME_CMD_ANS, msg_dr_ans_xor(&ans, c->cfg->legacy_lengths));
    motion_cmd_velocity(&c->motion, req.vx_m_s_q16, req.vy_m_s_q16, req.w_rad_s_q16, now_ms);
    safety_on_motion_cmd(&c->safety, req.vx_m_s_q16 == 0 && req.w_rad_s_q16 == 0, now_ms);
}

static void do_health(answer_t *a, const uint8_t *args, size_t n, uint32_t now_ms)
{
    core_t *c = a->c;
    msg_health_req_t req;
    if (!msg_health_req_decode(args, n, &req)) {
        send_error(a, FRAME_ERR_BAD_CMD);
        return;
    }
    switch (req.sub) {
    case MSG_HEALTH_GET_HEALTH: {
        msg_health_ans_t ans;
        health_get_health(&c->health, now_ms, &ans);
        (void)msg_health_ans_encode(&a->body, &ans);
        send_ok(a);
        break;
    }
    case MSG_HEALTH_GET_ERROR: {
        msg_error_ans_t ans;
        if (health_get_error(&c->health, req.error_id, now_ms, &ans) != SB_OK) {
            send_error(a, FRAME_ERR_OPERATION_FAIL);
            return;
        }
        (void)msg_error_ans_encode(&a->body, &ans);
        send_ok(a);
        break;
    }
    case MSG_HEALTH_CLR_ERROR:
        if (health_clear(&c->health, req.error_code, now_ms) != SB_OK) {
            send_error(a, FRAME_ERR_OPERATION_FAIL);
            return;
        }
        send_ok(a);
        break;
    default:
        send_error(a, FRAME_ERR_OPERATION_FAIL);
        break;
    }
}

static void do_ctrl_bus(answer_t *a, const uint8_t *payload, size_t n, uint32_t now_ms)
{
    core_t *c = a->c;
    /* §8 validation order: sub present, sub known, args long enough, values. */
    if (n < 1u) {
        send_error(a, FRAME_ERR_BAD_CMD);
        return;
    }
    uint8_t sub = payload[0];
    const uint8_t *args = &payload[1];
    size_t nargs = n - 1u;
    if (sub == (uint8_t)MSG_SUB_SET_V_AND_GET_DEADRECKON && nargs >= 12u) {
        /* the hot request, known and long enough: no table search */
        do_setv(a, args, nargs, now_ms);
        return;
    }
    uint8_t min_args = 0;
    msg_sub_row_t row = msg_sub_row(sub, &min_args);
    if (row == MSG_SUB_ROWS) {
        send_error(a, FRAME_ERR_NOT_SUPPORT); /* includes 0xA0 (§9.15) */
        return;
    }
    if (nargs < min_args) {
        send_error(a, FRAME_ERR_BAD_CMD); /* no side effect (§8.3) */
        return;
    }
    switch (row) {
    case MSG_SUB_ROW_CONNECT_BASE:
        do_connect(a, args, nargs);
        break;
    case MSG_SUB_ROW_GET_BASE_CONF:
        do_base_conf(a);
        break;
    case MSG_SUB_ROW_GET_BINARY_CONF:
        /* (a blob too long clears ok: answer_send asserts) */
        cur_put_bytes(&a->body, settings_blob(c->cfg), c->cfg->blob_len);
        send_ok(a);
        break;
    case MSG_SUB_ROW_GET_BASE_STATUS: {
        msg_status_ans_t ans = {power_pct(&c->power), power_status_bits(&c->power)};
        (void)msg_status_ans_encode(&a->body, &ans);
        send_ok(a);
        break;
    }
    case MSG_SUB_ROW_GET_BASE_MOTOR_DATA: {
        msg_motor_data_ans_t ans = {odom_cum_mm(&c->odom, 0), odom_cum_mm(&c->odom, 1),
                                    odom_motor_status(&c->odom)};
        (void)msg_motor_data_ans_encode(&a->body, &ans);
        send_ok(a);
        break;
    }
    case MSG_SUB_ROW_GET_BASE_SENSOR_DATA:
        do_sensor_data(a, now_ms);
        break;
    case MSG_SUB_ROW_GET_BASE_BUMPER_DATA: {
        msg_bumper_ans_t ans = {safety_bumper_bitmap(&c->safety)};
        (void)msg_bumper_ans_encode(&a->body, &ans);
        send_ok(a);
        break;
    }
    case MSG_SUB_ROW_GET_AUTO_HOME_DATA:
        do_autohome(a, args, nargs, now_ms);
        break;
    case MSG_SUB_ROW_SET_BASE_MOTOR: {
        msg_set_motor_req_t req;
        (void)msg_set_motor_req_decode(args, nargs, &req);
        send_ok(a);
        motion_cmd_wheels(&c->motion, req.left_mm_s, req.right_mm_s, now_ms);
        safety_on_motion_cmd(&c->safety, req.left_mm_s == 0 && req.right_mm_s == 0, now_ms);
        break;
    }
    /* MSG_SUB_SET_V_AND_GET_DEADRECKON: handled before the switch */
    case MSG_SUB_ROW_POLL_BASE_CMD: {
        uint8_t code = 0;
        const uint8_t *data = NULL;
        size_t len = 0;
        bool present = bq_poll_view(&c->bq, now_ms, &code, &data, &len);
        (void)msg_poll_ans_encode_from(&a->body, present, code, data, len);
        send_ok(a);
        break;
    }
    case MSG_SUB_ROW_POLL_BASE_ANS_CMD:
        send_ok(a);
        bq_ack(&c->bq, now_ms);
        break;
    case MSG_SUB_ROW_SEND_EVENT: {
        msg_event_req_t req;
        (void)msg_event_req_decode(args, nargs, &req);
        send_ok(a); /* EV-1: answer first, then handle */
        events_handle(&c->events, &c->motion, req.code, now_ms);
        break;
    }
    case MSG_SUB_ROW_HEALTH_MGMT:
        do_health(a, args, nargs, now_ms);
        break;
    default:
        send_error(a, FRAME_ERR_NOT_SUPPORT);
        break;
    }
}

size_t dispatch_frame(core_t *c, const frame_t *f, uint32_t now_ms, uint8_t *out)
{
    if (f->cmd == FRAME_CMD_ANS || f->cmd == FRAME_CMD_ANS_RXERR) {
        /* §3: our own answers looped back: discard, count, never answer,
         * and no liveness refresh (MS-4). */
        c->link.looped_back++;
        return 0;
    }
    /* OD-8: a valid frame after a long silence starts a new session; the
     * open increment is discarded before the frame is processed. */
    if (c->session.any_valid_frame && sb_elapsed(now_ms, c->session.last_valid_ms, c->cfg->session_gap_ms)) {
        odom_discard_increment(&c->odom);
        c->link.session_resets++;
    }
    c->session.any_valid_frame = true;
    c->session.last_valid_ms = now_ms;
    motion_link_frame(&c->motion, now_ms);
    if (c->session.link_lost) {
        c->session.link_lost = false;
        health_set(&c->health, HEALTH_CORE_LINK_LOST, 0, false, HC_LEVEL_NONE, now_ms);
    }

    if (f->cmd == FRAME_CMD_SYNC || f->cmd == FRAME_CMD_ECHO) {
        /* §6: verbatim echo in the request's own form. */
        memcpy(out, f->raw, f->raw_len);
        c->link.answers_sent++;
        return f->raw_len;
    }
    answer_t a;
    answer_begin(&a, c, out);
    if (f->cmd != FRAME_CMD_CTRL_BUS) {
        send_error(&a, FRAME_ERR_NOT_SUPPORT); /* §9.16 */
        return a.size;
    }
    do_ctrl_bus(&a, frame_payload(f), frame_payload_len(f), now_ms);
    return a.size;
}
