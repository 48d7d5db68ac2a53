/* SPDX-License-Identifier: MIT */
/* Ctrl-bus messages (protocol.md §8, §9, §11): one table of sub-commands and
 * codecs for every request and answer, through bounded cursors. Structs are
 * in host order with units in their names; only this codec knows the wire
 * layout. Shared by the firmware (decode requests, encode answers) and by
 * basectl (encode requests, decode answers). */
#ifndef PROTO_MSG_H
#define PROTO_MSG_H

#include "proto/cursor.h"
#include "proto/sb_defs.h"

#define MSG_PROTOCOL_VERSION 1u

/* X(name, code, min_arg_len, feeds_motion_watchdog) — §11 checklist. */
#define MSG_SUB_LIST(X)                           \
    X(CONNECT_BASE, 0x10u, 1u, false)             \
    X(GET_BASE_CONF, 0x20u, 0u, false)            \
    X(GET_BINARY_CONF, 0x21u, 0u, false)          \
    X(GET_BASE_STATUS, 0x30u, 0u, false)          \
    X(GET_BASE_MOTOR_DATA, 0x31u, 0u, false)      \
    X(GET_BASE_SENSOR_DATA, 0x32u, 0u, false)     \
    X(GET_BASE_BUMPER_DATA, 0x33u, 0u, false)     \
    X(GET_AUTO_HOME_DATA, 0x34u, 1u, false)       \
    X(SET_BASE_MOTOR, 0x40u, 16u, true)           \
    X(SET_V_AND_GET_DEADRECKON, 0x41u, 12u, true) \
    X(POLL_BASE_CMD, 0x50u, 0u, false)            \
    X(POLL_BASE_ANS_CMD, 0x5Fu, 0u, false)        \
    X(SEND_EVENT, 0x60u, 1u, false)               \
    X(HEALTH_MGMT, 0x90u, 1u, false)

#define MSG_SUB_ENUM(name, code, min, mw) MSG_SUB_##name = (code),
typedef enum { MSG_SUB_LIST(MSG_SUB_ENUM) MSG_SUB_USER_DEFINED_MESSAGE = 0xA0u } msg_sub_t;
#undef MSG_SUB_ENUM
/* The rows of MSG_SUB_LIST in order: a dense index for switches and tables. */
#define MSG_SUB_ROW_ENUM(name, code, min, mw) MSG_SUB_ROW_##name,
typedef enum { MSG_SUB_LIST(MSG_SUB_ROW_ENUM) MSG_SUB_ROWS } msg_sub_row_t;
#undef MSG_SUB_ROW_ENUM

/* HEALTH_MGMT sub-commands: X(name, code, min_arg_len after the health sub). */
#define MSG_HEALTH_SUB_LIST(X)  \
    X(GET_HEALTH, 0x01u, 0u)    \
    X(GET_ERROR, 0x02u, 1u)     \
    X(CLR_ERROR, 0x03u, 4u)
#define MSG_HEALTH_SUB_ENUM(name, code, min) MSG_HEALTH_##name = (code),
typedef enum { MSG_HEALTH_SUB_LIST(MSG_HEALTH_SUB_ENUM) } msg_health_sub_t;
#undef MSG_HEALTH_SUB_ENUM

/* SEND_EVENT codes (§9.13). */
#define MSG_EVENT_LIST(X)             \
    X(LIDAR_CONN_FAIL, 0x61u)         \
    X(LIDAR_RAMPUP_FAIL, 0x62u)       \
    X(SYSTEM_UP_OK, 0x63u)            \
    X(FIRMWARE_UPDATE, 0x64u)         \
    X(CORE_DISCONNECT, 0x65u)         \
    X(FIRMWARE_UPDATE_OK, 0x66u)      \
    X(START_SWEEP, 0x80u)             \
    X(END_SWEEP, 0x81u)               \
    X(START_VACUUM, 0x82u)            \
    X(END_VACUUM, 0x83u)
#define MSG_EVENT_ENUM(name, code) MSG_EVENT_##name = (code),
typedef enum { MSG_EVENT_LIST(MSG_EVENT_ENUM) } msg_event_t;
#undef MSG_EVENT_ENUM

/* Base command codes for POLL_BASE_CMD (§9.11). */
#define MSG_BASECMD_LIST(X)            \
    X(GET_INFO, 0x51u)                 \
    X(RESET_WIFI, 0x52u)               \
    X(FW_UPGRADING, 0x53u)             \
    X(START_SWEEP, 0x80u)              \
    X(STOP_SWEEP, 0x81u)               \
    X(SPOT_SWEEP, 0x82u)               \
    X(GET_HEALTH, 0x90u)               \
    X(MOVE_FORWARD, 0xA0u)             \
    X(MOVE_BACKWARD, 0xA1u)            \
    X(TURN_LEFT, 0xA2u)                \
    X(TURN_RIGHT, 0xA3u)               \
    X(GO_HOME, 0xA4u)                  \
    X(CANCEL_ACTION, 0xAFu)            \
    X(GET_AUXILIARY_ANCHOR, 0xB0u)
