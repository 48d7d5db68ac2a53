/* SPDX-License-Identifier: MIT */
/* Every row of tests/vectors/frames.tsv (LK-3):
 *  - core_to_base rows are deframed and decoded to the listed fields, or,
 *    when invalid, produce the listed error after the line goes idle;
 *  - base_to_core rows are encoded from their listed fields with our codecs
 *    and compared byte for byte;
 *  - rows with expect= are sent through the whole firmware (app + stub HAL)
 *    and the answer compared with the expected row.
 * A row that no check handles fails the test. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "hal_stub/hal_stub.h"
#include "msg_text.h"
#include "proto/frame.h"
#include "proto/msg.h"
#include "slambase/app.h"
#include "vectors_util.h"

static vec_row_t g_rows[VEC_MAX_ROWS];
static int g_n;
static bool g_handled[VEC_MAX_ROWS];

static int setup(void **state)
{
    (void)state;
    g_n = vec_load(SB_VECTORS, g_rows, VEC_MAX_ROWS);
    if (g_n <= 0) {
        fprintf(stderr, "cannot read %s\n", SB_VECTORS);
        return -1;
    }
    return 0;
}

static long long need_int(const vec_row_t *r, const char *key)
{
    long long v = 0;
    if (!vec_int(r, key, &v)) {
        fail_msg("row %s: field %s missing", r->id, key);
    }
    return v;
}

static int32_t s32_field(const vec_row_t *r, const char *key)
{
    return (int32_t)(uint32_t)need_int(r, key);
}

/* Deframes row bytes; returns the number of frames accepted and the last
 * error reported after 25 ms of idle. */
/* The first frame's bytes: frames are views into the deframer's storage,
 * which later bytes reuse. */
static uint8_t g_first_raw[FRAME_MAX_SIZE];

static void keep_first(frame_t *first, const frame_t *f)
{
    *first = *f;
    memcpy(g_first_raw, f->raw, f->raw_len);
    first->raw = g_first_raw;
}

static int deframe(const vec_row_t *r, frame_t *first, uint16_t *err)
{
    static frame_rx_t rx;
    static uint8_t rx_buf[FRAME_RX_BUF_SIZE];
    frame_rx_init(&rx, rx_buf, sizeof(rx_buf), 20u);
    size_t off = 0;
    int frames = 0;
    uint32_t now = 1000u;
    while (off < r->len) {
        off += frame_rx_feed(&rx, &r->bytes[off], r->len - off, now);
        const frame_t *f;
        while ((f = frame_rx_peek(&rx)) != NULL) {
            if (frames == 0 && first != NULL) {
                keep_first(first, f);
            }
            frames++;
            frame_rx_pop(&rx);
        }
    }
    now += 25u;
    frame_rx_poll(&rx, now);
    const frame_t *f;
    while ((f = frame_rx_peek(&rx)) != NULL) {
        if (frames == 0 && first != NULL) {
            keep_first(first, f);
        }
        frames++;
        frame_rx_pop(&rx);
    }
    *err = frame_rx_take_error(&rx, now);
    return frames;
}

static uint16_t row_error_code(const vec_row_t *r)
{
    return (uint16_t)need_int(r, "error_code");
}

/* ---- core_to_base ---- */

