/* SPDX-License-Identifier: MIT */
#include "proto/msg.h"

#include <string.h>

#if defined(__GNUC__) || defined(__clang__)
#define MSG_NOINLINE __attribute__((noinline)) /* cold: one copy, not one per caller */
#else
#define MSG_NOINLINE
#endif

/* ---- tables ---- */

/* Codes and limits: the firmware looks up codes only (the names are the
 * host tools', sim_host/text/msg_text.c). */
#define SUB_CODE(name, code, min, mw) code,
static const uint8_t k_sub_codes[] = {MSG_SUB_LIST(SUB_CODE)};
#undef SUB_CODE
#define SUB_MIN(name, code, min, mw) min,
static const uint8_t k_sub_min_args[] = {MSG_SUB_LIST(SUB_MIN)};
#undef SUB_MIN
/* Bit r set: the sub-command of row r feeds the motion watchdog. */
#define SUB_MW(name, code, min, mw) | ((mw) ? 1u << MSG_SUB_ROW_##name : 0u)
#define SUB_MW_BITS (0u MSG_SUB_LIST(SUB_MW))
SB_STATIC_ASSERT(SB_ARRAY_LEN(k_sub_codes) == MSG_SUB_ROWS && MSG_SUB_ROWS <= 32u,
                 "one row per sub-command");

/* Row of sub in the tables, MSG_SUB_ROWS when unknown. */
static msg_sub_row_t sub_find(uint8_t sub)
{
    unsigned i = 0;
    while (i < (unsigned)MSG_SUB_ROWS && k_sub_codes[i] != sub) {
        i++;
    }
    return (msg_sub_row_t)i;
}

bool msg_sub_known(uint8_t sub)
{
    return sub_find(sub) != MSG_SUB_ROWS;
}

uint8_t msg_sub_min_args(uint8_t sub)
{
    msg_sub_row_t r = sub_find(sub);
    return r != MSG_SUB_ROWS ? k_sub_min_args[r] : 0u;
}

msg_sub_row_t msg_sub_row(uint8_t sub, uint8_t *min_args)
{
    msg_sub_row_t r = sub_find(sub);
    if (r != MSG_SUB_ROWS) {
        *min_args = k_sub_min_args[r];
    }
    return r;
}

bool msg_sub_lookup(uint8_t sub, uint8_t *min_args)
{
    return msg_sub_row(sub, min_args) != MSG_SUB_ROWS;
}

bool msg_sub_feeds_watchdog(uint8_t sub)
{
    msg_sub_row_t r = sub_find(sub);
    return r != MSG_SUB_ROWS && ((SUB_MW_BITS >> r) & 1u) != 0u;
}

#define CODE_ONLY(name, code) code,
static const uint8_t k_basecmd_codes[] = {MSG_BASECMD_LIST(CODE_ONLY)};
#undef CODE_ONLY

bool msg_basecmd_known(uint8_t code)
{
    for (size_t i = 0; i < SB_ARRAY_LEN(k_basecmd_codes); i++) {
        if (k_basecmd_codes[i] == code) {
            return true;
        }
    }
    return false;
}

/* ---- request decoders ---- */

/* The first argument byte, 0 when absent: what a cursor read gives. */
static bool get_arg_u8(const uint8_t *args, size_t n, uint8_t *v)
{
    bool ok = args != NULL && n >= 1u;
    *v = ok ? args[0] : 0u;
    return ok;
}

/* count s32 arguments, each 0 from the first one missing on (as a cursor
 * reads them); true when all were there. */
static bool get_args_s32(const uint8_t *args, size_t n, int32_t *v, size_t count)
{
    if (args == NULL) {
        n = 0;
    }
    for (size_t i = 0; i < count; i++) {
        v[i] = n >= 4u * (i + 1u) ? (int32_t)sb_get_le32(&args[4u * i]) : 0;
    }
    return n >= 4u * count;
}