#define MSG_BASECMD_ENUM(name, code) MSG_BASECMD_##name = (code),
typedef enum { MSG_BASECMD_LIST(MSG_BASECMD_ENUM) MSG_BASECMD_RESERVED = 0xFFu } msg_basecmd_t;
#undef MSG_BASECMD_ENUM

/* Table look-ups. Return false / NULL for unknown codes. */
bool msg_sub_known(uint8_t sub);
uint8_t msg_sub_min_args(uint8_t sub);
/* One search for both: false when sub is unknown, else *min_args set. */
bool msg_sub_lookup(uint8_t sub, uint8_t *min_args);
/* The same search: sub's row (MSG_SUB_ROW_<name>) with *min_args set, or
 * MSG_SUB_ROWS (*min_args untouched) when sub is unknown. */
msg_sub_row_t msg_sub_row(uint8_t sub, uint8_t *min_args);
bool msg_sub_feeds_watchdog(uint8_t sub);
bool msg_basecmd_known(uint8_t code);
/* (Names of sub-commands, events and base commands: sim_host/text/msg_text.h.) */

/* ---- Answer sizes (§11) ---- */
#define MSG_CONNECT_ANS_LEN 39u
#define MSG_CONNECT_ANS_LEGACY_LEN 28u
#define MSG_BASE_CONF_ANS_LEN 264u
#define MSG_STATUS_ANS_LEN 2u
#define MSG_MOTOR_DATA_ANS_LEN 9u
#define MSG_SENSOR_DATA_ANS_LEN 64u
#define MSG_BUMPER_ANS_LEN 4u
#define MSG_DR_ANS_LEN 17u
#define MSG_DR_ANS_LEGACY_LEN 13u
#define MSG_HEALTH_ANS_LEN 2u
#define MSG_ERROR_ANS_LEN 36u

#define MSG_POSES_MAX 8u
#define MSG_RANGE_SENSORS 16u
#define MSG_PROBES_MAX 8u
#define MSG_ANCHORS_MAX 15u
#define MSG_BASECMD_DATA_MAX (1u + 12u * MSG_ANCHORS_MAX)
#define MSG_HEALTH_MSG_LEN 32u

/* ---- 0x10 CONNECT_BASE ---- */
#define MSG_MODEL_LEN 12u     /* char[12] */
#define MSG_FW_SUFFIX_LEN 11u /* char[11] */
typedef struct {
    uint8_t protocol_version;
} msg_connect_req_t;

typedef struct {
    char model[MSG_MODEL_LEN];      /* <= 11 chars */
    uint16_t fw_version; /* (major << 8) | minor */
    uint16_t hw_version;
    uint32_t serial[3];
    char fw_suffix[MSG_FW_SUFFIX_LEN]; /* <= 10 chars; absent in legacy layout */
} msg_connect_ans_t;

/* The same fields where they are stored (msg_connect_ans_encode_from):
 * the texts are read up to their NUL or the field's length but one. */
typedef struct {
    const char *model;      /* char[MSG_MODEL_LEN] field */
    uint16_t fw_version;
    uint16_t hw_version;
    const uint32_t *serial; /* [3] */
    const char *fw_suffix;  /* char[MSG_FW_SUFFIX_LEN] field */
} msg_connect_view_t;

/* ---- 0x20 GET_BASE_CONF ---- */
typedef struct {
    int32_t x_mm_q8;
    int32_t y_mm_q8;
    int32_t z_mm_q8;
    uint32_t angle_deg_q8; /* [0, 360) */
} msg_pose_t;

typedef struct {
    uint8_t base_type; /* 0 circle, 1 square */
    uint32_t radius_mm_q8;
    uint8_t motor_type; /* 0 two-wheel differential */
    uint8_t sensor_num;
    msg_pose_t sensors[MSG_POSES_MAX];
    uint8_t bumper_num;
    msg_pose_t bumpers[MSG_POSES_MAX];
} msg_base_conf_ans_t;

/* The fields of msg_base_conf_ans_t but the poses, for a caller whose
 * poses are stored elsewhere (msg_base_conf_ans_encode_from). */
typedef struct {
    uint8_t base_type;
    uint32_t radius_mm_q8;
    uint8_t motor_type;
    uint8_t sensor_num;
    uint8_t bumper_num;
} msg_base_conf_head_t;

