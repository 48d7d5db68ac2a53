/* SPDX-License-Identifier: MIT */
#include "slambase/config.h"

#include "proto/cursor.h"

#include <stddef.h>
#include <string.h>

#define FLD(f) ((uint16_t)offsetof(settings_t, f))
#define K(id, name, type, field, min, max, unit, since) \
    {id, name, type, 1u, FLD(field), 0u, min, max, unit, since, -1}
#define KA(id, name, type, field0, stride, count, min, max, unit, since, ck) \
    {id, name, type, count, FLD(field0), (uint16_t)(stride), min, max, unit, since, ck}

#define POSE sizeof(msg_pose_t)
#define SAFE sizeof(settings_safety_t)
#define BTN sizeof(settings_button_t)
#define Q8MM(mm) ((int64_t)(mm) * 256)

/* count_key holds the id of the key giving the number of used elements. */
static const config_key_t k_keys[] = {
    K(1, "identity.model", CFG_T_TEXT, model, 1, 11, "text", 1),
    K(2, "identity.hw_version", CFG_T_U16, hw_version, 0, 0xFFFF, "(major<<8)|minor", 1),
    K(10, "geom.track_mm", CFG_T_U16, track_mm, 100, 2000, "mm", 1),
    K(11, "geom.um_per_count_l", CFG_T_Q16, um_per_count_q16[0], 65536, 655360000, "um", 1),
    K(12, "geom.um_per_count_r", CFG_T_Q16, um_per_count_q16[1], 65536, 655360000, "um", 1),
    K(13, "geom.invert_l", CFG_T_BOOL, invert[0], 0, 1, "", 1),
    K(14, "geom.invert_r", CFG_T_BOOL, invert[1], 0, 1, "", 1),
    K(15, "geom.base_type", CFG_T_U8, base_type, 0, 1, "0 circle, 1 square", 1),
    K(16, "geom.radius_mm", CFG_T_U16, radius_mm, 50, 1000, "mm", 1),
    K(20, "geom.range_sensor_num", CFG_T_U8, range_sensor_num, 0, 8, "count", 1),
    KA(21, "geom.range_sensor.#.x_mm", CFG_T_Q8, range_sensors[0].x_mm_q8, POSE, 8, Q8MM(-10000), Q8MM(10000), "mm", 1, 20),
    KA(22, "geom.range_sensor.#.y_mm", CFG_T_Q8, range_sensors[0].y_mm_q8, POSE, 8, Q8MM(-10000), Q8MM(10000), "mm", 1, 20),
    KA(23, "geom.range_sensor.#.z_mm", CFG_T_Q8, range_sensors[0].z_mm_q8, POSE, 8, Q8MM(-10000), Q8MM(10000), "mm", 1, 20),
    KA(24, "geom.range_sensor.#.angle_deg", CFG_T_Q8, range_sensors[0].angle_deg_q8, POSE, 8, 0, 360 * 256 - 1, "deg", 1, 20),
    K(30, "geom.bumper_num", CFG_T_U8, bumper_num, 0, 8, "count", 1),
    KA(31, "geom.bumper.#.x_mm", CFG_T_Q8, bumpers[0].x_mm_q8, POSE, 8, Q8MM(-10000), Q8MM(10000), "mm", 1, 30),
    KA(32, "geom.bumper.#.y_mm", CFG_T_Q8, bumpers[0].y_mm_q8, POSE, 8, Q8MM(-10000), Q8MM(10000), "mm", 1, 30),
    KA(33, "geom.bumper.#.z_mm", CFG_T_Q8, bumpers[0].z_mm_q8, POSE, 8, Q8MM(-10000), Q8MM(10000), "mm", 1, 30),
    KA(34, "geom.bumper.#.angle_deg", CFG_T_Q8, bumpers[0].angle_deg_q8, POSE, 8, 0, 360 * 256 - 1, "deg", 1, 30),
    K(40, "safety.sensor_num", CFG_T_U8, safety_num, 0, SB_SAFETY_SENSORS_MAX, "count", 1),
    KA(41, "safety.sensor.#.id", CFG_T_U8, safety[0].id, SAFE, SB_SAFETY_SENSORS_MAX, 0, 31, "bit", 1, 40),
    KA(42, "safety.sensor.#.kind", CFG_T_U8, safety[0].kind, SAFE, SB_SAFETY_SENSORS_MAX, 0, 1, "0 bumper, 1 cliff", 1, 40),
    KA(43, "safety.sensor.#.input", CFG_T_U8, safety[0].input, SAFE, SB_SAFETY_SENSORS_MAX, 0, 31, "line", 1, 40),
    KA(44, "safety.sensor.#.x_mm", CFG_T_S32, safety[0].x_mm, SAFE, SB_SAFETY_SENSORS_MAX, -10000, 10000, "mm", 1, 40),
    KA(45, "safety.sensor.#.blocks", CFG_T_U8, safety[0].blocks, SAFE, SB_SAFETY_SENSORS_MAX, 0, 3, "0 auto, 1 fwd, 2 back, 3 both", 1, 40),
    KA(46, "safety.sensor.#.ignored", CFG_T_BOOL, safety[0].ignored, SAFE, SB_SAFETY_SENSORS_MAX, 0, 1, "", 1, 40),
    K(50, "safety.estop_input", CFG_T_U8, estop_input, 0, 255, "line, 255 none", 2),
    K(51, "safety.brake_input", CFG_T_U8, brake_input, 0, 255, "line, 255 none", 2),
    K(52, "safety.wheel_drop_l_input", CFG_T_U8, wheel_drop_input[0], 0, 255, "line, 255 none", 2),
    K(53, "safety.wheel_drop_r_input", CFG_T_U8, wheel_drop_input[1], 0, 255, "line, 255 none", 2),
    K(54, "buttons.num", CFG_T_U8, button_num, 0, SETTINGS_BUTTONS_MAX, "count", 2),
    KA(55, "buttons.#.input", CFG_T_U8, buttons[0].input, BTN, SETTINGS_BUTTONS_MAX, 0, 31, "line", 2, 54),
    KA(56, "buttons.#.code", CFG_T_U8, buttons[0].code, BTN, SETTINGS_BUTTONS_MAX, 0, 255, "base command", 2, 54),
    KA(57, "buttons.#.long_code", CFG_T_U8, buttons[0].long_code, BTN, SETTINGS_BUTTONS_MAX, 0, 255, "base command, 0 none", 2, 54),
    KA(58, "buttons.#.long_ms", CFG_T_U16, buttons[0].long_ms, BTN, SETTINGS_BUTTONS_MAX, 0, 60000, "ms", 2, 54),
    K(60, "motion.v_max_mm_s", CFG_T_S32, v_max_mm_s, 50, 2000, "mm/s", 1),
    K(61, "motion.w_max_mrad_s", CFG_T_S32, w_max_mrad_s, 100, 6000, "mrad/s", 1),
    K(62, "motion.wheel_max_mm_s", CFG_T_S32, wheel_max_mm_s, 50, 3000, "mm/s", 1),
    K(63, "motion.accel_mm_s2", CFG_T_S32, accel_mm_s2, 100, 5000, "mm/s2", 1),
    K(64, "motion.decel_mm_s2", CFG_T_S32, decel_mm_s2, 100, 5000, "mm/s2", 1),
    K(65, "motion.quick_decel_mm_s2", CFG_T_S32, quick_decel_mm_s2, 500, 10000, "mm/s2", 1),
    K(66, "motion.ang_accel_mrad_s2", CFG_T_S32, ang_accel_mrad_s2, 500, 20000, "mrad/s2", 1),
    K(67, "motion.cmd_timeout_ms", CFG_T_U32, cmd_timeout_ms, 100, 2000, "ms", 1),
    K(70, "link.liveness_timeout_ms", CFG_T_U32, liveness_timeout_ms, 500, 5000, "ms", 1),
    K(71, "link.baud", CFG_T_U32, baud, 9600, 921600, "baud", 1),
    K(72, "link.byte_timeout_ms", CFG_T_U32, byte_timeout_ms, 2, 100, "ms", 1),
    K(73, "odom.session_gap_ms", CFG_T_U32, session_gap_ms, 2000, 60000, "ms", 1),
    K(80, "compat.legacy_lengths", CFG_T_BOOL, legacy_lengths, 0, 1, "", 1),
    K(81, "compat.health_fatal_level", CFG_T_U8, health_fatal_level, 3, 4, "", 1),
    K(82, "compat.extended_power_bits", CFG_T_BOOL, extended_power_bits, 0, 1, "", 1),
    KA(90, "battery.table_mv.#", CFG_T_U16, battery_table_mv[0], sizeof(uint16_t), 11, 1, 65535, "mV", 1, -1),
    K(91, "battery.warn_pct", CFG_T_U8, battery_warn_pct, 5, 50, "%", 1),
    K(92, "battery.error_pct", CFG_T_U8, battery_error_pct, 1, 30, "%", 1),
    K(93, "battery.r_int_mohm", CFG_T_U16, battery_r_int_mohm, 0, 1000, "mOhm", 1),
    K(94, "battery.overcurrent_ma", CFG_T_U32, battery_overcurrent_ma, 500, 100000, "mA", 1),
    K(100, "basecmd.expiry_ms", CFG_T_U32, basecmd_expiry_ms, 1000, 60000, "ms", 1),
    K(101, "home_ir.beacons", CFG_T_U8, home_beacons, 1, 8, "count", 1),
    K(102, "home_ir.probes", CFG_T_U8, home_probes, 1, 8, "count", 1),
    K(103, "uwb.enabled", CFG_T_BOOL, uwb_enabled, 0, 1, "", 1),
    K(104, "health.latch_expiry_s", CFG_T_U32, latch_expiry_s, 10, 3600, "s", 1),
    K(110, "binconf.blob", CFG_T_BLOB, blob, 1, FRAME_ANS_BODY_MAX, "hex bytes", 1),
};

