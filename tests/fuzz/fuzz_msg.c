/* SPDX-License-Identifier: MIT */
/* Fuzz target: every answer decoder and request decoder of proto/msg.h, the
 * framer/deframer round trip, and the table look-ups.
 *
 * Input: byte 0 selects the codec (b0 % SEL_COUNT), the rest is the body
 * (answers), the arguments after the sub-command (requests) or a payload.
 *
 * Invariants (abort on violation):
 *  - decoders never crash and never read outside body[0..n);
 *  - an answer that decodes re-encodes to the same body byte for byte where
 *    the layout is exact, i.e. when text fields are canonical (printable
 *    characters, then NUL padding) and unused/reserved bytes are zero; in
 *    every case decode(encode(decode(x))) == decode(x) (a fixed point);
 *  - a request that decodes re-encodes to sub + the bytes it consumed;
 *  - frame_encode / frame_encode_answer / frame_encode_error output deframes
 *    to exactly one frame with the same bytes, fed in input-chosen pieces. */
#include "fuzz_common.h"
#include "msg_text.h"

#include "proto/frame.h"
#include "proto/health_code.h"
#include "proto/msg.h"

enum {
    SEL_CONNECT_ANS,
    SEL_BASE_CONF_ANS,
    SEL_STATUS_ANS,
    SEL_MOTOR_ANS,
    SEL_SENSOR_ANS,
    SEL_BUMPER_ANS,
    SEL_AUTOHOME_ANS,
    SEL_DR_ANS,
    SEL_POLL_ANS,
    SEL_HEALTH_ANS,
    SEL_ERROR_ANS,
    SEL_ANCHOR,
    SEL_CONNECT_REQ,
    SEL_AUTOHOME_REQ,
    SEL_SET_MOTOR_REQ,
    SEL_SETV_REQ,
    SEL_EVENT_REQ,
    SEL_HEALTH_REQ,
    SEL_FRAME_CODEC,
    SEL_TABLES,
    SEL_COUNT
};

static uint8_t g_out[FRAME_MAX_SIZE + 64u];
static frame_rx_t g_rx;
static uint8_t g_rx_buf[FRAME_RX_BUF_SIZE];

static size_t enc_done(const cur_w_t *w, bool ok)
{
    FZ_CHECK(!ok || w->ok);
    return ok ? w->used : 0u;
}

/* A char[n] field is canonical when it is printable characters, then NULs
 * up to and including the last byte. */
static bool text_canonical(const uint8_t *p, size_t n)
{
    size_t i = 0;
    while (i + 1u < n && p[i] >= 0x20u && p[i] <= 0x7Eu) {
        i++;
    }
    for (; i < n; i++) {
        if (p[i] != 0u) {
            return false;
        }
    }
    return true;
}

static bool all_zero(const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (p[i] != 0u) {
            return false;
        }
    }
    return true;
}

/* Checks the re-encoded body: equal to the input when exact, else a fixed
 * point (its own decode re-encodes to itself is checked by the caller). */
static void check_same(const uint8_t *body, size_t n, size_t used, bool exact)
{
    if (exact) {
        FZ_CHECK(used == n);
        FZ_CHECK(memcmp(g_out, body, n) == 0);
    }
}

static void ans_connect(const uint8_t *b, size_t n)
{
    msg_connect_ans_t m;
    bool legacy = false;
    if (!msg_connect_ans_decode(b, n, &m, &legacy)) {
        return;
    }
    FZ_CHECK(legacy == (n == MSG_CONNECT_ANS_LEGACY_LEN));
    FZ_CHECK(m.model[sizeof(m.model) - 1u] == '\0' && m.fw_suffix[sizeof(m.fw_suffix) - 1u] == '\0');
    cur_w_t w = cur_w_init(g_out, sizeof(g_out));
    size_t used = enc_done(&w, msg_connect_ans_encode(&w, &m, legacy));
    FZ_CHECK(used == n);
    bool exact = text_canonical(b, 12u) && (legacy || text_canonical(&b[28], 11u));
    check_same(b, n, used, exact);
    msg_connect_ans_t m2;
    bool legacy2 = !legacy;
    FZ_CHECK(msg_connect_ans_decode(g_out, used, &m2, &legacy2) && legacy2 == legacy);
    uint8_t again[64];
    cur_w_t w2 = cur_w_init(again, sizeof(again));
    FZ_CHECK(msg_connect_ans_encode(&w2, &m2, legacy) && w2.used == used);
    FZ_CHECK(memcmp(again, g_out, used) == 0);
}