/* ---- 0x30 GET_BASE_STATUS ---- */
typedef struct {
    uint8_t battery_pct;
    uint8_t power_status;
} msg_status_ans_t;
#define MSG_POWER_CHARGING 0x01u
#define MSG_POWER_DC_CONNECTED 0x02u
#define MSG_POWER_ON_DOCK 0x04u
#define MSG_POWER_DOCK_DETECTED 0x08u
#define MSG_POWER_DOCK_CONTACTED 0x10u
#define MSG_POWER_DOCK_NEGOTIATING 0x20u

/* ---- 0x31 GET_BASE_MOTOR_DATA ---- */
typedef struct {
    int32_t left_mm;
    int32_t right_mm;
    uint8_t motor_status;
} msg_motor_data_ans_t;
#define MSG_MOTOR_STALL 0x02u
#define MSG_MOTOR_TRACTION_LOST 0x04u

/* ---- 0x32 GET_BASE_SENSOR_DATA ---- */
typedef struct {
    uint32_t range_mm_q16[MSG_RANGE_SENSORS]; /* 0 = no valid reading */
} msg_sensor_data_ans_t;

/* ---- 0x33 GET_BASE_BUMPER_DATA ---- */
typedef struct {
    uint32_t bitmap_active_low; /* bit i: 0 = triggered */
} msg_bumper_ans_t;

/* ---- 0x34 GET_AUTO_HOME_DATA ---- */
typedef struct {
    uint8_t data_type;
} msg_autohome_req_t;
typedef struct {
    uint8_t beacon_count;
    uint8_t probe_count; /* <= MSG_PROBES_MAX */
    uint8_t probes[MSG_PROBES_MAX];
} msg_autohome_ans_t;

/* ---- 0x40 SET_BASE_MOTOR ---- */
typedef struct {
    int32_t left_mm_s;
    int32_t right_mm_s;
    int32_t reserved[2];
} msg_set_motor_req_t;

/* ---- 0x41 SET_V_AND_GET_DEADRECKON ---- */
typedef struct {
    int32_t vx_m_s_q16;
    int32_t vy_m_s_q16;
    int32_t w_rad_s_q16;
} msg_setv_req_t;
typedef struct {
    int32_t dx_mm_q16;
    int32_t dy_mm_q16;
    int32_t dtheta_deg_q16;
    uint8_t motor_status;
    uint32_t timestamp_ms; /* absent in legacy layout */
} msg_dr_ans_t;

/* XOR of the bytes msg_dr_ans_encode writes (the answer's CHK share). */
uint8_t msg_dr_ans_xor(const msg_dr_ans_t *m, bool legacy);

/* ---- 0x50 POLL_BASE_CMD ---- */
typedef struct {
    bool present; /* false: empty answer */
    uint8_t code;
    uint8_t data_len; /* >= 1 when present */
    uint8_t data[MSG_BASECMD_DATA_MAX];
} msg_poll_ans_t;

typedef struct {
    uint16_t id;
    uint32_t range_mm_q8;
    int32_t bearing_deg_q8;
    uint8_t quality_pct;
} msg_anchor_t;
typedef struct {
    uint8_t anchor_type; /* bits 7:5 of Flag */
    bool bearing_valid;  /* bit 4 */
    uint8_t count;       /* bits 3:0, 1..15 */
    msg_anchor_t anchors[MSG_ANCHORS_MAX];
} msg_anchor_report_t;

/* ---- 0x60 SEND_EVENT ---- */
typedef struct {
    uint8_t code;
} msg_event_req_t;

/* ---- 0x90 HEALTH_MGMT ---- */
typedef struct {
    uint8_t sub;
    uint8_t error_id;    /* GET_ERROR */
    uint32_t error_code; /* CLR_ERROR */
} msg_health_req_t;
typedef struct {
    uint8_t health_flag; /* bit0 WARN, bit1 ERROR, bit2 FATAL */
    uint8_t error_count;
} msg_health_ans_t;
typedef struct {
    uint32_t error_code;
    char message[MSG_HEALTH_MSG_LEN]; /* <= 31 chars + NUL */
} msg_error_ans_t;

/* Request decoders: args/n are the bytes after the sub-command. Each returns
 * false when n is below the command's minimum; extra bytes are ignored (§8). */
bool msg_connect_req_decode(const uint8_t *args, size_t n, msg_connect_req_t *m);
bool msg_autohome_req_decode(const uint8_t *args, size_t n, msg_autohome_req_t *m);
bool msg_set_motor_req_decode(const uint8_t *args, size_t n, msg_set_motor_req_t *m);
bool msg_setv_req_decode(const uint8_t *args, size_t n, msg_setv_req_t *m);
bool msg_event_req_decode(const uint8_t *args, size_t n, msg_event_req_t *m);
/* HEALTH_MGMT: false when the health sub is missing, or a known sub lacks its
 * argument. An unknown health sub decodes (sub set) and returns true. */