bool msg_connect_req_decode(const uint8_t *args, size_t n, msg_connect_req_t *m)
{
    return get_arg_u8(args, n, &m->protocol_version);
}

bool msg_autohome_req_decode(const uint8_t *args, size_t n, msg_autohome_req_t *m)
{
    return get_arg_u8(args, n, &m->data_type);
}

bool msg_set_motor_req_decode(const uint8_t *args, size_t n, msg_set_motor_req_t *m)
{
    int32_t v[4];
    bool ok = get_args_s32(args, n, v, 4u);
    m->left_mm_s = v[0];
    m->right_mm_s = v[1];
    m->reserved[0] = v[2];
    m->reserved[1] = v[3];
    return ok;
}

bool msg_setv_req_decode(const uint8_t *args, size_t n, msg_setv_req_t *m)
{
    /* the hot request: one length check, direct loads */
    if (args == NULL || n < 12u) {
        int32_t v[3];
        (void)get_args_s32(args, n, v, 3u);
        m->vx_m_s_q16 = v[0];
        m->vy_m_s_q16 = v[1];
        m->w_rad_s_q16 = v[2];
        return false;
    }
    m->vx_m_s_q16 = (int32_t)sb_get_le32(args);
    m->vy_m_s_q16 = (int32_t)sb_get_le32(&args[4]);
    m->w_rad_s_q16 = (int32_t)sb_get_le32(&args[8]);
    return true;
}

bool msg_event_req_decode(const uint8_t *args, size_t n, msg_event_req_t *m)
{
    return get_arg_u8(args, n, &m->code);
}

bool msg_health_req_decode(const uint8_t *args, size_t n, msg_health_req_t *m)
{
    m->error_id = 0;
    m->error_code = 0;
    if (!get_arg_u8(args, n, &m->sub)) {
        return false;
    }
    if (m->sub == (uint8_t)MSG_HEALTH_GET_ERROR) {
        return get_arg_u8(&args[1], n - 1u, &m->error_id);
    }
    if (m->sub == (uint8_t)MSG_HEALTH_CLR_ERROR) {
        if (n < 5u) {
            return false;
        }
        m->error_code = sb_get_le32(&args[1]);
    }
    return true;
}

/* ---- request encoders ---- */

bool msg_req_encode_simple(cur_w_t *w, uint8_t sub)
{
    cur_put_u8(w, sub);
    return w->ok;
}

bool msg_connect_req_encode(cur_w_t *w, const msg_connect_req_t *m)
{
    cur_put_u8(w, MSG_SUB_CONNECT_BASE);
    cur_put_u8(w, m->protocol_version);
    return w->ok;
}

bool msg_autohome_req_encode(cur_w_t *w, const msg_autohome_req_t *m)
{
    cur_put_u8(w, MSG_SUB_GET_AUTO_HOME_DATA);
    cur_put_u8(w, m->data_type);
    return w->ok;
}

bool msg_set_motor_req_encode(cur_w_t *w, const msg_set_motor_req_t *m)
{
    cur_put_u8(w, MSG_SUB_SET_BASE_MOTOR);
    cur_put_s32(w, m->left_mm_s);
    cur_put_s32(w, m->right_mm_s);
    cur_put_s32(w, m->reserved[0]);
    cur_put_s32(w, m->reserved[1]);
    return w->ok;
}

bool msg_setv_req_encode(cur_w_t *w, const msg_setv_req_t *m)
{
    cur_put_u8(w, MSG_SUB_SET_V_AND_GET_DEADRECKON);
    cur_put_s32(w, m->vx_m_s_q16);
    cur_put_s32(w, m->vy_m_s_q16);
    cur_put_s32(w, m->w_rad_s_q16);
    return w->ok;
}

bool msg_event_req_encode(cur_w_t *w, const msg_event_req_t *m)
{
    cur_put_u8(w, MSG_SUB_SEND_EVENT);
    cur_put_u8(w, m->code);
    return w->ok;
}