const config_key_t *config_keys(size_t *n)
{
    *n = SB_ARRAY_LEN(k_keys);
    return k_keys;
}

uint32_t config_crc32(const uint8_t *p, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (unsigned b = 0; b < 8u; b++) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return crc ^ 0xFFFFFFFFu;
}

void config_image_defaults(config_image_t *img)
{
    memset(img, 0, sizeof(*img));
    settings_defaults(&img->s);
    size_t n = SB_MIN((size_t)img->s.blob_len, sizeof(img->blob));
    memcpy(img->blob, img->s.blob, n);
    img->s.blob = img->blob;
    img->s.blob_len = (uint16_t)n;
}

void config_image_copy(config_image_t *dst, const config_image_t *src)
{
    if (dst != src) {
        memcpy(dst, src, sizeof(*dst));
    }
    dst->s.blob = dst->blob;
}

/* ---- raw field access ---- */

static size_t text_len(const char *t, size_t max)
{
    size_t n = 0;
    while (n < max && t[n] != '\0') {
        n++;
    }
    return n;
}

static size_t type_size(uint8_t type)
{
    switch (type) {
    case CFG_T_U8:
    case CFG_T_BOOL:
        return 1u;
    case CFG_T_U16:
        return 2u;
    case CFG_T_U32:
    case CFG_T_S32:
    case CFG_T_Q8:
    case CFG_T_Q16:
        return 4u;
    default:
        return 0u;
    }
}

