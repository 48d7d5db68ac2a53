/* SPDX-License-Identifier: MIT */
#include "slambase/config.h"

#include "proto/cursor.h"

#include <stddef.h>
#include <string.h>

/* ---- the key table ----
 * One list, expanded into a pool of names (a struct of char arrays, so the
 * table holds 16-bit offsets instead of pointers), an enum of table indices
 * and the table itself. S: scalar; A: array (stride, count, count key). */

enum {
    U_NONE, U_TEXT, U_HWVER, U_MM, U_UM, U_SHAPE, U_COUNT, U_DEG, U_BIT, U_KIND, U_LINE,
    U_BLOCKS, U_LINE_NONE, U_BASECMD, U_BASECMD0, U_MS, U_MM_S, U_MRAD_S, U_MM_S2,
    U_MRAD_S2, U_BAUD, U_MV, U_PCT, U_MOHM, U_MA, U_S, U_HEX
};

#define Q8MM(mm) ((int32_t)(mm) * 256)
#define POSE sizeof(msg_pose_t)
#define SAFE sizeof(settings_safety_t)
#define BTN sizeof(settings_button_t)
#define NSAFE SB_SAFETY_SENSORS_MAX
#define NBTN SETTINGS_BUTTONS_MAX

/* clang-format off */
/* The value ranges of the keys, each pair once (a key row holds its index). */
#define CONFIG_RANGES(R) \
    R(R_MODEL, 1, 11) \
    R(R_U16, 0, 0xFFFF) \
    R(R_100_2000, 100, 2000) \
    R(R_UM_Q16, 65536, 655360000) \
    R(R_0_1, 0, 1) \
    R(R_50_1000, 50, 1000) \
    R(R_0_8, 0, 8) \
    R(R_POS_Q8, Q8MM(-10000), Q8MM(10000)) \
    R(R_DEG_Q8, 0, 360 * 256 - 1) \
    R(R_NSAFE, 0, NSAFE) \
    R(R_0_31, 0, 31) \
    R(R_MM, -10000, 10000) \
    R(R_0_3, 0, 3) \
    R(R_0_255, 0, 255) \
    R(R_NBTN, 0, NBTN) \
    R(R_0_60000, 0, 60000) \
    R(R_50_2000, 50, 2000) \
    R(R_100_6000, 100, 6000) \
    R(R_50_3000, 50, 3000) \
    R(R_100_5000, 100, 5000) \
    R(R_500_10000, 500, 10000) \
    R(R_500_20000, 500, 20000) \
    R(R_500_5000, 500, 5000) \
    R(R_BAUD, 9600, 921600) \
    R(R_2_100, 2, 100) \
    R(R_2000_60000, 2000, 60000) \
    R(R_3_4, 3, 4) \
    R(R_MV, 1, 65535) \
    R(R_5_50, 5, 50) \
    R(R_1_30, 1, 30) \
    R(R_0_1000, 0, 1000) \
    R(R_500_100000, 500, 100000) \
    R(R_1000_60000, 1000, 60000) \
    R(R_1_8, 1, 8) \
    R(R_10_3600, 10, 3600) \
    R(R_BLOB, 1, FRAME_ANS_BODY_MAX)

#define CONFIG_KEYS(S, A) \
    S(1, "identity.model", TEXT, model, R_MODEL, U_TEXT, 1) \
    S(2, "identity.hw_version", U16, hw_version, R_U16, U_HWVER, 1) \
    S(10, "geom.track_mm", U16, track_mm, R_100_2000, U_MM, 1) \
    S(11, "geom.um_per_count_l", Q16, um_per_count_q16[0], R_UM_Q16, U_UM, 1) \
    S(12, "geom.um_per_count_r", Q16, um_per_count_q16[1], R_UM_Q16, U_UM, 1) \
    S(13, "geom.invert_l", BOOL, invert[0], R_0_1, U_NONE, 1) \
    S(14, "geom.invert_r", BOOL, invert[1], R_0_1, U_NONE, 1) \
    S(15, "geom.base_type", U8, base_type, R_0_1, U_SHAPE, 1) \
    S(16, "geom.radius_mm", U16, radius_mm, R_50_1000, U_MM, 1) \
    S(20, "geom.range_sensor_num", U8, range_sensor_num, R_0_8, U_COUNT, 1) \
    A(21, "geom.range_sensor.#.x_mm", Q8, range_sensors[0].x_mm_q8, POSE, 8, R_POS_Q8, U_MM, 1, KI_20) \
    A(22, "geom.range_sensor.#.y_mm", Q8, range_sensors[0].y_mm_q8, POSE, 8, R_POS_Q8, U_MM, 1, KI_20) \
    A(23, "geom.range_sensor.#.z_mm", Q8, range_sensors[0].z_mm_q8, POSE, 8, R_POS_Q8, U_MM, 1, KI_20) \
    A(24, "geom.range_sensor.#.angle_deg", Q8, range_sensors[0].angle_deg_q8, POSE, 8, R_DEG_Q8, U_DEG, 1, KI_20) \
    S(30, "geom.bumper_num", U8, bumper_num, R_0_8, U_COUNT, 1) \
    A(31, "geom.bumper.#.x_mm", Q8, bumpers[0].x_mm_q8, POSE, 8, R_POS_Q8, U_MM, 1, KI_30) \
    A(32, "geom.bumper.#.y_mm", Q8, bumpers[0].y_mm_q8, POSE, 8, R_POS_Q8, U_MM, 1, KI_30) \
    A(33, "geom.bumper.#.z_mm", Q8, bumpers[0].z_mm_q8, POSE, 8, R_POS_Q8, U_MM, 1, KI_30) \
    A(34, "geom.bumper.#.angle_deg", Q8, bumpers[0].angle_deg_q8, POSE, 8, R_DEG_Q8, U_DEG, 1, KI_30) \
    S(40, "safety.sensor_num", U8, safety_num, R_NSAFE, U_COUNT, 1) \
    A(41, "safety.sensor.#.id", U8, safety[0].id, SAFE, NSAFE, R_0_31, U_BIT, 1, KI_40) \
    A(42, "safety.sensor.#.kind", U8, safety[0].kind, SAFE, NSAFE, R_0_1, U_KIND, 1, KI_40) \
    A(43, "safety.sensor.#.input", U8, safety[0].input, SAFE, NSAFE, R_0_31, U_LINE, 1, KI_40) \
    A(44, "safety.sensor.#.x_mm", S32, safety[0].x_mm, SAFE, NSAFE, R_MM, U_MM, 1, KI_40) \
    A(45, "safety.sensor.#.blocks", U8, safety[0].blocks, SAFE, NSAFE, R_0_3, U_BLOCKS, 1, KI_40) \
    A(46, "safety.sensor.#.ignored", BOOL, safety[0].ignored, SAFE, NSAFE, R_0_1, U_NONE, 1, KI_40) \
    S(50, "safety.estop_input", U8, estop_input, R_0_255, U_LINE_NONE, 2) \
    S(51, "safety.brake_input", U8, brake_input, R_0_255, U_LINE_NONE, 2) \
    S(52, "safety.wheel_drop_l_input", U8, wheel_drop_input[0], R_0_255, U_LINE_NONE, 2) \
    S(53, "safety.wheel_drop_r_input", U8, wheel_drop_input[1], R_0_255, U_LINE_NONE, 2) \
    S(54, "buttons.num", U8, button_num, R_NBTN, U_COUNT, 2) \
    A(55, "buttons.#.input", U8, buttons[0].input, BTN, NBTN, R_0_31, U_LINE, 2, KI_54) \
    A(56, "buttons.#.code", U8, buttons[0].code, BTN, NBTN, R_0_255, U_BASECMD, 2, KI_54) \
    A(57, "buttons.#.long_code", U8, buttons[0].long_code, BTN, NBTN, R_0_255, U_BASECMD0, 2, KI_54) \
    A(58, "buttons.#.long_ms", U16, buttons[0].long_ms, BTN, NBTN, R_0_60000, U_MS, 2, KI_54) \
    S(60, "motion.v_max_mm_s", S32, v_max_mm_s, R_50_2000, U_MM_S, 1) \
    S(61, "motion.w_max_mrad_s", S32, w_max_mrad_s, R_100_6000, U_MRAD_S, 1) \
    S(62, "motion.wheel_max_mm_s", S32, wheel_max_mm_s, R_50_3000, U_MM_S, 1) \
    S(63, "motion.accel_mm_s2", S32, accel_mm_s2, R_100_5000, U_MM_S2, 1) \
    S(64, "motion.decel_mm_s2", S32, decel_mm_s2, R_100_5000, U_MM_S2, 1) \
    S(65, "motion.quick_decel_mm_s2", S32, quick_decel_mm_s2, R_500_10000, U_MM_S2, 1) \
    S(66, "motion.ang_accel_mrad_s2", S32, ang_accel_mrad_s2, R_500_20000, U_MRAD_S2, 1) \
    S(67, "motion.cmd_timeout_ms", U32, cmd_timeout_ms, R_100_2000, U_MS, 1) \
    S(70, "link.liveness_timeout_ms", U32, liveness_timeout_ms, R_500_5000, U_MS, 1) \
    S(71, "link.baud", U32, baud, R_BAUD, U_BAUD, 1) \
    S(72, "link.byte_timeout_ms", U32, byte_timeout_ms, R_2_100, U_MS, 1) \
    S(73, "odom.session_gap_ms", U32, session_gap_ms, R_2000_60000, U_MS, 1) \
    S(80, "compat.legacy_lengths", BOOL, legacy_lengths, R_0_1, U_NONE, 1) \
    S(81, "compat.health_fatal_level", U8, health_fatal_level, R_3_4, U_NONE, 1) \
    S(82, "compat.extended_power_bits", BOOL, extended_power_bits, R_0_1, U_NONE, 1) \
    A(90, "battery.table_mv.#", U16, battery_table_mv[0], sizeof(uint16_t), 11, R_MV, U_MV, 1, -1) \
    S(91, "battery.warn_pct", U8, battery_warn_pct, R_5_50, U_PCT, 1) \
    S(92, "battery.error_pct", U8, battery_error_pct, R_1_30, U_PCT, 1) \
    S(93, "battery.r_int_mohm", U16, battery_r_int_mohm, R_0_1000, U_MOHM, 1) \
    S(94, "battery.overcurrent_ma", U32, battery_overcurrent_ma, R_500_100000, U_MA, 1) \
    S(100, "basecmd.expiry_ms", U32, basecmd_expiry_ms, R_1000_60000, U_MS, 1) \
    S(101, "home_ir.beacons", U8, home_beacons, R_1_8, U_COUNT, 1) \
    S(102, "home_ir.probes", U8, home_probes, R_1_8, U_COUNT, 1) \
    S(103, "uwb.enabled", BOOL, uwb_enabled, R_0_1, U_NONE, 1) \
    S(104, "health.latch_expiry_s", U32, latch_expiry_s, R_10_3600, U_S, 1) \
    S(110, "binconf.blob", BLOB, blob_rel, R_BLOB, U_HEX, 1)