bool msg_health_req_encode(cur_w_t *w, const msg_health_req_t *m)
{
    cur_put_u8(w, MSG_SUB_HEALTH_MGMT);
    cur_put_u8(w, m->sub);
    if (m->sub == (uint8_t)MSG_HEALTH_GET_ERROR) {
        cur_put_u8(w, m->error_id);
    } else if (m->sub == (uint8_t)MSG_HEALTH_CLR_ERROR) {
        cur_put_u32(w, m->error_code);
    }
    return w->ok;
}

/* ---- answer encoders ---- */

/* Cold answers write through these, one copy each (not one per encoder). */
static MSG_NOINLINE void put_u8(cur_w_t *w, uint8_t v)
{
    cur_put_u8(w, v);
}

/* n little-endian bytes of v. */
static MSG_NOINLINE void put_le(cur_w_t *w, uint32_t v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        put_u8(w, (uint8_t)(v & 0xFFu));
        v >>= 8;
    }
}

static void put_u16(cur_w_t *w, uint16_t v)
{
    put_le(w, v, 2u);
}

static void put_u32(cur_w_t *w, uint32_t v)
{
    put_le(w, v, 4u);
}

static MSG_NOINLINE void put_bytes(cur_w_t *w, const uint8_t *src, size_t n)
{
    cur_put_bytes(w, src, n);
}

static MSG_NOINLINE void put_text(cur_w_t *w, const char *s, size_t n)
{
    cur_put_text(w, s, n);
}

bool msg_connect_ans_encode(cur_w_t *w, const msg_connect_ans_t *m, bool legacy)
{
    msg_connect_view_t v = {m->model, m->fw_version, m->hw_version, m->serial, m->fw_suffix};
    return msg_connect_ans_encode_from(w, &v, legacy);
}

bool msg_connect_ans_encode_from(cur_w_t *w, const msg_connect_view_t *v, bool legacy)
{
    put_text(w, v->model, MSG_MODEL_LEN);
    put_u16(w, v->fw_version);
    put_u16(w, v->hw_version);
    for (size_t i = 0; i < 3u; i++) {
        put_u32(w, v->serial[i]);
    }
    if (!legacy) {
        put_text(w, v->fw_suffix, MSG_FW_SUFFIX_LEN);
    }
    return w->ok;
}

SB_STATIC_ASSERT(sizeof(msg_pose_t) == 16u, "four 32-bit fields, no padding");

/* count, then MSG_POSES_MAX poses as 4 x 32 bits each, unused slots all
 * zero (§9.2); a pose's fields are read in their declaration order. */
static void put_poses(cur_w_t *w, uint8_t count, const msg_pose_t *poses)
{
    const uint8_t *b = (const uint8_t *)poses;
    put_u8(w, count);
    for (size_t k = 0; k < 4u * (size_t)MSG_POSES_MAX; k++) {
        uint32_t v = 0;
        if (k < 4u * (size_t)count) {
            memcpy(&v, &b[4u * k], sizeof(v));
        }
        put_u32(w, v);
    }
}

bool msg_base_conf_ans_encode(cur_w_t *w, const msg_base_conf_ans_t *m)
{
    msg_base_conf_head_t h = {m->base_type, m->radius_mm_q8, m->motor_type, m->sensor_num,
                              m->bumper_num};
    return msg_base_conf_ans_encode_from(w, &h, m->sensors, m->bumpers);
}

bool msg_base_conf_ans_encode_from(cur_w_t *w, const msg_base_conf_head_t *h,
                                   const msg_pose_t *sensors, const msg_pose_t *bumpers)
{
    if (h->sensor_num > MSG_POSES_MAX || h->bumper_num > MSG_POSES_MAX) {
        return false;
    }
    put_u8(w, h->base_type);
    put_u32(w, h->radius_mm_q8);
    put_u8(w, h->motor_type);
    put_poses(w, h->sensor_num, sensors);
    put_poses(w, h->bumper_num, bumpers);
    return w->ok;
}