static uint8_t *field_ptr(settings_t *s, const config_key_t *k, unsigned idx)
{
    return (uint8_t *)s + k->offset + (size_t)k->stride * idx;
}

static const uint8_t *field_cptr(const settings_t *s, const config_key_t *k, unsigned idx)
{
    return (const uint8_t *)s + k->offset + (size_t)k->stride * idx;
}

static bool is_signed(const config_key_t *k)
{
    return k->type == CFG_T_S32 || (k->type == CFG_T_Q8 && k->min < 0);
}

static int64_t get_int(const settings_t *s, const config_key_t *k, unsigned idx)
{
    const uint8_t *p = field_cptr(s, k, idx);
    switch (k->type) {
    case CFG_T_U8: {
        uint8_t v;
        memcpy(&v, p, 1);
        return v;
    }
    case CFG_T_BOOL: {
        bool v;
        memcpy(&v, p, sizeof(v));
        return v ? 1 : 0;
    }
    case CFG_T_U16: {
        uint16_t v;
        memcpy(&v, p, 2);
        return v;
    }
    default: {
        uint32_t v;
        memcpy(&v, p, 4);
        return is_signed(k) ? (int64_t)(int32_t)v : (int64_t)v;
    }
    }
}

static void set_int(settings_t *s, const config_key_t *k, unsigned idx, int64_t v)
{
    uint8_t *p = field_ptr(s, k, idx);
    switch (k->type) {
    case CFG_T_U8: {
        uint8_t x = (uint8_t)v;
        memcpy(p, &x, 1);
        break;
    }
    case CFG_T_BOOL: {
        bool x = v != 0;
        memcpy(p, &x, sizeof(x));
        break;
    }
    case CFG_T_U16: {
        uint16_t x = (uint16_t)v;
        memcpy(p, &x, 2);
        break;
    }
    default: {
        uint32_t x = (uint32_t)v;
        memcpy(p, &x, 4);
        break;
    }
    }
}

static const config_key_t *key_by_id(uint16_t id)
{
    for (size_t i = 0; i < SB_ARRAY_LEN(k_keys); i++) {
        if (k_keys[i].id == id) {
            return &k_keys[i];
        }
    }
    return NULL;
}