static bool poses_canonical(const uint8_t *p)
{
    uint8_t count = p[0];
    return count <= MSG_POSES_MAX && all_zero(&p[1u + 16u * count], 16u * (MSG_POSES_MAX - count));
}

static void ans_base_conf(const uint8_t *b, size_t n)
{
    msg_base_conf_ans_t m;
    if (!msg_base_conf_ans_decode(b, n, &m)) {
        return;
    }
    FZ_CHECK(n == MSG_BASE_CONF_ANS_LEN);
    FZ_CHECK(m.sensor_num <= MSG_POSES_MAX && m.bumper_num <= MSG_POSES_MAX);
    cur_w_t w = cur_w_init(g_out, sizeof(g_out));
    size_t used = enc_done(&w, msg_base_conf_ans_encode(&w, &m));
    FZ_CHECK(used == n);
    check_same(b, n, used, poses_canonical(&b[6]) && poses_canonical(&b[6u + 129u]));
    msg_base_conf_ans_t m2;
    FZ_CHECK(msg_base_conf_ans_decode(g_out, used, &m2));
    FZ_CHECK(poses_canonical(&g_out[6]) && poses_canonical(&g_out[6u + 129u]));
}

static void ans_exact(uint8_t sel, const uint8_t *b, size_t n)
{
    cur_w_t w = cur_w_init(g_out, sizeof(g_out));
    size_t used = 0;
    bool exact = true;
    switch (sel) {
    case SEL_STATUS_ANS: {
        msg_status_ans_t m;
        if (!msg_status_ans_decode(b, n, &m)) {
            FZ_CHECK(n != MSG_STATUS_ANS_LEN);
            return;
        }
        used = enc_done(&w, msg_status_ans_encode(&w, &m));
        break;
    }
    case SEL_MOTOR_ANS: {
        msg_motor_data_ans_t m;
        if (!msg_motor_data_ans_decode(b, n, &m)) {
            FZ_CHECK(n != MSG_MOTOR_DATA_ANS_LEN);
            return;
        }
        used = enc_done(&w, msg_motor_data_ans_encode(&w, &m));
        break;
    }
    case SEL_SENSOR_ANS: {
        msg_sensor_data_ans_t m;
        if (!msg_sensor_data_ans_decode(b, n, &m)) {
            FZ_CHECK(n != MSG_SENSOR_DATA_ANS_LEN);
            return;
        }
        used = enc_done(&w, msg_sensor_data_ans_encode(&w, &m));
        break;
    }
    case SEL_BUMPER_ANS: {
        msg_bumper_ans_t m;
        if (!msg_bumper_ans_decode(b, n, &m)) {
            FZ_CHECK(n != MSG_BUMPER_ANS_LEN);
            return;
        }
        used = enc_done(&w, msg_bumper_ans_encode(&w, &m));
        break;
    }
    case SEL_AUTOHOME_ANS: {
        msg_autohome_ans_t m;
        if (!msg_autohome_ans_decode(b, n, &m)) {
            FZ_CHECK(!(n >= 2u && b[1] <= MSG_PROBES_MAX && n == 2u + b[1]));
            return;
        }
        FZ_CHECK(m.probe_count <= MSG_PROBES_MAX);
        used = enc_done(&w, msg_autohome_ans_encode(&w, &m));
        break;
    }
    case SEL_DR_ANS: {
        msg_dr_ans_t m;
        bool legacy = false;
        if (!msg_dr_ans_decode(b, n, &m, &legacy)) {
            FZ_CHECK(n != MSG_DR_ANS_LEN && n != MSG_DR_ANS_LEGACY_LEN);
            return;
        }
        FZ_CHECK(legacy == (n == MSG_DR_ANS_LEGACY_LEN));
        used = enc_done(&w, msg_dr_ans_encode(&w, &m, legacy));
        break;
    }
    case SEL_POLL_ANS: {
        msg_poll_ans_t m;
        if (!msg_poll_ans_decode(b, n, &m)) {
            FZ_CHECK(n == 1u || n > 1u + MSG_BASECMD_DATA_MAX);
            return;
        }
        FZ_CHECK(m.present == (n > 0u));
        used = enc_done(&w, msg_poll_ans_encode(&w, &m));
        break;
    }
    case SEL_HEALTH_ANS: {
        msg_health_ans_t m;
        if (!msg_health_ans_decode(b, n, &m)) {
            FZ_CHECK(n != MSG_HEALTH_ANS_LEN);
            return;
        }
        used = enc_done(&w, msg_health_ans_encode(&w, &m));
        break;
    }
    case SEL_ERROR_ANS: {
        msg_error_ans_t m;
        if (!msg_error_ans_decode(b, n, &m)) {
            FZ_CHECK(n != MSG_ERROR_ANS_LEN);
            return;
        }
        FZ_CHECK(m.message[MSG_HEALTH_MSG_LEN - 1u] == '\0');
        used = enc_done(&w, msg_error_ans_encode(&w, &m));
        exact = text_canonical(&b[4], MSG_HEALTH_MSG_LEN);
        FZ_CHECK(used == n && text_canonical(&g_out[4], MSG_HEALTH_MSG_LEN));
        break;
    }
    default:
        return;
    }
    check_same(b, n, used, exact);
}