bool msg_status_ans_encode(cur_w_t *w, const msg_status_ans_t *m)
{
    put_u8(w, m->battery_pct);
    put_u8(w, m->power_status);
    return w->ok;
}

bool msg_motor_data_ans_encode(cur_w_t *w, const msg_motor_data_ans_t *m)
{
    put_u32(w, (uint32_t)m->left_mm);
    put_u32(w, (uint32_t)m->right_mm);
    put_u8(w, m->motor_status);
    return w->ok;
}

bool msg_sensor_data_ans_encode(cur_w_t *w, const msg_sensor_data_ans_t *m)
{
    for (size_t i = 0; i < MSG_RANGE_SENSORS; i++) {
        put_u32(w, m->range_mm_q16[i]);
    }
    return w->ok;
}

bool msg_bumper_ans_encode(cur_w_t *w, const msg_bumper_ans_t *m)
{
    put_u32(w, m->bitmap_active_low);
    return w->ok;
}

bool msg_autohome_ans_encode(cur_w_t *w, const msg_autohome_ans_t *m)
{
    if (m->probe_count > MSG_PROBES_MAX) {
        return false;
    }
    put_u8(w, m->beacon_count);
    put_u8(w, m->probe_count);
    put_bytes(w, m->probes, m->probe_count);
    return w->ok;
}

bool msg_dr_ans_encode(cur_w_t *w, const msg_dr_ans_t *m, bool legacy)
{
    /* the hot answer: room checked once, direct stores */
    uint8_t *p = cur_w_take(w, legacy ? 13u : 17u);
    if (p == NULL) {
        return false;
    }
    sb_put_le32(p, (uint32_t)m->dx_mm_q16);
    sb_put_le32(&p[4], (uint32_t)m->dy_mm_q16);
    sb_put_le32(&p[8], (uint32_t)m->dtheta_deg_q16);
    p[12] = m->motor_status;
    if (!legacy) {
        sb_put_le32(&p[13], m->timestamp_ms);
    }
    return w->ok;
}

uint8_t msg_dr_ans_xor(const msg_dr_ans_t *m, bool legacy)
{
    uint32_t w = (uint32_t)m->dx_mm_q16 ^ (uint32_t)m->dy_mm_q16 ^ (uint32_t)m->dtheta_deg_q16 ^
                 (legacy ? 0u : m->timestamp_ms);
    w ^= w >> 16;
    w ^= w >> 8;
    return (uint8_t)((uint8_t)w ^ m->motor_status);
}

bool msg_poll_ans_encode(cur_w_t *w, const msg_poll_ans_t *m)
{
    return msg_poll_ans_encode_from(w, m->present, m->code, m->data, m->data_len);
}

bool msg_poll_ans_encode_from(cur_w_t *w, bool present, uint8_t code, const uint8_t *data,
                              size_t data_len)
{
    if (!present) {
        return w->ok;
    }
    if (data_len == 0u || data_len > MSG_BASECMD_DATA_MAX) {
        return false;
    }
    put_u8(w, code);
    put_bytes(w, data, data_len);
    return w->ok;
}

bool msg_health_ans_encode(cur_w_t *w, const msg_health_ans_t *m)
{
    put_u8(w, m->health_flag);
    put_u8(w, m->error_count);
    return w->ok;
}

bool msg_error_ans_encode(cur_w_t *w, const msg_error_ans_t *m)
{
    put_u32(w, m->error_code);
    put_text(w, m->message, sizeof(m->message));
    return w->ok;
}