bool msg_health_req_decode(const uint8_t *args, size_t n, msg_health_req_t *m);

/* Request encoders (for host tools): write sub-command and arguments.
 * Return false if they do not fit. */
bool msg_req_encode_simple(cur_w_t *w, uint8_t sub);
bool msg_connect_req_encode(cur_w_t *w, const msg_connect_req_t *m);
bool msg_autohome_req_encode(cur_w_t *w, const msg_autohome_req_t *m);
bool msg_set_motor_req_encode(cur_w_t *w, const msg_set_motor_req_t *m);
bool msg_setv_req_encode(cur_w_t *w, const msg_setv_req_t *m);
bool msg_event_req_encode(cur_w_t *w, const msg_event_req_t *m);
bool msg_health_req_encode(cur_w_t *w, const msg_health_req_t *m);

/* Answer encoders (firmware): write the full-size body (§5). */
bool msg_connect_ans_encode(cur_w_t *w, const msg_connect_ans_t *m, bool legacy);
bool msg_connect_ans_encode_from(cur_w_t *w, const msg_connect_view_t *v, bool legacy);
bool msg_base_conf_ans_encode(cur_w_t *w, const msg_base_conf_ans_t *m);
/* The same body, the poses read in place (MSG_POSES_MAX each, the unused
 * ones are sent as zeros whatever they hold). */
bool msg_base_conf_ans_encode_from(cur_w_t *w, const msg_base_conf_head_t *h,
                                   const msg_pose_t *sensors, const msg_pose_t *bumpers);
bool msg_status_ans_encode(cur_w_t *w, const msg_status_ans_t *m);
bool msg_motor_data_ans_encode(cur_w_t *w, const msg_motor_data_ans_t *m);
bool msg_sensor_data_ans_encode(cur_w_t *w, const msg_sensor_data_ans_t *m);
bool msg_bumper_ans_encode(cur_w_t *w, const msg_bumper_ans_t *m);
bool msg_autohome_ans_encode(cur_w_t *w, const msg_autohome_ans_t *m);
bool msg_dr_ans_encode(cur_w_t *w, const msg_dr_ans_t *m, bool legacy);
bool msg_poll_ans_encode(cur_w_t *w, const msg_poll_ans_t *m);
/* The same from its fields (data_len bytes at data, read in place). */
bool msg_poll_ans_encode_from(cur_w_t *w, bool present, uint8_t code, const uint8_t *data,
                              size_t data_len);
bool msg_health_ans_encode(cur_w_t *w, const msg_health_ans_t *m);
bool msg_error_ans_encode(cur_w_t *w, const msg_error_ans_t *m);
/* 0xB0 data (Flag + AnchorInfo[n]) into data[]; returns length or 0. */
size_t msg_anchor_report_encode(uint8_t *data, size_t cap, const msg_anchor_report_t *m);

/* Answer decoders (host tools, tests): body/n is the ANS body. Each returns
 * false unless n is exactly a valid size for that answer. */
bool msg_connect_ans_decode(const uint8_t *body, size_t n, msg_connect_ans_t *m, bool *legacy);
bool msg_base_conf_ans_decode(const uint8_t *body, size_t n, msg_base_conf_ans_t *m);
bool msg_status_ans_decode(const uint8_t *body, size_t n, msg_status_ans_t *m);
bool msg_motor_data_ans_decode(const uint8_t *body, size_t n, msg_motor_data_ans_t *m);
bool msg_sensor_data_ans_decode(const uint8_t *body, size_t n, msg_sensor_data_ans_t *m);
bool msg_bumper_ans_decode(const uint8_t *body, size_t n, msg_bumper_ans_t *m);
bool msg_autohome_ans_decode(const uint8_t *body, size_t n, msg_autohome_ans_t *m);
bool msg_dr_ans_decode(const uint8_t *body, size_t n, msg_dr_ans_t *m, bool *legacy);
bool msg_poll_ans_decode(const uint8_t *body, size_t n, msg_poll_ans_t *m);
bool msg_health_ans_decode(const uint8_t *body, size_t n, msg_health_ans_t *m);
bool msg_error_ans_decode(const uint8_t *body, size_t n, msg_error_ans_t *m);
bool msg_anchor_report_decode(const uint8_t *data, size_t n, msg_anchor_report_t *m);
/* True exactly when msg_anchor_report_decode would accept data/n: a Flag
 * with 1..15 anchors and 12 bytes per anchor, nothing more. */
bool msg_anchor_report_valid(const uint8_t *data, size_t n);

#endif