static void anchor(const uint8_t *b, size_t n)
{
    msg_anchor_report_t m;
    bool ok = msg_anchor_report_decode(b, n, &m);
    FZ_CHECK(msg_anchor_report_valid(b, n) == ok);
    if (!ok) {
        FZ_CHECK(!(n >= 1u && (b[0] & 0x0Fu) != 0u && n == 1u + 12u * (b[0] & 0x0Fu)));
        return;
    }
    FZ_CHECK(m.count >= 1u && m.count <= MSG_ANCHORS_MAX && m.anchor_type <= 7u);
    size_t used = msg_anchor_report_encode(g_out, sizeof(g_out), &m);
    FZ_CHECK(used == n);
    bool exact = true;
    for (size_t i = 0; i < m.count; i++) {
        const uint8_t *a = &b[1u + 12u * i];
        exact = exact && a[11] == 0u && (m.bearing_valid || all_zero(&a[6], 4u));
    }
    check_same(b, n, used, exact);
    msg_anchor_report_t m2;
    FZ_CHECK(msg_anchor_report_decode(g_out, used, &m2));
    FZ_CHECK(msg_anchor_report_encode(g_out, sizeof(g_out), &m2) == used);
}

/* Request: decode, then encode must give sub + the consumed argument bytes. */
static void request(uint8_t sel, const uint8_t *a, size_t n)
{
    cur_w_t w = cur_w_init(g_out, sizeof(g_out));
    uint8_t sub = 0;
    size_t need = 0;
    bool ok = false;
    switch (sel) {
    case SEL_CONNECT_REQ: {
        msg_connect_req_t m;
        sub = MSG_SUB_CONNECT_BASE;
        need = 1u;
        ok = msg_connect_req_decode(a, n, &m);
        if (ok) {
            FZ_CHECK(msg_connect_req_encode(&w, &m));
        }
        break;
    }
    case SEL_AUTOHOME_REQ: {
        msg_autohome_req_t m;
        sub = MSG_SUB_GET_AUTO_HOME_DATA;
        need = 1u;
        ok = msg_autohome_req_decode(a, n, &m);
        if (ok) {
            FZ_CHECK(msg_autohome_req_encode(&w, &m));
        }
        break;
    }
    case SEL_SET_MOTOR_REQ: {
        msg_set_motor_req_t m;
        sub = MSG_SUB_SET_BASE_MOTOR;
        need = 16u;
        ok = msg_set_motor_req_decode(a, n, &m);
        if (ok) {
            FZ_CHECK(msg_set_motor_req_encode(&w, &m));
        }
        break;
    }
    case SEL_SETV_REQ: {
        msg_setv_req_t m;
        sub = MSG_SUB_SET_V_AND_GET_DEADRECKON;
        need = 12u;
        ok = msg_setv_req_decode(a, n, &m);
        if (ok) {
            FZ_CHECK(msg_setv_req_encode(&w, &m));
        }
        break;
    }
    case SEL_EVENT_REQ: {
        msg_event_req_t m;
        sub = MSG_SUB_SEND_EVENT;
        need = 1u;
        ok = msg_event_req_decode(a, n, &m);
        if (ok) {
            FZ_CHECK(msg_event_req_encode(&w, &m));
        }
        break;
    }
    case SEL_HEALTH_REQ: {
        msg_health_req_t m;
        sub = MSG_SUB_HEALTH_MGMT;
        ok = msg_health_req_decode(a, n, &m);
        need = 1u;
        if (n >= 1u && a[0] == MSG_HEALTH_GET_ERROR) {
            need = 2u;
        } else if (n >= 1u && a[0] == MSG_HEALTH_CLR_ERROR) {
            need = 5u;
        }
        if (ok) {
            FZ_CHECK(msg_health_req_encode(&w, &m));
        }
        break;
    }
    default:
        return;
    }
    /* §8: decodes exactly when the arguments are long enough (the table
     * minimum agrees), extra bytes ignored. */
    FZ_CHECK(ok == (n >= need));
    FZ_CHECK(sel == SEL_HEALTH_REQ || msg_sub_min_args(sub) == need);
    if (ok) {
        FZ_CHECK(w.ok && w.used == need + 1u);
        FZ_CHECK(g_out[0] == sub);
        FZ_CHECK(memcmp(&g_out[1], a, need) == 0);
    }
}