size_t msg_anchor_report_encode(uint8_t *data, size_t cap, const msg_anchor_report_t *m)
{
    if (m->count == 0u || m->count > MSG_ANCHORS_MAX || m->anchor_type > 7u) {
        return 0;
    }
    cur_w_t w = cur_w_init(data, cap);
    uint8_t flag = (uint8_t)((uint8_t)(m->anchor_type << 5) | (m->bearing_valid ? 0x10u : 0u) |
                             (m->count & 0x0Fu));
    cur_put_u8(&w, flag);
    for (uint8_t i = 0; i < m->count; i++) {
        const msg_anchor_t *a = &m->anchors[i];
        cur_put_u16(&w, a->id);
        cur_put_u32(&w, a->range_mm_q8);
        cur_put_s32(&w, m->bearing_valid ? a->bearing_deg_q8 : 0);
        cur_put_u8(&w, a->quality_pct);
        cur_put_u8(&w, 0);
    }
    return w.ok ? w.used : 0u;
}

/* ---- answer decoders ---- */

static bool done_exact(const cur_r_t *r)
{
    return r->ok && r->left == 0u;
}

bool msg_connect_ans_decode(const uint8_t *body, size_t n, msg_connect_ans_t *m, bool *legacy)
{
    if (n != MSG_CONNECT_ANS_LEN && n != MSG_CONNECT_ANS_LEGACY_LEN) {
        return false;
    }
    cur_r_t r = cur_r_init(body, n);
    cur_text(&r, m->model, sizeof(m->model));
    m->fw_version = cur_u16(&r);
    m->hw_version = cur_u16(&r);
    for (size_t i = 0; i < 3u; i++) {
        m->serial[i] = cur_u32(&r);
    }
    memset(m->fw_suffix, 0, sizeof(m->fw_suffix));
    bool is_legacy = (n == MSG_CONNECT_ANS_LEGACY_LEN);
    if (!is_legacy) {
        cur_text(&r, m->fw_suffix, sizeof(m->fw_suffix));
    }
    if (legacy != NULL) {
        *legacy = is_legacy;
    }
    return done_exact(&r);
}

static void get_poses(cur_r_t *r, uint8_t *count, msg_pose_t *poses)
{
    *count = cur_u8(r);
    for (size_t i = 0; i < MSG_POSES_MAX; i++) {
        poses[i].x_mm_q8 = cur_s32(r);
        poses[i].y_mm_q8 = cur_s32(r);
        poses[i].z_mm_q8 = cur_s32(r);
        poses[i].angle_deg_q8 = cur_u32(r);
    }
}

bool msg_base_conf_ans_decode(const uint8_t *body, size_t n, msg_base_conf_ans_t *m)
{
    if (n != MSG_BASE_CONF_ANS_LEN) {
        return false;
    }
    cur_r_t r = cur_r_init(body, n);
    m->base_type = cur_u8(&r);
    m->radius_mm_q8 = cur_u32(&r);
    m->motor_type = cur_u8(&r);
    get_poses(&r, &m->sensor_num, m->sensors);
    get_poses(&r, &m->bumper_num, m->bumpers);
    return done_exact(&r) && m->sensor_num <= MSG_POSES_MAX && m->bumper_num <= MSG_POSES_MAX;
}

bool msg_status_ans_decode(const uint8_t *body, size_t n, msg_status_ans_t *m)
{
    cur_r_t r = cur_r_init(body, n);
    m->battery_pct = cur_u8(&r);
    m->power_status = cur_u8(&r);
    return done_exact(&r);
}

bool msg_motor_data_ans_decode(const uint8_t *body, size_t n, msg_motor_data_ans_t *m)
{
    cur_r_t r = cur_r_init(body, n);
    m->left_mm = cur_s32(&r);
    m->right_mm = cur_s32(&r);
    m->motor_status = cur_u8(&r);
    return done_exact(&r);
}

bool msg_sensor_data_ans_decode(const uint8_t *body, size_t n, msg_sensor_data_ans_t *m)
{
    cur_r_t r = cur_r_init(body, n);
    for (size_t i = 0; i < MSG_RANGE_SENSORS; i++) {
        m->range_mm_q16[i] = cur_u32(&r);
    }
    return done_exact(&r);
}