static void check_request_fields(const vec_row_t *r, const frame_t *f)
{
    char buf[64];
    const char *form = vec_field(r, "frame", buf, sizeof(buf));
    assert_non_null(form);
    assert_int_equal(f->flag, strcmp(form, "long") == 0 ? FRAME_FLAG_LONG : FRAME_FLAG_SHORT);
    assert_int_equal(f->len, need_int(r, "len"));
    assert_int_equal(f->raw[f->raw_len - 1u], need_int(r, "chk"));
    long long cmd = 0;
    if (vec_int(r, "cmd", &cmd)) {
        assert_int_equal(f->cmd, cmd);
    }
    const uint8_t *pl = frame_payload(f);
    size_t pn = frame_payload_len(f);
    long long plen = 0;
    if (vec_int(r, "payload_len", &plen)) {
        assert_int_equal(pn, plen);
    }
    long long sub = 0;
    if (!vec_int(r, "sub", &sub)) {
        long long al = 0;
        if (vec_int(r, "arg_len", &al)) {
            assert_int_equal(pn, al); /* outer command without sub (X_OUTER_*, X_F8_NOSUB) */
        }
        return;
    }
    assert_true(pn >= 1u);
    assert_int_equal(pl[0], sub);
    const uint8_t *args = &pl[1];
    size_t nargs = pn - 1u;
    assert_int_equal(nargs, need_int(r, "arg_len"));
    const char *name = vec_field(r, "sub_name", buf, sizeof(buf));
    if (name != NULL && strcmp(name, "unknown") != 0) {
        assert_string_equal(msg_sub_name((uint8_t)sub), name);
        uint8_t min_args = 0;
        bool found = msg_sub_lookup((uint8_t)sub, &min_args);
        assert_int_equal(found, msg_sub_known((uint8_t)sub));
        assert_int_equal(min_args, msg_sub_min_args((uint8_t)sub));
    }
    long long v = 0;
    switch ((uint8_t)sub) {
    case MSG_SUB_CONNECT_BASE: {
        msg_connect_req_t m;
        bool ok = msg_connect_req_decode(args, nargs, &m);
        if (vec_int(r, "protocol_version", &v)) {
            assert_true(ok);
            assert_int_equal(m.protocol_version, v);
        } else {
            assert_false(ok);
        }
        break;
    }
    case MSG_SUB_SET_V_AND_GET_DEADRECKON: {
        msg_setv_req_t m;
        bool ok = msg_setv_req_decode(args, nargs, &m);
        if (vec_has(r, "vx_q16")) {
            assert_true(ok);
            assert_int_equal(m.vx_m_s_q16, s32_field(r, "vx_q16"));
            assert_int_equal(m.vy_m_s_q16, s32_field(r, "vy_q16"));
            assert_int_equal(m.w_rad_s_q16, s32_field(r, "w_q16"));
        } else {
            assert_false(ok);
        }
        break;
    }
    case MSG_SUB_SET_BASE_MOTOR: {
        msg_set_motor_req_t m;
        bool ok = msg_set_motor_req_decode(args, nargs, &m);
        if (vec_has(r, "left_mm_s")) {
            assert_true(ok);
            assert_int_equal(m.left_mm_s, need_int(r, "left_mm_s"));
            assert_int_equal(m.right_mm_s, need_int(r, "right_mm_s"));
            assert_int_equal(m.reserved[0], need_int(r, "speed2_mm_s"));
            assert_int_equal(m.reserved[1], need_int(r, "speed3_mm_s"));
        } else {
            assert_false(ok);
        }
        break;
    }
    case MSG_SUB_SEND_EVENT: {
        msg_event_req_t m;
        bool ok = msg_event_req_decode(args, nargs, &m);
        if (vec_int(r, "event", &v)) {
            assert_true(ok);
            assert_int_equal(m.code, v);
            const char *en = vec_field(r, "event_name", buf, sizeof(buf));
            if (en != NULL && strcmp(en, "unknown") != 0) {
                assert_string_equal(msg_event_name(m.code), en);
            } else {
                assert_null(msg_event_name(m.code));
            }
        } else {
            assert_false(ok);
        }
        break;
    }
    case MSG_SUB_GET_AUTO_HOME_DATA: {
        msg_autohome_req_t m;
        assert_true(msg_autohome_req_decode(args, nargs, &m));
        assert_int_equal(m.data_type, need_int(r, "data_type"));
        break;
    }
    case MSG_SUB_HEALTH_MGMT: {
        msg_health_req_t m;
        bool ok = msg_health_req_decode(args, nargs, &m);
        if (!vec_int(r, "health_sub", &v)) {
            assert_false(ok); /* X_HEALTH_NOSUB */
            break;
        }
        assert_int_equal(m.sub, v);
        if (vec_int(r, "error_id", &v)) {
            assert_true(ok);
            assert_int_equal(m.error_id, v);
        } else if (vec_int(r, "error_code", &v)) {
            assert_true(ok);
            assert_int_equal(m.error_code, (uint32_t)v);
        } else if (m.sub == MSG_HEALTH_GET_ERROR || m.sub == MSG_HEALTH_CLR_ERROR) {
            assert_false(ok); /* X_GETERR_NOID */
        } else {
            assert_true(ok);
        }
        break;
    }
    default:
        break;
    }
}