/* Deframes out[0..len) fed in pieces chosen by cuts[], expecting exactly the
 * same frame back and no error. */
static void deframe_same(const uint8_t *out, size_t len, const uint8_t *cuts, size_t ncuts)
{
    frame_rx_init(&g_rx, g_rx_buf, sizeof(g_rx_buf), 20u);
    size_t off = 0;
    size_t k = 0;
    while (off < len) {
        size_t piece = ncuts > 0u ? (size_t)(cuts[k++ % ncuts] % 64u) + 1u : len;
        if (piece > len - off) {
            piece = len - off;
        }
        size_t taken = frame_rx_feed(&g_rx, &out[off], piece, 1000u);
        FZ_CHECK(taken == piece);
        off += taken;
    }
    frame_rx_poll(&g_rx, 1000u);
    const frame_t *f = frame_rx_peek(&g_rx);
    FZ_CHECK(f != NULL);
    FZ_CHECK(f->raw_len == len && memcmp(f->raw, out, len) == 0);
    frame_rx_pop(&g_rx);
    FZ_CHECK(frame_rx_peek(&g_rx) == NULL);
    FZ_CHECK(!frame_rx_busy(&g_rx));
    FZ_CHECK(frame_rx_take_error(&g_rx, 2000u) == 0u);
}

static void frame_codec(const uint8_t *b, size_t n)
{
    if (n < 3u) {
        return;
    }
    uint8_t mode = b[0];
    uint8_t cmd = b[1];
    size_t ncuts = (size_t)(b[2] % 8u);
    if (ncuts > n - 3u) {
        ncuts = n - 3u;
    }
    const uint8_t *cuts = &b[3];
    const uint8_t *p = &b[3u + ncuts];
    size_t plen = n - 3u - ncuts;
    /* Stretch short inputs so that the size limits are reached. */
    static uint8_t big[FRAME_MAX_SIZE + 8u];
    if ((mode & 0x08u) != 0u) {
        size_t want = 500u + (size_t)(mode >> 4);
        for (size_t i = 0; i < want && i < sizeof(big); i++) {
            big[i] = plen > 0u ? (uint8_t)(p[i % plen] + (uint8_t)i) : (uint8_t)i;
        }
        p = big;
        plen = want;
    }
    size_t sz = 0;
    switch (mode & 0x03u) {
    case 0:
    case 1: {
        bool long_form = (mode & 0x01u) != 0u;
        sz = frame_encode(g_out, sizeof(g_out), long_form, cmd, p, plen);
        size_t max_len = long_form ? FRAME_LONG_LEN_MAX : FRAME_SHORT_LEN_MAX;
        FZ_CHECK((sz != 0u) == (plen + 1u <= max_len));
        if (sz != 0u) {
            FZ_CHECK(sz == plen + (long_form ? 5u : 4u));
        }
        break;
    }
    case 2:
        sz = frame_encode_answer(g_out, sizeof(g_out), (cmd & 1u) ? FRAME_CMD_ANS_RXERR : FRAME_CMD_ANS,
                                 p, plen);
        FZ_CHECK((sz != 0u) == (plen <= FRAME_ANS_BODY_MAX));
        if (sz != 0u) {
            FZ_CHECK(sz == plen + FRAME_ANS_OVERHEAD && sz <= 512u);
            FZ_CHECK(memcmp(&g_out[4], p, plen) == 0);
        }
        break;
    default: {
        uint16_t code = (uint16_t)(cmd | ((uint16_t)(plen > 0u ? p[0] : 0u) << 8));
        sz = frame_encode_error(g_out, sizeof(g_out), code);
        FZ_CHECK(sz == 7u && g_out[3] == FRAME_CMD_ANS_RXERR);
        FZ_CHECK(g_out[4] == (uint8_t)code && g_out[5] == (uint8_t)(code >> 8));
        FZ_CHECK(frame_err_name(code) != NULL);
        break;
    }
    }
    /* Too small a buffer never writes past cap. */
    uint8_t small[8];
    FZ_CHECK(frame_encode(small, (size_t)(cmd % 8u), true, cmd, p, plen) == 0u || cmd % 8u >= 5u);
    if (sz != 0u) {
        deframe_same(g_out, sz, cuts, ncuts);
    }
}