bool msg_bumper_ans_decode(const uint8_t *body, size_t n, msg_bumper_ans_t *m)
{
    cur_r_t r = cur_r_init(body, n);
    m->bitmap_active_low = cur_u32(&r);
    return done_exact(&r);
}

bool msg_autohome_ans_decode(const uint8_t *body, size_t n, msg_autohome_ans_t *m)
{
    cur_r_t r = cur_r_init(body, n);
    m->beacon_count = cur_u8(&r);
    m->probe_count = cur_u8(&r);
    if (!r.ok || m->probe_count > MSG_PROBES_MAX) {
        return false;
    }
    memset(m->probes, 0, sizeof(m->probes));
    cur_bytes(&r, m->probes, m->probe_count);
    return done_exact(&r);
}

bool msg_dr_ans_decode(const uint8_t *body, size_t n, msg_dr_ans_t *m, bool *legacy)
{
    if (n != MSG_DR_ANS_LEN && n != MSG_DR_ANS_LEGACY_LEN) {
        return false;
    }
    cur_r_t r = cur_r_init(body, n);
    m->dx_mm_q16 = cur_s32(&r);
    m->dy_mm_q16 = cur_s32(&r);
    m->dtheta_deg_q16 = cur_s32(&r);
    m->motor_status = cur_u8(&r);
    bool is_legacy = (n == MSG_DR_ANS_LEGACY_LEN);
    m->timestamp_ms = is_legacy ? 0u : cur_u32(&r);
    if (legacy != NULL) {
        *legacy = is_legacy;
    }
    return done_exact(&r);
}

bool msg_poll_ans_decode(const uint8_t *body, size_t n, msg_poll_ans_t *m)
{
    memset(m, 0, sizeof(*m));
    if (n == 0u) {
        return true;
    }
    if (n < 2u || n - 1u > MSG_BASECMD_DATA_MAX) {
        return false;
    }
    cur_r_t r = cur_r_init(body, n);
    m->present = true;
    m->code = cur_u8(&r);
    m->data_len = (uint8_t)(n - 1u);
    cur_bytes(&r, m->data, m->data_len);
    return done_exact(&r);
}

bool msg_health_ans_decode(const uint8_t *body, size_t n, msg_health_ans_t *m)
{
    cur_r_t r = cur_r_init(body, n);
    m->health_flag = cur_u8(&r);
    m->error_count = cur_u8(&r);
    return done_exact(&r);
}

bool msg_error_ans_decode(const uint8_t *body, size_t n, msg_error_ans_t *m)
{
    cur_r_t r = cur_r_init(body, n);
    m->error_code = cur_u32(&r);
    cur_text(&r, m->message, sizeof(m->message));
    return done_exact(&r);
}

bool msg_anchor_report_decode(const uint8_t *data, size_t n, msg_anchor_report_t *m)
{
    memset(m, 0, sizeof(*m));
    cur_r_t r = cur_r_init(data, n);
    uint8_t flag = cur_u8(&r);
    m->anchor_type = (uint8_t)(flag >> 5);
    m->bearing_valid = (flag & 0x10u) != 0u;
    m->count = (uint8_t)(flag & 0x0Fu);
    if (!r.ok || m->count == 0u) {
        return false;
    }
    for (uint8_t i = 0; i < m->count; i++) {
        msg_anchor_t *a = &m->anchors[i];
        a->id = cur_u16(&r);
        a->range_mm_q8 = cur_u32(&r);
        a->bearing_deg_q8 = cur_s32(&r);
        a->quality_pct = cur_u8(&r);
        (void)cur_u8(&r);
    }
    return done_exact(&r);
}

bool msg_anchor_report_valid(const uint8_t *data, size_t n)
{
    return data != NULL && n >= 1u && (data[0] & 0x0Fu) != 0u &&
           n == 1u + 12u * (size_t)(data[0] & 0x0Fu);
}