static void test_LK_3_core_to_base_rows_decode(void **state)
{
    (void)state;
    int checked = 0;
    for (int i = 0; i < g_n; i++) {
        const vec_row_t *r = &g_rows[i];
        if (strcmp(r->direction, "core_to_base") != 0) {
            continue;
        }
        frame_t f;
        uint16_t err = 0;
        char buf[64];
        const char *valid = vec_field(r, "valid", buf, sizeof(buf));
        int frames = deframe(r, &f, &err);
        if (valid != NULL && strcmp(valid, "false") == 0) {
            const char *exp = vec_field(r, "expect", buf, sizeof(buf));
            assert_non_null(exp);
            if (strncmp(exp, "ERR_", 4) == 0) {
                const vec_row_t *er = vec_find(g_rows, g_n, exp);
                assert_non_null(er);
                assert_int_equal(frames, 0);
                assert_int_equal(err, row_error_code(er));
            } else {
                /* X_NOISE_THEN_REQ: the request inside is found, no error. */
                assert_int_equal(frames, 1);
                assert_int_equal(err, 0);
                assert_int_equal(f.cmd, FRAME_CMD_CTRL_BUS);
            }
        } else {
            if (frames != 1 || err != 0) {
                fail_msg("row %s: %d frames, error 0x%04X", r->id, frames, err);
            }
            check_request_fields(r, &f);
        }
        g_handled[i] = true;
        checked++;
    }
    assert_true(checked > 50);
}

/* ---- base_to_core ---- */

static void parse_text(const vec_row_t *r, const char *key, char *out, size_t cap)
{
    char buf[128];
    memset(out, 0, cap);
    const char *v = vec_field(r, key, buf, sizeof(buf));
    assert_non_null(v);
    snprintf(out, cap, "%s", v);
}

static void parse_serial(const vec_row_t *r, uint32_t serial[3])
{
    char buf[128];
    const char *v = vec_field(r, "serial", buf, sizeof(buf));
    assert_non_null(v);
    assert_int_equal(sscanf(v, "%8x/%8x/%8x", &serial[0], &serial[1], &serial[2]), 3);
}

static msg_pose_t pose_from(const vec_row_t *r, const char *key)
{
    char buf[128];
    const char *v = vec_field(r, key, buf, sizeof(buf));
    assert_non_null(v);
    int x = 0, y = 0, z = 0, a = 0;
    assert_int_equal(sscanf(v, "%d,%d,%d,%d", &x, &y, &z, &a), 4);
    msg_pose_t p = {x * 256, y * 256, z * 256, (uint32_t)a * 256u};
    return p;
}