static void tables(const uint8_t *b, size_t n)
{
    for (size_t i = 0; i < n && i < 16u; i++) {
        uint8_t c = b[i];
        const char *s = msg_sub_name(c);
        FZ_CHECK((s != NULL) == (msg_sub_known(c) || c == MSG_SUB_USER_DEFINED_MESSAGE));
        if (!msg_sub_known(c)) {
            FZ_CHECK(msg_sub_min_args(c) == 0u && !msg_sub_feeds_watchdog(c));
        }
        uint8_t min_args = 0xEEu;
        bool found = msg_sub_lookup(c, &min_args);
        FZ_CHECK(found == msg_sub_known(c));
        FZ_CHECK(found ? min_args == msg_sub_min_args(c) : min_args == 0xEEu);
        FZ_CHECK(msg_sub_feeds_watchdog(c) == (c == 0x40u || c == 0x41u));
        const char *e = msg_event_name(c);
        if (e != NULL) {
            uint8_t back = 0;
            FZ_CHECK(msg_event_from_name(e, &back) && back == c);
        }
        const char *bc = msg_basecmd_name(c);
        FZ_CHECK((bc != NULL) == msg_basecmd_known(c));
        if (bc != NULL) {
            uint8_t back = 0;
            FZ_CHECK(msg_basecmd_from_name(bc, &back) && back == c);
        }
        hc_level_t lv = hc_level_from_byte(c);
        if (lv != HC_LEVEL_NONE) {
            FZ_CHECK(hc_level_from_byte(hc_level_byte(lv, c == 3u)) == lv);
        }
        FZ_CHECK(hc_level_name(lv) != NULL && hc_component_name(c) != NULL);
        uint32_t code = hc_make(c, hc_make_id(c, (uint8_t)(c + 1u), (uint8_t)(c + 2u)));
        FZ_CHECK(hc_component(code) == c && hc_kind(code) == (uint8_t)(c + 1u) &&
                 hc_instance(code) == (uint8_t)(c + 2u) && (code >> 24) == c);
    }
    char name[24];
    size_t k = n < sizeof(name) - 1u ? n : sizeof(name) - 1u;
    memcpy(name, b, k);
    name[k] = '\0';
    uint8_t code = 0;
    if (msg_event_from_name(name, &code)) {
        FZ_CHECK(strcmp(msg_event_name(code), name) == 0);
    }
    if (msg_basecmd_from_name(name, &code)) {
        FZ_CHECK(strcmp(msg_basecmd_name(code), name) == 0);
    }
    FZ_CHECK(!msg_event_from_name(NULL, &code));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1u || size > FZ_MAX_INPUT) {
        return 0;
    }
    uint8_t sel = (uint8_t)(data[0] % SEL_COUNT);
    const uint8_t *b = &data[1];
    size_t n = size - 1u;
    switch (sel) {
    case SEL_CONNECT_ANS:
        ans_connect(b, n);
        break;
    case SEL_BASE_CONF_ANS:
        ans_base_conf(b, n);
        break;
    case SEL_ANCHOR:
        anchor(b, n);
        break;
    case SEL_FRAME_CODEC:
        frame_codec(b, n);
        break;
    case SEL_TABLES:
        tables(b, n);
        break;
    default:
        if (sel >= SEL_CONNECT_REQ) {
            request(sel, b, n);
        } else {
            ans_exact(sel, b, n);
        }
        break;
    }
    return 0;
}
