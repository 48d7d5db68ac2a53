/* SPDX-License-Identifier: MIT */
/* The requests a scripted Core client sends (the scenario runner, the soak,
 * basectl bench): one table of kinds with their protocol names, the
 * encoder, and a small request queue. Host code. */
#ifndef SIM_CORE_REQ_H
#define SIM_CORE_REQ_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "proto/msg.h"

typedef enum {
    CORE_REQ_SETV,     /* SET_V_AND_GET_DEADRECKON v, omega */
    CORE_REQ_STATUS,   /* GET_BASE_STATUS */
    CORE_REQ_BUMPERS,  /* GET_BASE_BUMPER_DATA */
    CORE_REQ_SENSORS,  /* GET_BASE_SENSOR_DATA */
    CORE_REQ_MOTOR,    /* GET_BASE_MOTOR_DATA */
    CORE_REQ_HEALTH,   /* HEALTH_MGMT GET_HEALTH */
    CORE_REQ_ERROR,    /* HEALTH_MGMT GET_ERROR id */
    CORE_REQ_POLL,     /* POLL_BASE_CMD */
    CORE_REQ_POLL_ACK, /* POLL_BASE_ANS_CMD */
    CORE_REQ_EVENT,    /* SEND_EVENT code */
    CORE_REQ_CLEAR,    /* HEALTH_MGMT CLR_ERROR code */
    CORE_REQ_CONNECT,  /* CONNECT_BASE with this build's protocol version */
    CORE_REQ_CONF,     /* GET_BASE_CONF */
    CORE_REQ_BINARY_CONF, /* GET_BINARY_CONF */
    CORE_REQ_KINDS
} core_req_kind_t;

typedef struct {
    core_req_kind_t kind;
    double v_m_s;     /* CORE_REQ_SETV */
    double w_rad_s;   /* CORE_REQ_SETV */
    uint8_t id;       /* CORE_REQ_ERROR: entry index; CORE_REQ_EVENT: event code */
    uint32_t code;    /* CORE_REQ_CLEAR: health code */
    void *tag;        /* the caller's (the check waiting for the answer...) */
} core_req_t;

/* "SET_V_AND_GET_DEADRECKON", "GET_ERROR", ...; "?" for an unknown kind. */
const char *core_req_name(core_req_kind_t kind);

/* q's ctrl-bus payload (sub-command and arguments) into pl: its length, 0
 * when it does not fit. */
size_t core_req_payload(const core_req_t *q, uint8_t *pl, size_t cap);

/* q as a request frame (long, with checksum) into fr: its length, 0 when it
 * does not fit. */
size_t core_req_frame(const core_req_t *q, uint8_t *fr, size_t cap);

/* A decoded answer. */
typedef struct {
    bool legacy; /* CONNECT_BASE and SET_V: the older, shorter layout */
    union {
        msg_connect_ans_t connect;
        msg_base_conf_ans_t conf;
        msg_status_ans_t status;
        msg_motor_data_ans_t motor;
        msg_sensor_data_ans_t sensors;
        msg_bumper_ans_t bumpers;
        msg_health_ans_t health;
        msg_error_ans_t error;
        msg_dr_ans_t dr;
        msg_poll_ans_t poll;
    } m;
} core_ans_t;

/* Decodes the answer body (n bytes) to a request of kind into a; false
 * when it is not a valid answer to it. CLR_ERROR, POLL_BASE_ANS_CMD and
 * SEND_EVENT answer with an empty body, GET_BINARY_CONF with 1..507 bytes. */
bool core_ans_decode(core_req_kind_t kind, const uint8_t *body, size_t n, core_ans_t *a);

/* The answer lengths a valid answer to kind has, as text for a report
 * ("2", "39 or 28"). */
const char *core_ans_lengths(core_req_kind_t kind);

/* A pose composed from dead-reckoning increments. */
typedef struct {
    double x_mm;
    double y_mm;
    double theta_rad; /* in (-pi, pi] */
} core_pose_t;

/* p ⊕ (dx, dy, dθ) of a SET_V answer: the increment is in the robot frame
 * at the start of its interval (protocol.md §9.10). */
void core_pose_add(core_pose_t *p, const msg_dr_ans_t *dr);

/* Scanning received bytes for frames (the client's side, protocol.md §4). */
typedef enum {
    CORE_SCAN_OK,   /* a complete, valid frame of *total bytes starts at p[0] */
    CORE_SCAN_MORE, /* p[0..n) is a valid prefix; more bytes are needed */
    CORE_SCAN_BAD   /* p[0] does not start a valid frame (flag, LEN or CHK) */
} core_scan_t;

/* Looks for a frame at p[0] in n bytes. On CORE_SCAN_OK, *total is the
 * frame's size and *hdr its header's (flag and LEN: 2 short, 3 long); the
 * status or command byte is p[*hdr]. */
core_scan_t core_frame_scan(const uint8_t *p, size_t n, size_t *total, size_t *hdr);

/* A bounded FIFO of requests waiting to be sent; a push to a full queue is
 * dropped (returns false). */
#define CORE_REQ_QUEUE_MAX 64
typedef struct {
    core_req_t q[CORE_REQ_QUEUE_MAX];
    int n;
    int cap; /* 1..CORE_REQ_QUEUE_MAX */
} core_req_queue_t;

/* An empty queue holding at most cap requests (clamped to the maximum). */
void core_req_queue_init(core_req_queue_t *queue, int cap);

/* Queues q at the back, or at the front (sent next). */
bool core_req_push(core_req_queue_t *queue, core_req_t q, bool front);
/* Takes the request at the front; false when the queue is empty. */
bool core_req_pop(core_req_queue_t *queue, core_req_t *q);

#endif