/* Encodes the row's answer from its fields; returns the frame size. */
static size_t encode_answer_from_fields(const vec_row_t *r, uint8_t *out, size_t cap)
{
    long long status = need_int(r, "status");
    cur_w_t w = cur_w_init(&out[4], FRAME_ANS_BODY_MAX);
    long long v = 0;
    long long body_len = need_int(r, "body_len");
    if (status == FRAME_CMD_ANS_RXERR) {
        return frame_encode_error(out, cap, row_error_code(r));
    }
    if (vec_has(r, "battery_pct")) {
        msg_status_ans_t m = {(uint8_t)need_int(r, "battery_pct"),
                              (uint8_t)need_int(r, "power_status")};
        assert_true(msg_status_ans_encode(&w, &m));
    } else if (vec_has(r, "model")) {
        msg_connect_ans_t m;
        memset(&m, 0, sizeof(m));
        parse_text(r, "model", m.model, sizeof(m.model));
        m.fw_version = (uint16_t)need_int(r, "fw_version");
        m.hw_version = (uint16_t)need_int(r, "hw_version");
        parse_serial(r, m.serial);
        bool legacy = body_len == MSG_CONNECT_ANS_LEGACY_LEN;
        if (!legacy) {
            parse_text(r, "fw_suffix", m.fw_suffix, sizeof(m.fw_suffix));
        }
        assert_true(msg_connect_ans_encode(&w, &m, legacy));
    } else if (vec_has(r, "dx_q16")) {
        msg_dr_ans_t m = {s32_field(r, "dx_q16"), s32_field(r, "dy_q16"),
                          s32_field(r, "dtheta_q16"), (uint8_t)need_int(r, "motor_status"), 0};
        bool legacy = body_len == MSG_DR_ANS_LEGACY_LEN;
        if (!legacy) {
            m.timestamp_ms = (uint32_t)need_int(r, "timestamp_ms");
        }
        assert_true(msg_dr_ans_encode(&w, &m, legacy));
    } else if (vec_has(r, "bitmap")) {
        msg_bumper_ans_t m = {(uint32_t)need_int(r, "bitmap")};
        assert_true(msg_bumper_ans_encode(&w, &m));
    } else if (vec_has(r, "health_flag")) {
        msg_health_ans_t m = {(uint8_t)need_int(r, "health_flag"),
                              (uint8_t)need_int(r, "error_count")};
        assert_true(msg_health_ans_encode(&w, &m));
    } else if (vec_has(r, "error_code")) {
        msg_error_ans_t m;
        memset(&m, 0, sizeof(m));
        m.error_code = (uint32_t)need_int(r, "error_code");
        parse_text(r, "msg", m.message, sizeof(m.message));
        assert_true(msg_error_ans_encode(&w, &m));
    } else if (vec_has(r, "beacon_count")) {
        msg_autohome_ans_t m;
        memset(&m, 0, sizeof(m));
        m.beacon_count = (uint8_t)need_int(r, "beacon_count");
        m.probe_count = (uint8_t)need_int(r, "probe_count");
        m.probes[0] = (uint8_t)need_int(r, "probe_left");
        m.probes[1] = (uint8_t)need_int(r, "probe_main");
        m.probes[2] = (uint8_t)need_int(r, "probe_right");
        assert_true(msg_autohome_ans_encode(&w, &m));
    } else if (vec_has(r, "base_cmd")) {
        msg_poll_ans_t m;
        memset(&m, 0, sizeof(m));
        m.present = true;
        m.code = (uint8_t)need_int(r, "base_cmd");
        if (vec_int(r, "filler", &v)) {
            m.data[0] = (uint8_t)v;
            m.data_len = 1;
        } else {
            msg_anchor_report_t a;
            memset(&a, 0, sizeof(a));
            a.anchor_type = (uint8_t)need_int(r, "anchor_type");
            a.bearing_valid = need_int(r, "bearing_valid") != 0;
            a.count = (uint8_t)need_int(r, "anchor_count");
            char key[32];
            char buf[64];
            for (unsigned i = 0; i < a.count; i++) {
                snprintf(key, sizeof(key), "a%u_id", i);
                a.anchors[i].id = (uint16_t)need_int(r, key);
                snprintf(key, sizeof(key), "a%u_range_mm", i);
                a.anchors[i].range_mm_q8 =
                    (uint32_t)(strtod(vec_field(r, key, buf, sizeof(buf)), NULL) * 256.0 + 0.5);
                snprintf(key, sizeof(key), "a%u_bearing_deg", i);
                double b = strtod(vec_field(r, key, buf, sizeof(buf)), NULL) * 256.0;
                a.anchors[i].bearing_deg_q8 = (int32_t)(b < 0 ? b - 0.5 : b + 0.5);
                snprintf(key, sizeof(key), "a%u_quality", i);
                a.anchors[i].quality_pct = (uint8_t)need_int(r, key);
            }
            m.data_len = (uint8_t)msg_anchor_report_encode(m.data, sizeof(m.data), &a);
            assert_true(m.data_len > 0);
            assert_int_equal(m.data[0], need_int(r, "flag"));
        }
        assert_true(msg_poll_ans_encode(&w, &m));
    } else if (vec_has(r, "left_cum_mm")) {
        msg_motor_data_ans_t m = {(int32_t)need_int(r, "left_cum_mm"),
                                  (int32_t)need_int(r, "right_cum_mm"),
                                  (uint8_t)need_int(r, "motor_status")};
        assert_true(msg_motor_data_ans_encode(&w, &m));
    } else if (vec_has(r, "s0_mm")) {
        msg_sensor_data_ans_t m;
        memset(&m, 0, sizeof(m)); /* others=0 */
        char key[16];
        char buf[64];
        for (unsigned k = 0; k < MSG_RANGE_SENSORS; k++) {
            snprintf(key, sizeof(key), "s%u_mm", k);
            if (vec_field(r, key, buf, sizeof(buf)) != NULL) {
                m.range_mm_q16[k] = (uint32_t)(strtod(buf, NULL) * 65536.0 + 0.5);
            }
        }
        assert_true(msg_sensor_data_ans_encode(&w, &m));
    } else if (vec_has(r, "radius_mm")) {
        msg_base_conf_ans_t m;
        memset(&m, 0, sizeof(m));
        m.base_type = (uint8_t)need_int(r, "base_type");
        m.radius_mm_q8 = (uint32_t)need_int(r, "radius_mm") * 256u;
        m.motor_type = (uint8_t)need_int(r, "motor_type");
        m.sensor_num = (uint8_t)need_int(r, "sensor_num");
        m.bumper_num = (uint8_t)need_int(r, "bumper_num");
        char key[48];
        for (unsigned k = 0; k < m.sensor_num; k++) {
            snprintf(key, sizeof(key), "sensor%u_xyz_mm_angle_deg", k);
            m.sensors[k] = pose_from(r, key);
        }
        for (unsigned k = 0; k < m.bumper_num; k++) {
            snprintf(key, sizeof(key), "bumper%u_xyz_mm_angle_deg", k);
            m.bumpers[k] = pose_from(r, key);
        }
        assert_true(msg_base_conf_ans_encode(&w, &m));
    } else {
        assert_int_equal(body_len, 0); /* E11 */
    }
    assert_true(w.ok);
    assert_int_equal(w.used, body_len);
    return frame_finish_answer(out, cap, (uint8_t)status, w.used);
}

