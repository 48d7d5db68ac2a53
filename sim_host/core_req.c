/* SPDX-License-Identifier: MIT */
/* The scripted Core clients' requests: see core_req.h. */
#include "core_req.h"

#include <math.h>
#include <string.h>

#include "proto/cursor.h"
#include "proto/frame.h"
#include "proto/msg.h"

/* Every kind: its name (the sub-command's, or the health sub's under
 * HEALTH_MGMT), sub-command, health sub (0 outside HEALTH_MGMT) and the
 * lengths of a valid answer (protocol.md §11). */
static const struct {
    const char *name;
    uint8_t sub;
    uint8_t health;
    const char *answer_lengths;
} k_kinds[CORE_REQ_KINDS] = {
    [CORE_REQ_SETV] = {"SET_V_AND_GET_DEADRECKON", MSG_SUB_SET_V_AND_GET_DEADRECKON, 0u,
                       "17 or 13"},
    [CORE_REQ_STATUS] = {"GET_BASE_STATUS", MSG_SUB_GET_BASE_STATUS, 0u, "2"},
    [CORE_REQ_BUMPERS] = {"GET_BASE_BUMPER_DATA", MSG_SUB_GET_BASE_BUMPER_DATA, 0u, "4"},
    [CORE_REQ_SENSORS] = {"GET_BASE_SENSOR_DATA", MSG_SUB_GET_BASE_SENSOR_DATA, 0u, "64"},
    [CORE_REQ_MOTOR] = {"GET_BASE_MOTOR_DATA", MSG_SUB_GET_BASE_MOTOR_DATA, 0u, "9"},
    [CORE_REQ_HEALTH] = {"GET_HEALTH", MSG_SUB_HEALTH_MGMT, MSG_HEALTH_GET_HEALTH, "2"},
    [CORE_REQ_ERROR] = {"GET_ERROR", MSG_SUB_HEALTH_MGMT, MSG_HEALTH_GET_ERROR, "36"},
    [CORE_REQ_POLL] = {"POLL_BASE_CMD", MSG_SUB_POLL_BASE_CMD, 0u, "0 or >= 2"},
    [CORE_REQ_POLL_ACK] = {"POLL_BASE_ANS_CMD", MSG_SUB_POLL_BASE_ANS_CMD, 0u, "0"},
    [CORE_REQ_EVENT] = {"SEND_EVENT", MSG_SUB_SEND_EVENT, 0u, "0"},
    [CORE_REQ_CLEAR] = {"CLR_ERROR", MSG_SUB_HEALTH_MGMT, MSG_HEALTH_CLR_ERROR, "0"},
    [CORE_REQ_CONNECT] = {"CONNECT_BASE", MSG_SUB_CONNECT_BASE, 0u, "39 or 28"},
    [CORE_REQ_CONF] = {"GET_BASE_CONF", MSG_SUB_GET_BASE_CONF, 0u, "264 with counts <= 8"},
    [CORE_REQ_BINARY_CONF] = {"GET_BINARY_CONF", MSG_SUB_GET_BINARY_CONF, 0u, "1..507"},
};

const char *core_req_name(core_req_kind_t kind)
{
    return (unsigned)kind < CORE_REQ_KINDS ? k_kinds[kind].name : "?";
}

static int32_t q16(double v)
{
    return (int32_t)llround(v * 65536.0);
}

size_t core_req_payload(const core_req_t *q, uint8_t *pl, size_t cap)
{
    if ((unsigned)q->kind >= CORE_REQ_KINDS) {
        return 0u;
    }
    uint8_t sub = k_kinds[q->kind].sub;
    cur_w_t w = cur_w_init(pl, cap);
    bool ok;
    switch (sub) {
    case MSG_SUB_SET_V_AND_GET_DEADRECKON: {
        msg_setv_req_t m = {q16(q->v_m_s), 0, q16(q->w_rad_s)};
        ok = msg_setv_req_encode(&w, &m);
        break;
    }
    case MSG_SUB_HEALTH_MGMT: {
        msg_health_req_t m = {k_kinds[q->kind].health, q->id, q->code};
        ok = msg_health_req_encode(&w, &m);
        break;
    }
    case MSG_SUB_SEND_EVENT: {
        msg_event_req_t m = {q->id};
        ok = msg_event_req_encode(&w, &m);
        break;
    }
    case MSG_SUB_CONNECT_BASE: {
        msg_connect_req_t m = {MSG_PROTOCOL_VERSION};
        ok = msg_connect_req_encode(&w, &m);
        break;
    }
    default:
        ok = msg_req_encode_simple(&w, sub);
        break;
    }
    return ok ? w.used : 0u;
}