/* Elements of k in use (arrays with a count key store only those). */
static unsigned used_count(const settings_t *s, const config_key_t *k)
{
    if (k->count_key < 0) {
        return k->count;
    }
    const config_key_t *ck = key_by_id((uint16_t)k->count_key);
    if (ck == NULL) {
        return k->count;
    }
    int64_t n = get_int(s, ck, 0);
    return (unsigned)(n < 0 ? 0 : (n > k->count ? k->count : n));
}

static bool in_range(const settings_t *s, const config_key_t *k, unsigned idx)
{
    if (k->type == CFG_T_TEXT) {
        const char *t = (const char *)field_cptr(s, k, idx);
        size_t len = 0;
        while (len < 12u && t[len] != '\0') {
            if ((uint8_t)t[len] < 0x20u || (uint8_t)t[len] > 0x7Eu) {
                return false;
            }
            len++;
        }
        return len >= (size_t)k->min && len <= (size_t)k->max;
    }
    if (k->type == CFG_T_BLOB) {
        return s->blob_len >= k->min && s->blob_len <= k->max;
    }
    int64_t v = get_int(s, k, idx);
    return v >= k->min && v <= k->max;
}

/* ---- validation (CF-2) ---- */

static bool baud_allowed(uint32_t b)
{
    static const uint32_t rates[] = {9600u, 19200u, 38400u, 57600u, 115200u,
                                     230400u, 256000u, 460800u, 921600u};
    for (size_t i = 0; i < SB_ARRAY_LEN(rates); i++) {
        if (rates[i] == b) {
            return true;
        }
    }
    return false;
}

/* Walks the blob's tagged tree and checks that every sensor id in it exists
 * in safety.sensors (CF-2). Returns false on a malformed tree or a miss. */
static bool blob_value(cur_r_t *r, const settings_t *s, int depth, bool in_sensor_obj, bool *ok);

static bool blob_object(cur_r_t *r, const settings_t *s, int depth, bool *ok)
{
    uint8_t count = cur_u8(r);
    for (uint8_t i = 0; i < count && r->ok; i++) {
        uint8_t key = cur_u8(r);
        if (!blob_value(r, s, depth + 1, key == 0x19u, ok)) {
            return false;
        }
    }
    return r->ok;
}

static bool blob_value(cur_r_t *r, const settings_t *s, int depth, bool is_id, bool *ok)
{
    if (depth > 8) {
        return false;
    }
    uint8_t type = cur_u8(r);
    switch (type) {
    case 0x10: {
        uint8_t v = cur_u8(r);
        if (is_id) {
            bool found = false;
            for (unsigned i = 0; i < s->safety_num && i < SB_SAFETY_SENSORS_MAX; i++) {
                found = found || s->safety[i].id == v;
            }
            *ok = *ok && found;
        }
        break;
    }
    case 0x11:
        (void)cur_u16(r);
        break;
    case 0x20:
        (void)cur_u32(r);
        break;
    case 0x30:
        cur_skip(r, cur_u8(r));
        break;
    case 0x31:
        (void)cur_u8(r);
        break;
    case 0x40: {
        uint8_t n = cur_u8(r);
        for (uint8_t i = 0; i < n && r->ok; i++) {
            if (!blob_value(r, s, depth + 1, false, ok)) {
                return false;
            }
        }
        break;
    }
    case 0x50:
        return blob_object(r, s, depth, ok);
    case 0x60:
        break;
    default:
        return false;
    }
    return r->ok;
}

sb_err_t config_validate(const settings_t *s, const char **why)
{
    for (size_t i = 0; i < SB_ARRAY_LEN(k_keys); i++) {
        const config_key_t *k = &k_keys[i];
        unsigned n = used_count(s, k);
        for (unsigned e = 0; e < n; e++) {
            if (!in_range(s, k, e)) {
                *why = k->name;
                return SB_ERR_RANGE;
            }
        }
    }
    if (!baud_allowed(s->baud)) {
        *why = "link.baud: not a supported rate";
        return SB_ERR_RANGE;
    }
    if (s->battery_error_pct >= s->battery_warn_pct) {
        *why = "battery.error_pct must be below battery.warn_pct";
        return SB_ERR_RANGE;
    }
    for (unsigned i = 0; i + 1u < 11u; i++) {
        if (s->battery_table_mv[i + 1u] <= s->battery_table_mv[i]) {
            *why = "battery.table_mv must be strictly increasing";
            return SB_ERR_RANGE;
        }
    }
    uint32_t ids = 0;
    for (unsigned i = 0; i < s->safety_num && i < SB_SAFETY_SENSORS_MAX; i++) {
        uint32_t bit = 1u << (s->safety[i].id & 31u);
        if ((ids & bit) != 0u) {
            *why = "safety.sensor ids must be unique";
            return SB_ERR_RANGE;
        }
        ids |= bit;
    }
    if (s->blob == NULL || s->blob_len == 0u || s->blob_len > FRAME_ANS_BODY_MAX) {
        *why = "binconf.blob: 1..507 bytes";
        return SB_ERR_RANGE;
    }
    cur_r_t r = cur_r_init(s->blob, s->blob_len);
    bool ids_ok = true;
    if (!blob_value(&r, s, 0, false, &ids_ok) || r.left != 0u) {
        *why = "binconf.blob: malformed tree";
        return SB_ERR_RANGE;
    }
    if (!ids_ok) {
        *why = "binconf.blob: a sensor id is not in safety.sensors";
        return SB_ERR_RANGE;
    }
    *why = NULL;
    return SB_OK;
}