static void test_LK_3_base_to_core_rows_encode_byte_exact(void **state)
{
    (void)state;
    int checked = 0;
    for (int i = 0; i < g_n; i++) {
        const vec_row_t *r = &g_rows[i];
        if (strcmp(r->direction, "base_to_core") != 0) {
            continue;
        }
        uint8_t out[FRAME_MAX_SIZE];
        size_t n;
        char buf[64];
        if (vec_has(r, "cmd_name")) {
            /* Echo rows: the request re-encoded from its own payload. */
            const char *form = vec_field(r, "frame", buf, sizeof(buf));
            assert_non_null(form);
            bool is_long = strcmp(form, "long") == 0;
            size_t hdr = is_long ? 4u : 3u;
            n = frame_encode(out, sizeof(out), is_long, (uint8_t)need_int(r, "cmd"),
                             &r->bytes[hdr], (size_t)need_int(r, "payload_len"));
        } else {
            n = encode_answer_from_fields(r, out, sizeof(out));
        }
        if (n != r->len || memcmp(out, r->bytes, n) != 0) {
            fail_msg("row %s: encoding differs (got %zu bytes, want %zu)", r->id, n, r->len);
        }
        assert_int_equal(out[n - 1u], need_int(r, "chk"));
        g_handled[i] = true;
        checked++;
    }
    assert_true(checked > 30);
}

/* ---- through the whole firmware ---- */

static app_t g_app;

static void fw_start(void)
{
    static settings_t d;
    settings_defaults(&d);
    hal_stub_reset();
    hal_stub_time_set(5000u);
    app_init(&g_app, &d, 100u);
}

static size_t fw_exchange(const uint8_t *req, size_t n, uint8_t *out, size_t cap)
{
    size_t off = 0;
    while (off < n) {
        off += hal_stub_rx_inject(&req[off], n - off);
        for (int k = 0; k < 8; k++) {
            app_step(&g_app);
        }
    }
    for (int ms = 0; ms < 30; ms++) {
        hal_stub_time_advance(1u);
        for (int k = 0; k < 4; k++) {
            app_step(&g_app);
        }
    }
    return hal_stub_tx_drain(out, cap);
}