size_t core_req_frame(const core_req_t *q, uint8_t *fr, size_t cap)
{
    uint8_t pl[32];
    size_t n = core_req_payload(q, pl, sizeof(pl));
    return n > 0u ? frame_encode(fr, cap, true, FRAME_CMD_CTRL_BUS, pl, n) : 0u;
}

core_scan_t core_frame_scan(const uint8_t *p, size_t n, size_t *total, size_t *hdr)
{
    if (n == 0u) {
        return CORE_SCAN_MORE;
    }
    size_t h;
    size_t len;
    if (p[0] == FRAME_FLAG_SHORT) {
        h = 2u;
        if (n < h) {
            return CORE_SCAN_MORE;
        }
        len = p[1];
    } else if (p[0] == FRAME_FLAG_LONG) {
        h = 3u;
        if (n < h) {
            return CORE_SCAN_MORE;
        }
        len = (size_t)p[1] | ((size_t)p[2] << 8);
        if (len > FRAME_LONG_LEN_MAX) {
            return CORE_SCAN_BAD;
        }
    } else {
        return CORE_SCAN_BAD;
    }
    if (len == 0u) {
        return CORE_SCAN_BAD;
    }
    size_t t = h + len + 1u;
    if (n < t) {
        return CORE_SCAN_MORE;
    }
    if (frame_xor(p, t) != 0u) {
        return CORE_SCAN_BAD;
    }
    *total = t;
    *hdr = h;
    return CORE_SCAN_OK;
}

void core_req_queue_init(core_req_queue_t *queue, int cap)
{
    queue->n = 0;
    queue->cap = cap < 1 ? 1 : (cap > CORE_REQ_QUEUE_MAX ? CORE_REQ_QUEUE_MAX : cap);
}

bool core_ans_decode(core_req_kind_t kind, const uint8_t *body, size_t n, core_ans_t *a)
{
    a->legacy = false;
    switch (kind) {
    case CORE_REQ_SETV:
        return msg_dr_ans_decode(body, n, &a->m.dr, &a->legacy);
    case CORE_REQ_STATUS:
        return msg_status_ans_decode(body, n, &a->m.status);
    case CORE_REQ_BUMPERS:
        return msg_bumper_ans_decode(body, n, &a->m.bumpers);
    case CORE_REQ_SENSORS:
        return msg_sensor_data_ans_decode(body, n, &a->m.sensors);
    case CORE_REQ_MOTOR:
        return msg_motor_data_ans_decode(body, n, &a->m.motor);
    case CORE_REQ_HEALTH:
        return msg_health_ans_decode(body, n, &a->m.health);
    case CORE_REQ_ERROR:
        return msg_error_ans_decode(body, n, &a->m.error);
    case CORE_REQ_POLL:
        return msg_poll_ans_decode(body, n, &a->m.poll);
    case CORE_REQ_CONNECT:
        return msg_connect_ans_decode(body, n, &a->m.connect, &a->legacy);
    case CORE_REQ_CONF:
        return msg_base_conf_ans_decode(body, n, &a->m.conf);
    case CORE_REQ_BINARY_CONF:
        return n >= 1u && n <= FRAME_ANS_BODY_MAX;
    case CORE_REQ_POLL_ACK:
    case CORE_REQ_EVENT:
    case CORE_REQ_CLEAR:
        return n == 0u;
    case CORE_REQ_KINDS:
    default:
        return false;
    }
}

const char *core_ans_lengths(core_req_kind_t kind)
{
    return (unsigned)kind < CORE_REQ_KINDS ? k_kinds[kind].answer_lengths : "?";
}

void core_pose_add(core_pose_t *p, const msg_dr_ans_t *dr)
{
    double dx = (double)dr->dx_mm_q16 / 65536.0;
    double dy = (double)dr->dy_mm_q16 / 65536.0;
    double dth = (double)dr->dtheta_deg_q16 / 65536.0 * (M_PI / 180.0);
    double c = cos(p->theta_rad);
    double s = sin(p->theta_rad);
    p->x_mm += dx * c - dy * s;
    p->y_mm += dx * s + dy * c;
    p->theta_rad = remainder(p->theta_rad + dth, 2.0 * M_PI);
}

bool core_req_push(core_req_queue_t *queue, core_req_t q, bool front)
{
    if (queue->n >= queue->cap) {
        return false;
    }
    if (front) {
        memmove(&queue->q[1], &queue->q[0], (size_t)queue->n * sizeof(queue->q[0]));
        queue->q[0] = q;
    } else {
        queue->q[queue->n] = q;
    }
    queue->n++;
    return true;
}

bool core_req_pop(core_req_queue_t *queue, core_req_t *q)
{
    if (queue->n <= 0) {
        return false;
    }
    *q = queue->q[0];
    memmove(&queue->q[0], &queue->q[1], (size_t)(queue->n - 1) * sizeof(queue->q[0]));
    queue->n--;
    return true;
}