/* ---- record ---- */

size_t config_record_encode(const config_image_t *img, uint32_t seq, uint8_t *out, size_t cap)
{
    cur_w_t w = cur_w_init(out, cap);
    cur_put_u32(&w, CONFIG_MAGIC);
    cur_put_u16(&w, CONFIG_SCHEMA);
    cur_put_u16(&w, 0); /* body length, patched below */
    cur_put_u32(&w, seq);
    const settings_t *s = &img->s;
    for (size_t i = 0; i < SB_ARRAY_LEN(k_keys); i++) {
        const config_key_t *k = &k_keys[i];
        unsigned n = used_count(s, k);
        for (unsigned e = 0; e < n; e++) {
            cur_put_u16(&w, k->id);
            cur_put_u8(&w, (uint8_t)e);
            if (k->type == CFG_T_TEXT) {
                const char *t = (const char *)field_cptr(s, k, e);
                size_t len = text_len(t, 11u);
                cur_put_u16(&w, (uint16_t)len);
                cur_put_bytes(&w, (const uint8_t *)t, len);
            } else if (k->type == CFG_T_BLOB) {
                cur_put_u16(&w, s->blob_len);
                cur_put_bytes(&w, s->blob, s->blob_len);
            } else {
                size_t sz = type_size(k->type);
                cur_put_u16(&w, (uint16_t)sz);
                uint32_t v = (uint32_t)get_int(s, k, e);
                for (size_t b = 0; b < sz; b++) {
                    cur_put_u8(&w, (uint8_t)(v >> (8u * b)));
                }
            }
        }
    }
    if (!w.ok || w.used + 4u > cap || w.used - CONFIG_HEADER_LEN > 0xFFFFu) {
        return 0;
    }
    size_t body = w.used - CONFIG_HEADER_LEN;
    out[6] = (uint8_t)(body & 0xFFu);
    out[7] = (uint8_t)(body >> 8);
    uint32_t crc = config_crc32(out, w.used);
    cur_put_u32(&w, crc);
    return w.used;
}