/* clang-format on */

#define KI_ENUM(id, ...) KI_##id,
enum { CONFIG_KEYS(KI_ENUM, KI_ENUM) KI_COUNT };

#define NAME_FIELD(id, name, ...) char n##id[sizeof(name)];
struct name_pool {
    CONFIG_KEYS(NAME_FIELD, NAME_FIELD)
};
#define NAME_INIT(id, name, ...) name,
static const struct name_pool k_names = {CONFIG_KEYS(NAME_INIT, NAME_INIT)};

#define R_ENUM(name, min, max) name,
enum { CONFIG_RANGES(R_ENUM) R_COUNT };
#define R_ROW(name, min, max) {min, max},
typedef struct {
    int32_t min;
    int32_t max;
} range_t;
static const range_t k_ranges[] = {CONFIG_RANGES(R_ROW)};
_Static_assert(R_COUNT <= CONFIG_KEY_RANGES_MAX, "range index fits its bits");

#define NOFF(id) ((uint16_t)offsetof(struct name_pool, n##id))
#define FLD(f) ((uint16_t)offsetof(settings_t, f))
#define RS(range, since) ((uint8_t)((range) | (((since) - 1u) << 6)))
#define ROW_S(id, name, type, field, range, unit, since) \
    {FLD(field), id, CFG_T_##type, 1u, 0u, -1, RS(range, since)},
#define ROW_A(id, name, type, field0, stride, count, range, unit, since, ck) \
    {FLD(field0), id, CFG_T_##type, count, (uint8_t)(stride), ck, RS(range, since)},
static const config_key_t k_keys[] = {CONFIG_KEYS(ROW_S, ROW_A)};

static const range_t *key_range(const config_key_t *k)
{
    return &k_ranges[k->range_since & (CONFIG_KEY_RANGES_MAX - 1u)];
}

int32_t config_key_min(const config_key_t *k)
{
    return key_range(k)->min;
}

int32_t config_key_max(const config_key_t *k)
{
    return key_range(k)->max;
}

unsigned config_key_since(const config_key_t *k)
{
    return ((unsigned)k->range_since >> 6) + 1u;
}

/* Host-only columns: name offset and unit. */
typedef struct {
    uint16_t name;
    uint8_t unit;
} key_text_t;
#define TXT_S(id, name, type, field, range, unit, since) {NOFF(id), unit},
#define TXT_A(id, name, type, field0, stride, count, range, unit, since, ck) {NOFF(id), unit},
static const key_text_t k_text[] = {CONFIG_KEYS(TXT_S, TXT_A)};

_Static_assert(SB_ARRAY_LEN(k_keys) == KI_COUNT, "one row per key");
_Static_assert(KI_COUNT < 256u, "table index fits the journal's u8");
_Static_assert(sizeof(struct name_pool) < 65536u, "name offsets are u16");

static const char *const k_units[] = {
    "", "text", "(major<<8)|minor", "mm", "um", "0 circle, 1 square", "count", "deg", "bit",
    "0 bumper, 1 cliff", "line", "0 auto, 1 fwd, 2 back, 3 both", "line, 255 none",
    "base command", "base command, 0 none", "ms", "mm/s", "mrad/s", "mm/s2", "mrad/s2", "baud",
    "mV", "%", "mOhm", "mA", "s", "hex bytes",
};
_Static_assert(SB_ARRAY_LEN(k_units) == U_HEX + 1u, "one text per unit");

const config_key_t *config_keys(size_t *n)
{
    *n = SB_ARRAY_LEN(k_keys);
    return k_keys;
}

const char *config_key_name(const config_key_t *k)
{
    return (const char *)&k_names + k_text[k - k_keys].name;
}

const char *config_key_unit(const config_key_t *k)
{
    uint8_t u = k_text[k - k_keys].unit;
    return u < SB_ARRAY_LEN(k_units) ? k_units[u] : "";
}

/* ---- small string helpers (no libc str* on the firmware path) ---- */

static size_t str_len(const char *s)
{
    size_t n = 0;
    while (s[n] != '\0') {
        n++;
    }
    return n;
}

/* t[0..n) equals the NUL-terminated word w. */
static bool str_is(const char *t, size_t n, const char *w)
{
    size_t i = 0;
    while (i < n && w[i] != '\0' && t[i] == w[i]) {
        i++;
    }
    return i == n && w[i] == '\0';
}

/* ---- CRC-32 ---- */

uint32_t config_crc32_update(uint32_t crc, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (unsigned b = 0; b < 8u; b++) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return crc;
}

uint32_t config_crc32(const uint8_t *p, size_t n)
{
    return config_crc32_update(CONFIG_CRC_INIT, p, n) ^ CONFIG_CRC_INIT;
}

/* ---- images and staging ---- */

void config_image_defaults(config_image_t *img)
{
    memset(img, 0, sizeof(*img));
    settings_defaults(&img->s);
    memcpy(img->blob, settings_blob(&img->s), img->s.blob_len);
    settings_set_blob(&img->s, img->blob, img->s.blob_len);
}

void config_image_copy(config_image_t *dst, const config_image_t *src)
{
    if (dst != src) {
        memcpy(dst, src, sizeof(*dst));
    }
    settings_set_blob(&dst->s, dst->blob, dst->s.blob_len);
}

/* An image whose blob points elsewhere gets its own copy. */
static void image_own_blob(config_image_t *img)
{
    const uint8_t *b = settings_blob(&img->s);
    if (b != img->blob) {
        size_t n = SB_MIN((size_t)img->s.blob_len, sizeof(img->blob));
        memmove(img->blob, b, n);
        settings_set_blob(&img->s, img->blob, (uint16_t)n);
    }
}

void config_stage_init(config_staging_t *st, const settings_t *base)
{
    st->base = base;
    st->n = 0;
    st->model_set = false;
    st->blob_set = false;
    st->locked = false;
    st->blob_len = 0;
}

/* ---- raw field access through a view ---- */

/* Bytes of a numeric field (a record entry's value length); 0 for text
 * and the blob. */
static size_t type_size(uint8_t type)
{
    static const uint8_t k_size[] = {
        [CFG_T_U8] = 1u, [CFG_T_U16] = 2u, [CFG_T_U32] = 4u, [CFG_T_S32] = 4u, [CFG_T_BOOL] = 1u,
        [CFG_T_Q8] = 4u, [CFG_T_Q16] = 4u, [CFG_T_TEXT] = 0u, [CFG_T_BLOB] = 0u,
    };
    return type < SB_ARRAY_LEN(k_size) ? k_size[type] : 0u;
}

static bool is_signed(const config_key_t *k)
{
    return k->type == CFG_T_S32 || config_key_min(k) < 0;
}

/* Numeric fields by size: a bool is one byte holding 0 or 1 (stored
 * values are range-checked first). */
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "config.c reads and writes the low bytes of a u32: little-endian targets only"
#endif
static uint32_t raw_get(const settings_t *s, const config_key_t *k, unsigned e)
{
    const uint8_t *p = (const uint8_t *)s + k->offset + (size_t)k->stride * e;
    size_t n = type_size(k->type);
    uint32_t v = 0;
    memcpy(&v, p, n); /* the low n bytes: little-endian (checked above) */
    return v;
}

static void raw_set(settings_t *s, const config_key_t *k, unsigned e, uint32_t v)
{
    uint8_t *p = (uint8_t *)s + k->offset + (size_t)k->stride * e;
    memcpy(p, &v, type_size(k->type));
}

static bool raw_in_range(const config_key_t *k, uint32_t v)
{
    if (is_signed(k)) {
        int32_t sv = (int32_t)v;
        return sv >= config_key_min(k) && sv <= config_key_max(k);
    }
    return v >= (uint32_t)config_key_min(k) && v <= (uint32_t)config_key_max(k);
}

/* Journal entry i: CONFIG_EDIT_BYTES at the end of the store, entry 0 last. */
static const uint8_t *edit_at(const config_staging_t *st, unsigned i)
{
    return &st->u.store[CONFIG_STAGE_BYTES - (i + 1u) * CONFIG_EDIT_BYTES];
}

static uint8_t *edit_mut(config_staging_t *st, unsigned i)
{
    return &st->u.store[CONFIG_STAGE_BYTES - (i + 1u) * CONFIG_EDIT_BYTES];
}

static uint32_t edit_val(const uint8_t *e)
{
    return (uint32_t)e[2] | ((uint32_t)e[3] << 8) | ((uint32_t)e[4] << 16) | ((uint32_t)e[5] << 24);
}

static void edit_set_val(uint8_t *e, uint32_t v)
{
    e[2] = (uint8_t)v;
    e[3] = (uint8_t)(v >> 8);
    e[4] = (uint8_t)(v >> 16);
    e[5] = (uint8_t)(v >> 24);
}

/* Bytes of the store the staged blob occupies. */
static size_t stage_blob_bytes(const config_staging_t *st)
{
    return st->blob_set ? st->blob_len : 0u;
}

static int edit_find(const config_staging_t *st, unsigned ki, unsigned e)
{
    for (unsigned i = 0; i < st->n; i++) {
        const uint8_t *p = edit_at(st, i);
        if (p[0] == ki && p[1] == e) {
            return (int)i;
        }
    }
    return -1;
}

static uint32_t vget(const config_view_t *v, unsigned ki, unsigned e)
{
    if (v->st != NULL) {
        int i = edit_find(v->st, ki, e);
        if (i >= 0) {
            return edit_val(edit_at(v->st, (unsigned)i));
        }
    }
    return raw_get(v->s, &k_keys[ki], e);
}

static const char *vmodel(const config_view_t *v)
{
    return v->st != NULL && v->st->model_set ? v->st->model : v->s->model;
}

static const uint8_t *vblob(const config_view_t *v, uint16_t *len)
{
    if (v->st != NULL && v->st->blob_set) {
        *len = v->st->blob_len;
        return v->st->u.store;
    }
    *len = v->s->blob_len;
    return settings_blob(v->s);
}

/* Elements of key ki in use (arrays with a count key store only those). */
static unsigned used_count(const config_view_t *v, unsigned ki)
{
    const config_key_t *k = &k_keys[ki];
    if (k->count_key < 0) {
        return k->count;
    }
    uint32_t n = vget(v, (unsigned)k->count_key, 0);
    return n > k->count ? k->count : (unsigned)n;
}

/* Characters of t before its NUL, at most max. */
static size_t text_len(const char *t, size_t max)
{
    size_t len = 0;
    while (len < max && t[len] != '\0') {
        len++;
    }
    return len;
}

/* Why text t[0..n) is refused: length out of min..max, or not printable ASCII. */
static uint8_t text_why(const config_key_t *k, const char *t, size_t n)
{
    if (n < (size_t)config_key_min(k) || n > (size_t)config_key_max(k)) {
        return CONFIG_WHY_TEXT_LEN;
    }
    for (size_t i = 0; i < n; i++) {
        if ((uint8_t)t[i] < 0x20u || (uint8_t)t[i] > 0x7Eu) {
            return CONFIG_WHY_TEXT_CHARS;
        }
    }
    return CONFIG_WHY_NONE;
}

/* The 12-byte text field t: printable ASCII of min..max characters. */
static bool text_ok(const char *t, const config_key_t *k)
{
    return text_why(k, t, text_len(t, 12u)) == CONFIG_WHY_NONE;
}

static bool in_range(const config_view_t *v, unsigned ki, unsigned e)
{
    const config_key_t *k = &k_keys[ki];
    if (k->type == CFG_T_TEXT) {
        return text_ok(vmodel(v), k);
    }
    if (k->type == CFG_T_BLOB) {
        uint16_t len;
        return vblob(v, &len) != NULL && len >= config_key_min(k) && len <= config_key_max(k);
    }
    return raw_in_range(k, vget(v, ki, e));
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

/* Walks the blob's tagged tree and checks that every sensor id in it (a
 * u8 value under object key 0x19) is set in ids, the mask of the
 * configured safety.sensors ids (CF-2). Values nest at most 8 deep below
 * the root. Iterative, with the open containers' remaining item counts
 * in a small array: no recursion on the boot-time stack. Returns false on
 * a malformed tree. */
#define BLOB_DEPTH_MAX 8u
static bool blob_walk(cur_r_t *r, uint32_t ids, bool *ok)
{
    uint8_t left[BLOB_DEPTH_MAX + 1u]; /* items still to read per open container */
    uint16_t is_obj = 0;               /* bit d: open container d is an object */
    unsigned depth = 0;                /* open containers = depth of the next value */
    for (;;) {
        bool id = false;
        if (depth > BLOB_DEPTH_MAX) {
            return false;
        }
        if (depth > 0u && (((unsigned)is_obj >> (depth - 1u)) & 1u) != 0u) {
            id = cur_u8(r) == 0x19u;
        }
        uint8_t type = cur_u8(r);
        switch (type) {
        case 0x10: {
            uint8_t val = cur_u8(r);
            if (id && (val > 31u || ((ids >> val) & 1u) == 0u)) {
                *ok = false;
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
        case 0x40:
        case 0x50: {
            /* array: n values; object: n (u8 key, value) pairs */
            uint8_t n = cur_u8(r);
            if (n != 0u && r->ok) {
                left[depth] = n;
                is_obj = (uint16_t)((is_obj & ~(1u << depth)) | ((type == 0x50u ? 1u : 0u) << depth));
                depth++;
                continue;
            }
            break;
        }
        case 0x60:
            break;
        default:
            return false;
        }
        if (!r->ok) {
            return false;
        }
        while (depth > 0u && --left[depth - 1u] == 0u) {
            depth--;
        }
        if (depth == 0u) {
            return true;
        }
    }
}

sb_err_t config_view_validate(const config_view_t *v, uint8_t *why)
{
    for (unsigned ki = 0; ki < KI_COUNT; ki++) {
        unsigned n = used_count(v, ki);
        for (unsigned e = 0; e < n; e++) {
            if (!in_range(v, ki, e)) {
                *why = CONFIG_WHY_FIELD;
                return SB_ERR_RANGE;
            }
        }
    }
    if (!baud_allowed(vget(v, KI_71, 0))) {
        *why = CONFIG_WHY_BAUD;
        return SB_ERR_RANGE;
    }
    if (vget(v, KI_92, 0) >= vget(v, KI_91, 0)) {
        *why = CONFIG_WHY_BATTERY_PCT;
        return SB_ERR_RANGE;
    }
    for (unsigned i = 0; i + 1u < 11u; i++) {
        if (vget(v, KI_90, i + 1u) <= vget(v, KI_90, i)) {
            *why = CONFIG_WHY_BATTERY_TABLE;
            return SB_ERR_RANGE;
        }
    }
    uint32_t ids = 0;
    unsigned ns = used_count(v, KI_41);
    for (unsigned i = 0; i < ns; i++) {
        uint32_t bit = 1u << (vget(v, KI_41, i) & 31u);
        if ((ids & bit) != 0u) {
            *why = CONFIG_WHY_SAFETY_IDS;
            return SB_ERR_RANGE;
        }
        ids |= bit;
    }
    uint16_t blen;
    const uint8_t *blob = vblob(v, &blen);
    if (blob == NULL || blen == 0u || blen > FRAME_ANS_BODY_MAX) {
        *why = CONFIG_WHY_BLOB_SIZE;
        return SB_ERR_RANGE;
    }
    cur_r_t r = cur_r_init(blob, blen);
    bool ids_ok = true;
    if (!blob_walk(&r, ids, &ids_ok) || r.left != 0u) {
        *why = CONFIG_WHY_BLOB_TREE;
        return SB_ERR_RANGE;
    }
    if (!ids_ok) {
        *why = CONFIG_WHY_BLOB_IDS;
        return SB_ERR_RANGE;
    }
    *why = CONFIG_WHY_NONE;
    return SB_OK;
}

static const char *const k_why[CONFIG_WHY_COUNT] = {
    "",
    "unknown key",
    "out of range",
    "text length out of range",
    "text must be printable ASCII",
    "blob must be 1..507 bytes",
    "+= is for binconf.blob only",
    "a number is 4 bytes",
    "too many pending changes: commit and restart first",
    "a value is out of range",
    "link.baud: not a supported rate",
    "battery.error_pct must be below battery.warn_pct",
    "battery.table_mv must be strictly increasing",
    "safety.sensor ids must be unique",
    "binconf.blob: 1..507 bytes",
    "binconf.blob: malformed tree",
    "binconf.blob: a sensor id is not in safety.sensors",
    "wheels must be stopped",
    "record does not fit the slot",
    "write or verify failed",
    "no storage",
    "settings run from RAM: commit and restart first",
};

const char *config_why_text(unsigned why)
{
    return why < CONFIG_WHY_COUNT ? k_why[why] : "?";
}

sb_err_t config_validate(const settings_t *s, const char **why)
{
    config_view_t v = config_view_of(s);
    uint8_t code = CONFIG_WHY_NONE;
    sb_err_t rc = config_view_validate(&v, &code);
    *why = rc == SB_OK ? NULL : config_why_text(code);
    return rc;
}

/* ---- record writing: streamed through a chunk buffer ---- */

typedef struct {
    config_sink_fn sink; /* NULL: measure only */
    void *ctx;
    uint32_t crc;
    size_t total;
    bool ok;
    uint8_t len;
    uint8_t buf[CONFIG_CHUNK];
} wr_t;

static void w_flush(wr_t *w)
{
    if (w->len > 0u && w->sink != NULL && w->ok && w->sink(w->ctx, w->buf, w->len) != 0) {
        w->ok = false;
    }
    w->len = 0;
}

static void w_byte(wr_t *w, uint8_t b)
{
    w->crc = config_crc32_update(w->crc, &b, 1u);
    w->total++;
    if (w->sink != NULL) {
        w->buf[w->len++] = b;
        if (w->len == CONFIG_CHUNK) {
            w_flush(w);
        }
    }
}

static void w_le(wr_t *w, uint32_t v, unsigned n)
{
    for (unsigned i = 0; i < n; i++) {
        w_byte(w, (uint8_t)(v >> (8u * i)));
    }
}

static void w_bytes(wr_t *w, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        w_byte(w, p[i]);
    }
}

static void w_record(wr_t *w, const config_view_t *v, uint32_t seq, uint16_t body)
{
    w_le(w, CONFIG_MAGIC, 4u);
    w_le(w, CONFIG_SCHEMA, 2u);
    w_le(w, body, 2u);
    w_le(w, seq, 4u);
    for (unsigned ki = 0; ki < KI_COUNT; ki++) {
        const config_key_t *k = &k_keys[ki];
        unsigned n = used_count(v, ki);
        for (unsigned e = 0; e < n; e++) {
            w_le(w, k->id, 2u);
            w_byte(w, (uint8_t)e);
            if (k->type == CFG_T_TEXT) {
                const char *t = vmodel(v);
                size_t len = text_len(t, 11u);
                w_le(w, (uint32_t)len, 2u);
                w_bytes(w, (const uint8_t *)t, len);
            } else if (k->type == CFG_T_BLOB) {
                uint16_t len;
                const uint8_t *b = vblob(v, &len);
                if (b == NULL) {
                    len = 0;
                }
                w_le(w, len, 2u);
                w_bytes(w, b, len);
            } else {
                unsigned sz = (unsigned)type_size(k->type);
                w_le(w, sz, 2u);
                w_le(w, vget(v, ki, e), sz);
            }
        }
    }
}

size_t config_record_write(const config_view_t *v, uint32_t seq, config_sink_fn sink, void *ctx)
{
    wr_t w;
    memset(&w, 0, sizeof(w));
    w.ok = true;
    w_record(&w, v, seq, 0); /* measure */
    size_t body = w.total - CONFIG_HEADER_LEN;
    if (body > 0xFFFFu) {
        return 0;
    }
    size_t total = w.total + 4u;
    if (sink == NULL) {
        return total;
    }
    w.sink = sink;
    w.ctx = ctx;
    w.total = 0;
    w.crc = CONFIG_CRC_INIT;
    w_record(&w, v, seq, (uint16_t)body);
    w_le(&w, w.crc ^ CONFIG_CRC_INIT, 4u);
    w_flush(&w);
    return w.ok && w.total == total ? total : 0u;
}

typedef struct {
    uint8_t *out;
    size_t cap;
    size_t used;
} mem_sink_t;

static int mem_sink(void *ctx, const uint8_t *p, size_t n)
{
    mem_sink_t *m = ctx;
    if (n > m->cap - m->used) {
        return -1;
    }
    memcpy(&m->out[m->used], p, n);
    m->used += n;
    return 0;
}

size_t config_record_encode(const config_image_t *img, uint32_t seq, uint8_t *out, size_t cap)
{
    config_view_t v = config_view_of(&img->s);
    mem_sink_t m = {out, cap, 0};
    return config_record_write(&v, seq, mem_sink, &m);
}

/* ---- record reading: in place ---- */

static const config_key_t *key_by_id(uint16_t id)
{
    for (size_t i = 0; i < SB_ARRAY_LEN(k_keys); i++) {
        if (k_keys[i].id == id) {
            return &k_keys[i];
        }
    }
    return NULL;
}

/* Entry header; NULL when malformed for this schema. */
static const config_key_t *r_entry(cur_r_t *r, uint16_t schema, uint8_t *idx, uint16_t *len)
{
    const config_key_t *k = key_by_id(cur_u16(r));
    *idx = cur_u8(r);
    *len = cur_u16(r);
    if (!r->ok || k == NULL || config_key_since(k) > schema || *idx >= k->count || *len > r->left) {
        return NULL;
    }
    if (k->type == CFG_T_TEXT) {
        return *len <= 11u ? k : NULL;
    }
    if (k->type == CFG_T_BLOB) {
        return *len <= FRAME_ANS_BODY_MAX ? k : NULL;
    }
    return *len == type_size(k->type) ? k : NULL;
}

/* One pass over the record at rec (n bytes readable). s NULL: checks
 * header, CRC and entry structure only. Otherwise also applies each
 * in-range field onto the defaults in *s (an out-of-range one keeps its
 * default: field-by-field salvage) and runs the cross checks. *len gets the
 * record's length when it fits n. */
static config_rec_status_t record_pass(const uint8_t *rec, size_t n, settings_t *s,
                                       uint32_t *seq, size_t *len)
{
    if (s != NULL) {
        settings_defaults(s);
    }
    if (rec == NULL || n < CONFIG_HEADER_LEN) {
        return CONFIG_REC_EMPTY;
    }
    if (sb_get_le32(rec) != CONFIG_MAGIC) {
        return CONFIG_REC_EMPTY;
    }
    uint32_t schema_body = sb_get_le32(&rec[4]); /* schema u16, body length u16 */
    uint16_t schema = (uint16_t)schema_body;
    uint16_t body = (uint16_t)(schema_body >> 16);
    uint32_t sq = sb_get_le32(&rec[8]);
    size_t end = CONFIG_HEADER_LEN + (size_t)body;
    if (end + 4u > n) {
        return CONFIG_REC_CORRUPT;
    }
    *len = end + 4u;
    bool crc_ok = config_crc32(rec, end) == sb_get_le32(&rec[end]);
    cur_r_t r = cur_r_init(&rec[CONFIG_HEADER_LEN], body);
    bool structure_ok = true;
    bool range = false;
    while (r.left > 0u) {
        uint8_t e;
        uint16_t vlen;
        const config_key_t *k = r_entry(&r, schema, &e, &vlen);
        if (k == NULL) {
            structure_ok = false;
            break;
        }
        const uint8_t *val = r.p;
        cur_skip(&r, vlen);
        if (s == NULL) {
            continue;
        }
        if (k->type == CFG_T_TEXT) {
            char t[12] = {0};
            memcpy(t, val, vlen);
            if (text_ok(t, k)) {
                memcpy((uint8_t *)s + k->offset, t, sizeof(t));
            } else {
                range = true; /* left at its default */
            }
        } else if (k->type == CFG_T_BLOB) {
            if (vlen >= (uint16_t)config_key_min(k)) {
                settings_set_blob(s, val, vlen);
            } else {
                range = true;
            }
        } else {
            uint32_t v = 0;
            for (unsigned i = vlen; i-- > 0u;) {
                v = (v << 8) | val[i];
            }
            if (raw_in_range(k, v)) {
                raw_set(s, k, e, v);
            } else {
                range = true;
            }
        }
    }
    config_rec_status_t st = CONFIG_REC_OK;
    uint8_t why = CONFIG_WHY_NONE;
    config_view_t view = config_view_of(s);
    if (crc_ok && (schema == 0u || schema > CONFIG_SCHEMA)) {
        st = CONFIG_REC_NEWER; /* intact, but not ours to read */
    } else if (!crc_ok || !structure_ok) {
        st = CONFIG_REC_CORRUPT;
    } else {
        *seq = sq; /* intact: OK, or RANGE below */
        if (s != NULL && config_view_validate(&view, &why) != SB_OK) {
            st = CONFIG_REC_RANGE; /* a cross check: no field-by-field repair is meaningful */
        } else if (range) {
            return CONFIG_REC_RANGE;
        }
    }
    if (st != CONFIG_REC_OK && s != NULL) {
        settings_defaults(s);
    }
    return st;
}

config_rec_status_t config_record_check(const uint8_t *rec, size_t n, uint32_t *seq)
{
    size_t len = 0;
    return record_pass(rec, n, NULL, seq, &len);
}

config_rec_status_t config_record_read(const uint8_t *rec, size_t n, settings_t *s,
                                       uint32_t *seq)
{
    size_t len = 0;
    return record_pass(rec, n, s, seq, &len);
}

config_rec_status_t config_record_decode(const uint8_t *rec, size_t n, config_image_t *img,
                                         uint32_t *seq)
{
    config_rec_status_t st = config_record_read(rec, n, &img->s, seq);
    image_own_blob(img);
    return st;
}

void config_load_from(const uint8_t *const rec[2], const size_t n[2], settings_t *s,
                      config_load_result_t *res)
{
    uint32_t seq[2] = {0, 0};
    size_t len[2] = {0, 0};
    memset(res, 0, sizeof(*res));
    for (unsigned i = 0; i < 2u; i++) {
        res->status[i] = (uint8_t)record_pass(rec[i], n[i], NULL, &seq[i], &len[i]);
    }
    /* The newer intact slot first (wrap-safe: (int32_t)(a - b) > 0). */
    unsigned first = res->status[1] == CONFIG_REC_OK &&
                     (res->status[0] != CONFIG_REC_OK || (int32_t)(seq[1] - seq[0]) > 0);
    /* A valid slot, the newer first; else the newest intact one whose only
     * faults are out-of-range fields, field by field (CF-2). */
    unsigned pick = 2u;
    for (unsigned j = 0; j < 4u && pick == 2u; j++) {
        unsigned i = first ^ (j & 1u);
        if (j < 2u && res->status[i] == CONFIG_REC_OK) {
            res->status[i] = (uint8_t)record_pass(rec[i], n[i], s, &seq[i], &len[i]);
            pick = res->status[i] == CONFIG_REC_OK ? i : 2u;
        } else if (j >= 2u && res->status[i] == CONFIG_REC_RANGE) {
            pick = i;
            (void)record_pass(rec[i], n[i], s, &seq[i], &len[i]); /* s may hold the other one */
        }
    }
    if (pick == 2u) {
        settings_defaults(s);
        return;
    }
    res->slot = (uint8_t)pick;
    res->seq = seq[pick];
    res->rec_len = (uint16_t)len[pick];
    res->valid = res->status[pick] == CONFIG_REC_OK;
    res->salvaged = !res->valid;
}

void config_load(const uint8_t *rec_a, size_t na, const uint8_t *rec_b, size_t nb,
                 config_image_t *img, config_load_result_t *res)
{
    const uint8_t *const rec[2] = {rec_a, rec_b};
    const size_t n[2] = {rec_a != NULL ? na : 0u, rec_b != NULL ? nb : 0u};
    config_load_from(rec, n, &img->s, res);
    image_own_blob(img);
}

/* ---- names and text values ---- */

/* Resolves "a.b.3.c" (n characters) against "a.b.#.c"; returns the table
 * index or -1, and the element. */
static int lookup(const char *name, size_t n, unsigned *idx)
{
    for (unsigned ki = 0; ki < KI_COUNT; ki++) {
        const char *p = config_key_name(&k_keys[ki]);
        size_t q = 0;
        unsigned e = 0;
        bool ok = true;
        while (*p != '\0' && ok) {
            if (*p == '#') {
                unsigned digits = 0;
                while (q < n && name[q] >= '0' && name[q] <= '9' && digits < 3u) {
                    e = e * 10u + (unsigned)(name[q] - '0');
                    q++;
                    digits++;
                }
                ok = digits > 0u;
                p++;
            } else if (q < n && *p == name[q]) {
                p++;
                q++;
            } else {
                ok = false;
            }
        }
        if (ok && q == n && e < k_keys[ki].count) {
            *idx = e;
            return (int)ki;
        }
    }
    return -1;
}

bool config_view_item_name(const config_view_t *v, size_t idx, char *out, size_t cap)
{
    size_t pos = 0;
    for (unsigned ki = 0; ki < KI_COUNT; ki++) {
        unsigned n = used_count(v, ki);
        if (idx < pos + n) {
            unsigned e = (unsigned)(idx - pos);
            size_t o = 0;
            for (const char *p = config_key_name(&k_keys[ki]); *p != '\0' && o + 4u < cap; p++) {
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

bool config_item_name(const config_image_t *img, size_t idx, char *out, size_t cap)
{
    config_view_t v = config_view_of(&img->s);
    return config_view_item_name(&v, idx, out, cap);
}

static size_t put_u32(char *out, uint32_t v)
{
    char tmp[10];
    size_t n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    size_t o = 0;
    while (n > 0u) {
        out[o++] = tmp[--n];
    }
    return o;
}

/* Exact decimal of raw / 2^frac_bits into out (>= 30 bytes); returns the length. */
static size_t fmt_fixed(char *out, uint32_t raw, bool sgn, unsigned frac_bits)
{
    size_t o = 0;
    uint32_t mag = raw;
    if (sgn && (int32_t)raw < 0) {
        out[o++] = '-';
        mag = 0u - raw;
    }
    uint32_t mask = (1u << frac_bits) - 1u;
    o += put_u32(&out[o], mag >> frac_bits);
    uint32_t fp = mag & mask;
    if (fp != 0u) {
        out[o++] = '.';
        while (fp != 0u) {
            fp *= 10u; /* < 2^20 */
            out[o++] = (char)('0' + (fp >> frac_bits));
            fp &= mask;
        }
    }
    out[o] = '\0';
    return o;
}

static const char k_hex[] = "0123456789abcdef";

sb_err_t config_view_get(const config_view_t *v, const char *name, size_t nlen, size_t off,
                         char *out, size_t cap, size_t *total)
{
    unsigned e = 0;
    int ki = lookup(name, nlen, &e);
    if (ki < 0 || cap < 1u) {
        return SB_ERR_NOTFOUND;
    }
    const config_key_t *k = &k_keys[ki];
    size_t o = 0;
    if (k->type == CFG_T_BLOB) {
        uint16_t len;
        const uint8_t *b = vblob(v, &len);
        *total = (size_t)len * 2u;
        for (size_t i = off; i < *total && o + 1u < cap; i++) {
            uint8_t byte = b[i / 2u];
            out[o++] = k_hex[(i & 1u) != 0u ? (byte & 15u) : (byte >> 4)];
        }
        out[o] = '\0';
        return SB_OK;
    }
    char t[CONFIG_TEXT_MAX];
    size_t len = 0;
    if (k->type == CFG_T_TEXT) {
        const char *m = vmodel(v);
        while (len < 11u && m[len] != '\0') {
            t[len] = m[len];
            len++;
        }
    } else {
        unsigned fb = k->type == CFG_T_Q8 ? 8u : (k->type == CFG_T_Q16 ? 16u : 0u);
        len = fmt_fixed(t, vget(v, (unsigned)ki, e), is_signed(k), fb);
    }
    *total = len;
    for (size_t i = off; i < len && o + 1u < cap; i++) {
        out[o++] = t[i];
    }
    out[o] = '\0';
    return SB_OK;
}

sb_err_t config_get_text(const config_image_t *img, const char *name, char *out, size_t cap)
{
    config_view_t v = config_view_of(&img->s);
    size_t total = 0;
    sb_err_t rc = config_view_get(&v, name, str_len(name), 0, out, cap, &total);
    if (rc == SB_OK && total + 1u > cap) {
        return SB_ERR_LENGTH;
    }
    return rc;
}

/* Parses [-+]digits[.digits] (n characters) into the magnitude of
 * round(value * 2^frac_bits), ties away from zero; at most 9 fractional
 * digits count. *big on overflow of 32 bits. False if not a number. */
static bool parse_fixed(const char *t, size_t n, unsigned frac_bits, bool *neg, uint32_t *mag,
                        bool *big)
{
    size_t i = 0;
    *neg = false;
    *big = false;
    if (i < n && (t[i] == '-' || t[i] == '+')) {
        *neg = t[i] == '-';
        i++;
    }
    if (i >= n || t[i] < '0' || t[i] > '9') {
        return false;
    }
    uint32_t ip = 0;
    for (; i < n && t[i] >= '0' && t[i] <= '9'; i++) {
        uint32_t d = (uint32_t)(t[i] - '0');
        if (ip > (0xFFFFFFFFu - d) / 10u) {
            *big = true;
        } else {
            ip = ip * 10u + d;
        }
    }
    uint32_t num = 0;
    uint32_t den = 1;
    if (i < n && t[i] == '.') {
        i++;
        if (i >= n || t[i] < '0' || t[i] > '9' || frac_bits == 0u) {
            return false;
        }
        for (; i < n && t[i] >= '0' && t[i] <= '9'; i++) {
            if (den < 1000000000u) {
                num = num * 10u + (uint32_t)(t[i] - '0');
                den *= 10u;
            }
        }
    }
    if (i != n) {
        return false;
    }
    /* frac = round(num * 2^frac_bits / den), by long division (num < den <= 1e9) */
    uint32_t q = 0;
    uint32_t r = num;
    for (unsigned b = 0; b < frac_bits; b++) {
        r <<= 1;
        q <<= 1;
        if (r >= den) {
            r -= den;
            q |= 1u;
        }
    }
    if (den > 1u && r * 2u >= den) {
        q++;
    }
    if (ip > (0xFFFFFFFFu >> frac_bits)) {
        *big = true;
    }
    *mag = (ip << frac_bits) + q;
    if (*mag < q) {
        *big = true;
    }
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

/* Numeric text -> raw field bits (sign-extended to 32 bits), range-checked
 * when check is set (else only that it fits 32 bits). NULL or the reason. */
static const char *parse_value(const config_key_t *k, const char *t, size_t n, uint32_t *raw,
                               bool check)
{
    bool neg = false;
    bool big = false;
    uint32_t mag = 0;
    if (k->type == CFG_T_BOOL && (str_is(t, n, "on") || str_is(t, n, "true") || str_is(t, n, "yes"))) {
        mag = 1u;
    } else if (k->type == CFG_T_BOOL &&
               (str_is(t, n, "off") || str_is(t, n, "false") || str_is(t, n, "no"))) {
        mag = 0u;
    } else if (n > 2u && t[0] == '0' && (t[1] == 'x' || t[1] == 'X') && k->type != CFG_T_Q8 &&
               k->type != CFG_T_Q16) {
        for (size_t i = 2; i < n; i++) {
            int h = hexval(t[i]);
            if (h < 0) {
                return "not a number";
            }
            big = big || mag > 0x0FFFFFFFu;
            mag = (mag << 4) | (uint32_t)h;
        }
    } else {
        unsigned fb = k->type == CFG_T_Q8 ? 8u : (k->type == CFG_T_Q16 ? 16u : 0u);
        if (!parse_fixed(t, n, fb, &neg, &mag, &big)) {
            return "not a number";
        }
    }
    uint32_t v;
    if (is_signed(k)) {
        big = big || mag > (neg ? 0x80000000u : 0x7FFFFFFFu);
        v = neg ? 0u - mag : mag;
    } else {
        big = big || (neg && mag != 0u);
        v = mag;
    }
    if (big || (check && !raw_in_range(k, v))) {
        return "out of range";
    }
    *raw = v;
    return NULL;
}

/* Text value check for identity.model. */
static sb_err_t why_fail(uint8_t *why, uint8_t reason, sb_err_t rc)
{
    *why = reason;
    return rc;
}

/* Hex check for the blob: have bytes already there, n hex digits to add. */
static const char *check_hex(const char *t, size_t n, size_t have)
{
    if ((n % 2u) != 0u || have + n / 2u < 1u || have + n / 2u > FRAME_ANS_BODY_MAX) {
        return "blob must be 1..507 bytes of hex";
    }
    for (size_t i = 0; i < n; i++) {
        if (hexval(t[i]) < 0) {
            return "blob must be hex digits";
        }
    }
    return NULL;
}

static void put_hex(uint8_t *dst, const char *t, size_t n)
{
    for (size_t i = 0; i + 1u < n; i += 2u) {
        /* the digits were checked by check_hex */
        dst[i / 2u] = (uint8_t)(((unsigned)hexval(t[i]) << 4) | (unsigned)hexval(t[i + 1u]));
    }
}

static sb_err_t fail(const char **why, const char *reason, sb_err_t rc)
{
    *why = reason;
    return rc;
}

sb_err_t config_set_text(config_image_t *img, const char *name, const char *value,
                         const char **why)
{
    unsigned e = 0;
    int ki = lookup(name, str_len(name), &e);
    if (ki < 0) {
        return fail(why, "unknown key", SB_ERR_NOTFOUND);
    }
    const config_key_t *k = &k_keys[ki];
    size_t n = str_len(value);
    const char *bad;
    if (k->type == CFG_T_TEXT) {
        uint8_t tw = text_why(k, value, n);
        if (tw != CONFIG_WHY_NONE) {
            return fail(why, config_why_text(tw), SB_ERR_RANGE);
        }
        memset(img->s.model, 0, sizeof(img->s.model));
        memcpy(img->s.model, value, n);
        return SB_OK;
    }
    if (k->type == CFG_T_BLOB) {
        if ((bad = check_hex(value, n, 0)) != NULL) {
            return fail(why, bad, SB_ERR_RANGE);
        }
        put_hex(img->blob, value, n);
        settings_set_blob(&img->s, img->blob, (uint16_t)(n / 2u));
        return SB_OK;
    }
    uint32_t raw = 0;
    if ((bad = parse_value(k, value, n, &raw, true)) != NULL) {
        return fail(why, bad, SB_ERR_RANGE);
    }
    raw_set(&img->s, k, e, raw);
    return SB_OK;
}

/* ---- binary value access (the service link; the host does the text) ---- */

static int ki_by_id(uint16_t id)
{
    for (unsigned ki = 0; ki < KI_COUNT; ki++) {
        if (k_keys[ki].id == id) {
            return (int)ki;
        }
    }
    return -1;
}

const config_key_t *config_key_by_id(uint16_t id)
{
    int ki = ki_by_id(id);
    return ki >= 0 ? &k_keys[ki] : NULL;
}

bool config_view_item(const config_view_t *v, size_t idx, uint16_t *id, unsigned *elem)
{
    size_t pos = 0;
    for (unsigned ki = 0; ki < KI_COUNT; ki++) {
        unsigned n = used_count(v, ki);
        if (idx < pos + n) {
            *id = k_keys[ki].id;
            *elem = (unsigned)(idx - pos);
            return true;
        }
        pos += n;
    }
    return false;
}

sb_err_t config_view_value(const config_view_t *v, uint16_t id, unsigned elem, size_t off,
                           uint8_t *out, size_t cap, size_t *n, size_t *total)
{
    int ki = ki_by_id(id);
    if (ki < 0 || elem >= k_keys[ki].count) {
        return SB_ERR_NOTFOUND;
    }
    const config_key_t *k = &k_keys[ki];
    uint8_t num[4];
    const uint8_t *p = num;
    size_t len = sizeof(num);
    if (k->type == CFG_T_TEXT) {
        p = (const uint8_t *)vmodel(v);
        len = text_len(vmodel(v), 11u);
    } else if (k->type == CFG_T_BLOB) {
        uint16_t bl;
        p = vblob(v, &bl);
        len = p != NULL ? bl : 0u;
    } else {
        uint32_t raw = vget(v, (unsigned)ki, elem);
        for (unsigned i = 0; i < 4u; i++) {
            num[i] = (uint8_t)(raw >> (8u * i));
        }
    }
    *total = len;
    size_t start = off < len ? off : len;
    *n = SB_MIN(len - start, cap);
    if (*n > 0u) {
        memcpy(out, &p[start], *n);
    }
    return SB_OK;
}

sb_err_t config_stage_put(config_staging_t *st, uint16_t id, unsigned elem, const uint8_t *val,
                          size_t n, bool append, uint8_t *why)
{
    if (st->locked) {
        return why_fail(why, CONFIG_WHY_LOCKED, SB_ERR_STATE);
    }
    int ki = ki_by_id(id);
    if (ki < 0 || elem >= k_keys[ki].count) {
        return why_fail(why, CONFIG_WHY_UNKNOWN_KEY, SB_ERR_NOTFOUND);
    }
    const config_key_t *k = &k_keys[ki];
    if (append && k->type != CFG_T_BLOB) {
        return why_fail(why, CONFIG_WHY_APPEND, SB_ERR_RANGE);
    }
    if (k->type == CFG_T_TEXT) {
        uint8_t bad = text_why(k, (const char *)val, n);
        if (bad != CONFIG_WHY_NONE) {
            return why_fail(why, bad, SB_ERR_RANGE);
        }
        memset(st->model, 0, sizeof(st->model));
        memcpy(st->model, val, n);
        st->model_set = true;
        return SB_OK;
    }
    if (k->type == CFG_T_BLOB) {
        config_view_t v = config_view_staged(st);
        uint16_t have = 0;
        const uint8_t *cur = vblob(&v, &have);
        if (!append || cur == NULL) {
            have = 0;
        }
        if (have + n < 1u || have + n > FRAME_ANS_BODY_MAX) {
            return why_fail(why, CONFIG_WHY_BLOB_LEN, SB_ERR_RANGE);
        }
        if (have + n + (size_t)st->n * CONFIG_EDIT_BYTES > CONFIG_STAGE_BYTES) {
            return why_fail(why, CONFIG_WHY_FULL, SB_ERR_FULL);
        }
        if (have > 0u && cur != st->u.store) {
            memcpy(st->u.store, cur, have);
        }
        memcpy(&st->u.store[have], val, n);
        st->blob_len = (uint16_t)(have + n);
        st->blob_set = true;
        return SB_OK;
    }
    if (n != 4u) {
        return why_fail(why, CONFIG_WHY_NUMBER_LEN, SB_ERR_LENGTH);
    }
    uint32_t raw = sb_get_le32(val);
    if (!raw_in_range(k, raw)) {
        return why_fail(why, CONFIG_WHY_RANGE, SB_ERR_RANGE);
    }
    int i = edit_find(st, (unsigned)ki, elem);
    if (raw == raw_get(st->base, k, elem)) {
        if (i >= 0) { /* back to the base value: the last edit takes its place */
            st->n--;
            memmove(edit_mut(st, (unsigned)i), edit_at(st, st->n), CONFIG_EDIT_BYTES);
        }
        return SB_OK;
    }
    if (i < 0) {
        if (stage_blob_bytes(st) + ((size_t)st->n + 1u) * CONFIG_EDIT_BYTES > CONFIG_STAGE_BYTES) {
            return why_fail(why, CONFIG_WHY_FULL, SB_ERR_FULL);
        }
        i = st->n++;
        uint8_t *e = edit_mut(st, (unsigned)i);
        e[0] = (uint8_t)ki;
        e[1] = (uint8_t)elem;
    }
    edit_set_val(edit_mut(st, (unsigned)i), raw);
    return SB_OK;
}

/* ---- text <-> binary values (host tools) ---- */

const config_key_t *config_key_lookup(const char *name, unsigned *elem)
{
    int ki = lookup(name, str_len(name), elem);
    return ki >= 0 ? &k_keys[ki] : NULL;
}

void config_key_item_name(const config_key_t *k, unsigned elem, char *out, size_t cap)
{
    size_t o = 0;
    for (const char *p = config_key_name(k); *p != '\0' && o + 4u < cap; p++) {
        if (*p == '#') {
            if (elem >= 10u) {
                out[o++] = (char)('0' + elem / 10u);
            }
            out[o++] = (char)('0' + elem % 10u);
        } else {
            out[o++] = *p;
        }
    }
    out[o] = '\0';
}

sb_err_t config_value_to_text(const config_key_t *k, const uint8_t *val, size_t n, char *out,
                              size_t cap)
{
    if (k->type == CFG_T_BLOB || k->type == CFG_T_TEXT) {
        size_t need = k->type == CFG_T_BLOB ? 2u * n : n;
        if (need + 1u > cap) {
            return SB_ERR_LENGTH;
        }
        for (size_t i = 0; i < n; i++) {
            if (k->type == CFG_T_BLOB) {
                out[2u * i] = k_hex[val[i] >> 4];
                out[2u * i + 1u] = k_hex[val[i] & 15u];
            } else {
                out[i] = (char)val[i];
            }
        }
        out[need] = '\0';
        return SB_OK;
    }
    if (n != 4u || cap < CONFIG_TEXT_MAX) {
        return SB_ERR_LENGTH;
    }
    uint32_t raw = (uint32_t)val[0] | ((uint32_t)val[1] << 8) | ((uint32_t)val[2] << 16) |
                   ((uint32_t)val[3] << 24);
    unsigned fb = k->type == CFG_T_Q8 ? 8u : (k->type == CFG_T_Q16 ? 16u : 0u);
    (void)fmt_fixed(out, raw, is_signed(k), fb);
    return SB_OK;
}

sb_err_t config_value_from_text(const config_key_t *k, const char *text, uint8_t *out,
                                size_t cap, size_t *n, const char **why)
{
    size_t len = str_len(text);
    const char *bad;
    if (k->type == CFG_T_TEXT) {
        if (len > cap) {
            return fail(why, "text length out of range", SB_ERR_RANGE);
        }
        memcpy(out, text, len);
        *n = len;
        return SB_OK;
    }
    if (k->type == CFG_T_BLOB) {
        if ((bad = check_hex(text, len, 0)) != NULL || len / 2u > cap) {
            return fail(why, bad != NULL ? bad : "blob must be 1..507 bytes of hex", SB_ERR_RANGE);
        }
        put_hex(out, text, len);
        *n = len / 2u;
        return SB_OK;
    }
    uint32_t raw = 0;
    if (cap < 4u) {
        return fail(why, "no room", SB_ERR_LENGTH);
    }
    if ((bad = parse_value(k, text, len, &raw, false)) != NULL) {
        return fail(why, bad, SB_ERR_RANGE);
    }
    for (unsigned i = 0; i < 4u; i++) {
        out[i] = (uint8_t)(raw >> (8u * i));
    }
    *n = 4u;
    return SB_OK;
}

sb_err_t config_stage_set(config_staging_t *st, const char *name, const char *value,
                          bool append, const char **why)
{
    unsigned e = 0;
    const config_key_t *k = config_key_lookup(name, &e);
    if (k == NULL) {
        return fail(why, "unknown key", SB_ERR_NOTFOUND);
    }
    uint8_t val[FRAME_ANS_BODY_MAX];
    size_t n = 0;
    sb_err_t rc = config_value_from_text(k, value, val, sizeof(val), &n, why);
    if (rc != SB_OK) {
        return rc;
    }
    uint8_t code = CONFIG_WHY_NONE;
    rc = config_stage_put(st, k->id, e, val, n, append, &code);
    *why = rc == SB_OK ? NULL : config_why_text(code);
    return rc;
}