/* Lets the control task run for ms milliseconds. */
static void fw_run_ms(uint32_t ms)
{
    for (uint32_t t = 0; t < ms; t++) {
        hal_stub_time_advance(1u);
        app_step(&g_app);
    }
}

static void test_LK_3_expect_rows_through_firmware(void **state)
{
    (void)state;
    static const uint8_t status_req[] = {0x50, 0x02, 0x00, 0xF8, 0x30, 0x9A};
    int checked = 0;
    for (int i = 0; i < g_n; i++) {
        const vec_row_t *r = &g_rows[i];
        char exp[64];
        if (strcmp(r->direction, "core_to_base") != 0 ||
            vec_field(r, "expect", exp, sizeof(exp)) == NULL) {
            continue;
        }
        fw_start();
        uint8_t out[2048];
        size_t n = fw_exchange(r->bytes, r->len, out, sizeof(out));
        if (strcmp(exp, "verbatim_echo") == 0) {
            assert_int_equal(n, r->len);
            assert_memory_equal(out, r->bytes, n);
        } else if (strcmp(exp, "GET_BASE_STATUS_answer_only") == 0) {
            assert_int_equal(n, 7u); /* one long ANS frame with a 2-byte body */
            assert_int_equal(out[0], FRAME_FLAG_LONG);
            assert_int_equal(out[3], FRAME_CMD_ANS);
        } else if (strcmp(exp, "E6") == 0) {
            /* Our identity differs from the reference's; layout is E6's. */
            const vec_row_t *er = vec_find(g_rows, g_n, exp);
            assert_non_null(er);
            assert_int_equal(n, er->len);
            assert_memory_equal(out, er->bytes, 4); /* 50 28 00 02 */
        } else {
            const vec_row_t *er = vec_find(g_rows, g_n, exp);
            assert_non_null(er);
            if (n != er->len || memcmp(out, er->bytes, n) != 0) {
                fail_msg("row %s: answer differs from %s (%zu bytes)", r->id, exp, n);
            }
        }
        /* The next valid request is answered. */
        n = fw_exchange(status_req, sizeof(status_req), out, sizeof(out));
        assert_int_equal(n, 7u);
        assert_int_equal(out[3], FRAME_CMD_ANS);
        checked++;
    }
    assert_true(checked >= 30);
}

/* Rows whose full answer our default firmware produces byte for byte when
 * the stub supplies the described state. */