config_rec_status_t config_record_decode(const uint8_t *rec, size_t n, config_image_t *img,
                                         uint32_t *seq)
{
    config_image_defaults(img);
    cur_r_t r = cur_r_init(rec, n);
    uint32_t magic = cur_u32(&r);
    uint16_t schema = cur_u16(&r);
    uint16_t body = cur_u16(&r);
    uint32_t sq = cur_u32(&r);
    if (!r.ok || magic != CONFIG_MAGIC) {
        return CONFIG_REC_EMPTY;
    }
    if ((size_t)body + CONFIG_HEADER_LEN + 4u > n) {
        return CONFIG_REC_CORRUPT;
    }
    size_t total = (size_t)body + CONFIG_HEADER_LEN;
    uint32_t crc = (uint32_t)rec[total] | ((uint32_t)rec[total + 1u] << 8) |
                   ((uint32_t)rec[total + 2u] << 16) | ((uint32_t)rec[total + 3u] << 24);
    if (config_crc32(rec, total) != crc) {
        return CONFIG_REC_CORRUPT;
    }
    if (schema == 0u || schema > CONFIG_SCHEMA) {
        return CONFIG_REC_NEWER;
    }
    *seq = sq;
    settings_t *s = &img->s;
    bool bad_field = false;
    cur_r_t b = cur_r_init(&rec[CONFIG_HEADER_LEN], body);
    while (b.left > 0u) {
        uint16_t id = cur_u16(&b);
        uint8_t idx = cur_u8(&b);
        uint16_t len = cur_u16(&b);
        const config_key_t *k = key_by_id(id);
        if (!b.ok || k == NULL || k->since_schema > schema || idx >= k->count || len > b.left) {
            config_image_defaults(img);
            return CONFIG_REC_CORRUPT;
        }
        if (k->type == CFG_T_TEXT) {
            if (len > 11u) {
                config_image_defaults(img);
                return CONFIG_REC_CORRUPT;
            }
            char *t = (char *)field_ptr(s, k, idx);
            memset(t, 0, 12u);
            cur_bytes(&b, (uint8_t *)t, len);
        } else if (k->type == CFG_T_BLOB) {
            if (len > sizeof(img->blob)) {
                config_image_defaults(img);
                return CONFIG_REC_CORRUPT;
            }
            cur_bytes(&b, img->blob, len);
            s->blob_len = len;
        } else {
            if (len != type_size(k->type)) {
                config_image_defaults(img);
                return CONFIG_REC_CORRUPT;
            }
            uint32_t v = 0;
            for (uint16_t i = 0; i < len; i++) {
                v |= (uint32_t)cur_u8(&b) << (8u * i);
            }
            int64_t sv = is_signed(k) ? (int64_t)(int32_t)v : (int64_t)v;
            if (sv < k->min || sv > k->max) {
                bad_field = true; /* left at its default (field-by-field) */
            } else {
                set_int(s, k, idx, sv);
            }
        }
    }
    /* Field-by-field check: an offending field goes back to its default. */
    static config_image_t def; /* 1.2 KB: kept off the stack */
    config_image_defaults(&def);
    bool range = bad_field;
    for (size_t i = 0; i < SB_ARRAY_LEN(k_keys); i++) {
        const config_key_t *k = &k_keys[i];
        for (unsigned e = 0; e < k->count; e++) {
            if (!in_range(s, k, e)) {
                range = true;
                if (k->type == CFG_T_BLOB) {
                    memcpy(img->blob, def.blob, def.s.blob_len);
                    s->blob_len = def.s.blob_len;
                } else if (k->type == CFG_T_TEXT) {
                    memcpy(field_ptr(s, k, e), field_cptr(&def.s, k, e), 12u);
                } else {
                    set_int(s, k, e, get_int(&def.s, k, e));
                }
            }
        }
    }
    const char *why = NULL;
    if (config_validate(s, &why) != SB_OK) {
        /* A cross-check failed: no field-by-field repair is meaningful. */
        config_image_defaults(img);
        return CONFIG_REC_RANGE;
    }
    return range ? CONFIG_REC_RANGE : CONFIG_REC_OK;
}

void config_load(const uint8_t *rec_a, size_t na, const uint8_t *rec_b, size_t nb,
                 config_image_t *img, config_load_result_t *res)
{
    static config_image_t cand[2];
    uint32_t seq[2] = {0, 0};
    const uint8_t *recs[2] = {rec_a, rec_b};
    size_t lens[2] = {na, nb};
    memset(res, 0, sizeof(*res));
    for (unsigned i = 0; i < 2u; i++) {
        res->status[i] = recs[i] != NULL
                             ? config_record_decode(recs[i], lens[i], &cand[i], &seq[i])
                             : CONFIG_REC_EMPTY;
    }
    int pick = -1;
    for (int want = CONFIG_REC_OK; want <= (int)CONFIG_REC_RANGE && pick < 0;
         want += (int)(CONFIG_REC_RANGE - CONFIG_REC_OK)) {
        for (unsigned i = 0; i < 2u; i++) {
            if ((int)res->status[i] != want) {
                continue;
            }
            /* wrap-safe "newer": (int32_t)(seq_i - seq_pick) > 0 */
            if (pick < 0 || (int32_t)(seq[i] - seq[pick]) > 0) {
                pick = (int)i;
            }
        }
    }
    if (pick < 0) {
        config_image_defaults(img);
        return;
    }
    config_image_copy(img, &cand[pick]);
    res->slot = (uint8_t)pick;
    res->seq = seq[pick];
    res->valid = res->status[pick] == CONFIG_REC_OK;
    res->salvaged = !res->valid;
}

void config_apply_safe_limits(settings_t *s)
{
    s->v_max_mm_s = SB_MIN(s->v_max_mm_s, 300);
    s->w_max_mrad_s = SB_MIN(s->w_max_mrad_s, 1000);
}

/* ---- names and text values ---- */