static void test_known_answers_through_firmware(void **state)
{
    (void)state;
    uint8_t out[2048];
    size_t n;
    const vec_row_t *req;
    const vec_row_t *ans;

    /* E1 -> E3: 87 %, charging + on dock. */
    fw_start();
    hal_power_t p = {true, 15000u, 0, 87u, false, true, true, true};
    hal_stub_power_set(&p);
    fw_run_ms(2100u); /* PW-8: CHARGING after 2 s, ON_DOCK after 200 ms */
    req = vec_find(g_rows, g_n, "E1");
    ans = vec_find(g_rows, g_n, "E3");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n);
    /* E2 (short form) gets the same answer. */
    req = vec_find(g_rows, g_n, "E2");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n);

    /* E29a / S20 -> E-CONF with the default configuration. */
    const char *conf_reqs[] = {"E29a", "S20"};
    for (size_t k = 0; k < 2u; k++) {
        req = vec_find(g_rows, g_n, conf_reqs[k]);
        ans = vec_find(g_rows, g_n, "E-CONF");
        n = fw_exchange(req->bytes, req->len, out, sizeof(out));
        assert_int_equal(n, ans->len);
        assert_memory_equal(out, ans->bytes, n);
    }

    /* E16 / S33 -> V_BUMP_IDLE; with bumper 0 and cliff 3 -> V_BUMP_HIT. */
    req = vec_find(g_rows, g_n, "S33");
    ans = vec_find(g_rows, g_n, "V_BUMP_IDLE");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n);
    hal_stub_inputs_set((1u << 0) | (1u << 3));
    fw_run_ms(20u);
    req = vec_find(g_rows, g_n, "E16");
    ans = vec_find(g_rows, g_n, "V_BUMP_HIT");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n);
    hal_stub_inputs_set(0);

    /* E19 / S90_01 -> V_HEALTH_OK on a healthy base (battery above 30 %). */
    const char *health_reqs[] = {"E19", "S90_01"};
    for (size_t k = 0; k < 2u; k++) {
        req = vec_find(g_rows, g_n, health_reqs[k]);
        ans = vec_find(g_rows, g_n, "V_HEALTH_OK");
        n = fw_exchange(req->bytes, req->len, out, sizeof(out));
        assert_int_equal(n, ans->len);
        assert_memory_equal(out, ans->bytes, n);
    }

    /* E24 -> E25 with the probes of the row. */
    hal_stub_dock_ir_set(0, 0x02);
    hal_stub_dock_ir_set(1, 0x03);
    hal_stub_dock_ir_set(2, 0x00);
    fw_run_ms(20u);
    req = vec_find(g_rows, g_n, "E24");
    ans = vec_find(g_rows, g_n, "E25");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n);

    /* E26 / S50 -> E11 when nothing is queued; E27 once GO_HOME is posted. */
    req = vec_find(g_rows, g_n, "S50");
    ans = vec_find(g_rows, g_n, "E11");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n);
    assert_int_equal(bq_post(&g_app.core.bq, MSG_BASECMD_GO_HOME, NULL, 0, hal_time_ms()), SB_OK);
    req = vec_find(g_rows, g_n, "E26");
    ans = vec_find(g_rows, g_n, "E27");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n);
    /* E29e / S5F acknowledge it: E11, then the queue is empty again. */
    req = vec_find(g_rows, g_n, "S5F");
    ans = vec_find(g_rows, g_n, "E11");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_memory_equal(out, ans->bytes, n);
    assert_int_equal(bq_count(&g_app.core.bq), 0);

    /* E28 -> E11. E29b / S21 -> the default blob. E29c/E29d/S31/S32 full size. */
    req = vec_find(g_rows, g_n, "E28");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_memory_equal(out, ans->bytes, n);
    const char *blob_reqs[] = {"E29b", "S21"};
    for (size_t k = 0; k < 2u; k++) {
        req = vec_find(g_rows, g_n, blob_reqs[k]);
        n = fw_exchange(req->bytes, req->len, out, sizeof(out));
        assert_int_equal(n, settings_default_blob_len + FRAME_ANS_OVERHEAD);
        assert_memory_equal(&out[4], settings_default_blob, settings_default_blob_len);
    }
    const char *motor_reqs[] = {"E29c", "S31"};
    for (size_t k = 0; k < 2u; k++) {
        req = vec_find(g_rows, g_n, motor_reqs[k]);
        n = fw_exchange(req->bytes, req->len, out, sizeof(out));
        assert_int_equal(n, MSG_MOTOR_DATA_ANS_LEN + FRAME_ANS_OVERHEAD);
    }
    const char *sensor_reqs[] = {"E29d", "S32"};
    for (size_t k = 0; k < 2u; k++) {
        req = vec_find(g_rows, g_n, sensor_reqs[k]);
        n = fw_exchange(req->bytes, req->len, out, sizeof(out));
        assert_int_equal(n, MSG_SENSOR_DATA_ANS_LEN + FRAME_ANS_OVERHEAD);
    }
    /* E4 -> 39-byte CONNECT answer; E7/V_SETV_* -> 17-byte answers; E10 -> E11. */
    req = vec_find(g_rows, g_n, "E4");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, MSG_CONNECT_ANS_LEN + FRAME_ANS_OVERHEAD);
    const char *setv_reqs[] = {"E7", "V_SETV_REV", "V_SETV_STOP"};
    for (size_t k = 0; k < 3u; k++) {
        req = vec_find(g_rows, g_n, setv_reqs[k]);
        n = fw_exchange(req->bytes, req->len, out, sizeof(out));
        assert_int_equal(n, MSG_DR_ANS_LEN + FRAME_ANS_OVERHEAD);
    }
    req = vec_find(g_rows, g_n, "E10");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_memory_equal(out, ans->bytes, n);
    /* E15a -> E15b; S_SYNC -> S_SYNC_ECHO. */
    req = vec_find(g_rows, g_n, "E15a");
    ans = vec_find(g_rows, g_n, "E15b");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n);
    req = vec_find(g_rows, g_n, "S_SYNC");
    ans = vec_find(g_rows, g_n, "S_SYNC_ECHO");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n);
}