/* Resolves "a.b.3.c" against "a.b.#.c"; returns the key and element. */
static const config_key_t *lookup(const char *name, unsigned *idx)
{
    for (size_t i = 0; i < SB_ARRAY_LEN(k_keys); i++) {
        const char *p = k_keys[i].name;
        const char *q = name;
        unsigned e = 0;
        bool ok = true;
        while (*p != '\0' && ok) {
            if (*p == '#') {
                if (*q < '0' || *q > '9') {
                    ok = false;
                    break;
                }
                e = 0;
                int digits = 0;
                while (*q >= '0' && *q <= '9' && digits < 3) {
                    e = e * 10u + (unsigned)(*q - '0');
                    q++;
                    digits++;
                }
                p++;
            } else if (*p == *q) {
                p++;
                q++;
            } else {
                ok = false;
            }
        }
        if (ok && *q == '\0' && e < k_keys[i].count) {
            *idx = e;
            return &k_keys[i];
        }
    }
    return NULL;
}

bool config_item_name(const config_image_t *img, size_t idx, char *out, size_t cap)
{
    size_t pos = 0;
    for (size_t i = 0; i < SB_ARRAY_LEN(k_keys); i++) {
        const config_key_t *k = &k_keys[i];
        unsigned n = used_count(&img->s, k);
        if (idx < pos + n) {
            unsigned e = (unsigned)(idx - pos);
            size_t o = 0;
            for (const char *p = k->name; *p != '\0' && o + 4u < cap; p++) {
                if (*p == '#') {
                    if (e >= 10u) {
                        out[o++] = (char)('0' + e / 10u);
                    }
                    out[o++] = (char)('0' + e % 10u);
                } else {
                    out[o++] = *p;
                }
            }
            out[o] = '\0';
            return true;
        }
        pos += n;
    }
    return false;
}

static size_t put_u64(char *out, size_t cap, uint64_t v)
{
    char tmp[24];
    size_t n = 0;
    do {
        tmp[n++] = (char)('0' + (v % 10u));
        v /= 10u;
    } while (v != 0u && n < sizeof(tmp));
    size_t o = 0;
    while (n > 0u && o + 1u < cap) {
        out[o++] = tmp[--n];
    }
    out[o] = '\0';
    return o;
}

/* Exact decimal of raw / 2^frac_bits. */
static void fmt_fixed(char *out, size_t cap, int64_t raw, unsigned frac_bits)
{
    size_t o = 0;
    uint64_t mag = raw < 0 ? (uint64_t)(-(raw + 1)) + 1u : (uint64_t)raw;
    if (raw < 0 && o + 1u < cap) {
        out[o++] = '-';
    }
    uint64_t ip = mag >> frac_bits;
    uint64_t fp = mag & ((UINT64_C(1) << frac_bits) - 1u);
    o += put_u64(&out[o], cap - o, ip);
    if (fp != 0u && o + 2u < cap) {
        out[o++] = '.';
        while (fp != 0u && o + 1u < cap) {
            fp *= 10u;
            out[o++] = (char)('0' + (fp >> frac_bits));
            fp &= (UINT64_C(1) << frac_bits) - 1u;
        }
    }
    out[o] = '\0';
}

static const char k_hex[] = "0123456789abcdef";

sb_err_t config_get_text(const config_image_t *img, const char *name, char *out, size_t cap)
{
    unsigned e = 0;
    const config_key_t *k = lookup(name, &e);
    if (k == NULL || cap < 2u) {
        return SB_ERR_NOTFOUND;
    }
    const settings_t *s = &img->s;
    switch (k->type) {
    case CFG_T_TEXT: {
        const char *t = (const char *)field_cptr(s, k, e);
        size_t len = text_len(t, 11u);
        if (len + 1u > cap) {
            return SB_ERR_LENGTH;
        }
        memcpy(out, t, len);
        out[len] = '\0';
        break;
    }
    case CFG_T_BLOB:
        if ((size_t)s->blob_len * 2u + 1u > cap) {
            return SB_ERR_LENGTH;
        }
        for (size_t i = 0; i < s->blob_len; i++) {
            out[2u * i] = k_hex[s->blob[i] >> 4];
            out[2u * i + 1u] = k_hex[s->blob[i] & 15u];
        }
        out[(size_t)s->blob_len * 2u] = '\0';
        break;
    case CFG_T_Q8:
        fmt_fixed(out, cap, get_int(s, k, e), 8u);
        break;
    case CFG_T_Q16:
        fmt_fixed(out, cap, get_int(s, k, e), 16u);
        break;
    default:
        fmt_fixed(out, cap, get_int(s, k, e), 0u);
        break;
    }
    return SB_OK;
}

/* Parses [-]digits[.digits] into round(value * 2^frac_bits), ties away
 * from zero; at most 9 fractional digits are taken into account. */
static bool parse_fixed(const char *t, unsigned frac_bits, int64_t *out)
{
    bool neg = false;
    if (*t == '-' || *t == '+') {
        neg = *t == '-';
        t++;
    }
    if (*t < '0' || *t > '9') {
        return false;
    }
    uint64_t ip = 0;
    while (*t >= '0' && *t <= '9') {
        ip = ip * 10u + (uint64_t)(*t - '0');
        if (ip > UINT64_C(0xFFFFFFFFFF)) {
            return false;
        }
        t++;
    }
    uint64_t num = 0;
    uint64_t den = 1;
    if (*t == '.') {
        t++;
        if (*t < '0' || *t > '9' || frac_bits == 0u) {
            return false;
        }
        while (*t >= '0' && *t <= '9') {
            if (den < UINT64_C(1000000000)) {
                num = num * 10u + (uint64_t)(*t - '0');
                den *= 10u;
            }
            t++;
        }
    }
    if (*t != '\0') {
        return false;
    }
    uint64_t frac = ((num << frac_bits) + den / 2u) / den;
    uint64_t mag = (ip << frac_bits) + frac;
    *out = neg ? -(int64_t)mag : (int64_t)mag;
    return true;
}

static int hexval(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

sb_err_t config_set_text(config_image_t *img, const char *name, const char *value,
                         const char **why)
{
    unsigned e = 0;
    const config_key_t *k = lookup(name, &e);
    if (k == NULL) {
        *why = "unknown key";
        return SB_ERR_NOTFOUND;
    }
    settings_t *s = &img->s;
    if (k->type == CFG_T_TEXT) {
        size_t len = strlen(value);
        if (len < (size_t)k->min || len > (size_t)k->max) {
            *why = "text length out of range";
            return SB_ERR_RANGE;
        }
        for (size_t i = 0; i < len; i++) {
            if ((uint8_t)value[i] < 0x20u || (uint8_t)value[i] > 0x7Eu) {
                *why = "text must be printable ASCII";
                return SB_ERR_RANGE;
            }
        }
        char *t = (char *)field_ptr(s, k, e);
        memset(t, 0, 12u);
        memcpy(t, value, len);
        return SB_OK;
    }
    if (k->type == CFG_T_BLOB) {
        size_t len = strlen(value);
        if ((len % 2u) != 0u || len / 2u < (size_t)k->min || len / 2u > (size_t)k->max) {
            *why = "blob must be 1..507 bytes of hex";
            return SB_ERR_RANGE;
        }
        uint8_t tmp[FRAME_ANS_BODY_MAX] = {0};
        for (size_t i = 0; i < len / 2u; i++) {
            int hi = hexval(value[2u * i]);
            int lo = hexval(value[2u * i + 1u]);
            if (hi < 0 || lo < 0) {
                *why = "blob must be hex digits";
                return SB_ERR_RANGE;
            }
            tmp[i] = (uint8_t)((hi << 4) | lo);
        }
        memcpy(img->blob, tmp, len / 2u);
        s->blob = img->blob;
        s->blob_len = (uint16_t)(len / 2u);
        return SB_OK;
    }
    int64_t v = 0;
    bool ok;
    if (k->type == CFG_T_BOOL &&
        (strcmp(value, "on") == 0 || strcmp(value, "true") == 0 || strcmp(value, "yes") == 0)) {
        v = 1;
        ok = true;
    } else if (k->type == CFG_T_BOOL &&
               (strcmp(value, "off") == 0 || strcmp(value, "false") == 0 ||
                strcmp(value, "no") == 0)) {
        v = 0;
        ok = true;
    } else if (value[0] == '0' && (value[1] == 'x' || value[1] == 'X') && k->type != CFG_T_Q8 &&
               k->type != CFG_T_Q16) {
        ok = value[2] != '\0';
        for (const char *p = &value[2]; *p != '\0' && ok; p++) {
            int h = hexval(*p);
            ok = h >= 0 && v <= INT64_C(0xFFFFFFFF);
            v = v * 16 + (int64_t)h;
        }
    } else {
        unsigned fb = k->type == CFG_T_Q8 ? 8u : (k->type == CFG_T_Q16 ? 16u : 0u);
        ok = parse_fixed(value, fb, &v);
    }
    if (!ok) {
        *why = "not a number";
        return SB_ERR_RANGE;
    }
    if (v < k->min || v > k->max) {
        *why = "out of range";
        return SB_ERR_RANGE;
    }
    set_int(s, k, e, v);
    return SB_OK;
}