/* E5 / V_DR_LEGACY0: compat.legacy_lengths gives the 28/13-byte layouts. */
static void test_legacy_lengths_option(void **state)
{
    (void)state;
    static settings_t s;
    settings_defaults(&s);
    s.legacy_lengths = true;
    hal_stub_reset();
    hal_stub_time_set(5000u);
    app_init(&g_app, &s, 100u);
    uint8_t out[256];
    const vec_row_t *req = vec_find(g_rows, g_n, "E4");
    size_t n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    assert_int_equal(n, MSG_CONNECT_ANS_LEGACY_LEN + FRAME_ANS_OVERHEAD);
    assert_memory_equal(out, vec_find(g_rows, g_n, "E5")->bytes, 4); /* 50 1D 00 02 */
    req = vec_find(g_rows, g_n, "V_SETV_STOP");
    n = fw_exchange(req->bytes, req->len, out, sizeof(out));
    const vec_row_t *ans = vec_find(g_rows, g_n, "V_DR_LEGACY0");
    assert_int_equal(n, ans->len);
    assert_memory_equal(out, ans->bytes, n); /* no motion: all zero */
}

static void test_every_row_handled(void **state)
{
    (void)state;
    for (int i = 0; i < g_n; i++) {
        if (!g_handled[i]) {
            fail_msg("row %s was not checked", g_rows[i].id);
        }
    }
}

/* protocol.md §11 table: codes and minimum argument lengths, by hand. */
static void test_sub_lookup_table(void **state)
{
    (void)state;
    static const uint8_t known[][2] = {{0x10u, 1u}, {0x20u, 0u}, {0x21u, 0u}, {0x34u, 1u},
                                       {0x40u, 16u}, {0x41u, 12u}, {0x5Fu, 0u}, {0x90u, 1u}};
    for (size_t i = 0; i < sizeof(known) / sizeof(known[0]); i++) {
        uint8_t min_args = 0xEEu;
        assert_true(msg_sub_lookup(known[i][0], &min_args));
        assert_int_equal(min_args, known[i][1]);
    }
    static const uint8_t unknown[] = {0x00u, 0x11u, 0x42u, 0xA0u, 0xFFu};
    for (size_t i = 0; i < sizeof(unknown); i++) {
        uint8_t min_args = 0xEEu;
        assert_false(msg_sub_lookup(unknown[i], &min_args));
        assert_int_equal(min_args, 0xEEu);
    }
    /* names stay with the codes after the tables were split */
    assert_string_equal(msg_sub_name(0x41u), "SET_V_AND_GET_DEADRECKON");
    assert_string_equal(msg_sub_name(0xA0u), "USER_DEFINED_MESSAGE");
    assert_null(msg_sub_name(0x42u));
    assert_string_equal(msg_basecmd_name(0xB0u), "GET_AUXILIARY_ANCHOR");
    assert_true(msg_basecmd_known(0xAFu));
    assert_false(msg_basecmd_known(0xA5u));
    uint8_t code = 0;
    assert_true(msg_basecmd_from_name("GO_HOME", &code));
    assert_int_equal(code, 0xA4u);
    assert_true(msg_event_from_name("END_VACUUM", &code));
    assert_int_equal(code, 0x83u);
    assert_false(msg_event_from_name("GO_HOME", &code));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sub_lookup_table),
        cmocka_unit_test(test_LK_3_core_to_base_rows_decode),
        cmocka_unit_test(test_LK_3_base_to_core_rows_encode_byte_exact),
        cmocka_unit_test(test_LK_3_expect_rows_through_firmware),
        cmocka_unit_test(test_known_answers_through_firmware),
        cmocka_unit_test(test_legacy_lengths_option),
        cmocka_unit_test(test_every_row_handled),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
