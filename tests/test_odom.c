/* SPDX-License-Identifier: MIT */
/* Odometry tests (behaviour.md §4). Expectations come from the spec, hand
 * computation, or a double-precision exact-arc model written here; never from
 * the code under test. Requirement ids in the test names. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "proto/sb_defs.h"
#include "slambase/odom.h"

#define PI 3.14159265358979323846
#define TICK_MS 10U
#define UM_Q16_1UM 65536U /* 1 um per count */
#define R_MM 118.0

/* ---- test harness: counts in, double model and composed answers out ------ */

typedef struct {
    double x_mm, y_mm, th_rad;
} pose_t;

typedef struct {
    odom_t od;
    odom_cfg_t cfg;
    uint32_t start_count[2];
    int64_t pos_counts[2]; /* unbounded count position since start */
    uint32_t now_ms;
    pose_t model;    /* exact-arc model on the same counts */
    pose_t composed; /* composition of the reported increments */
    unsigned poll_every; /* ticks per poll, 0 = never */
    unsigned since_poll;
    int32_t max_abs_dx_q16; /* largest |dx| in any answer */
    odom_tick_in_t in;  /* template for the non-count inputs */
} sim_t;

static odom_cfg_t default_cfg(void)
{
    odom_cfg_t c;
    c.um_per_count_q16[0] = UM_Q16_1UM;
    c.um_per_count_q16[1] = UM_Q16_1UM;
    c.half_track_mm_q16 = (int32_t)(R_MM * 65536.0);
    c.wheel_max_mm_s = 800;
    c.tick_ms = TICK_MS;
    c.counter_bits = 32U;
    return c;
}

static void sim_init_cfg(sim_t *s, const odom_cfg_t *cfg, uint32_t c0, uint32_t c1,
                         unsigned poll_every)
{
    *s = (sim_t){0};
    s->cfg = *cfg;
    s->start_count[0] = c0;
    s->start_count[1] = c1;
    s->now_ms = 1000U;
    s->poll_every = poll_every;
    odom_init(&s->od, cfg, c0, c1, s->now_ms);
}

static void sim_init(sim_t *s, unsigned poll_every)
{
    odom_cfg_t c = default_cfg();
    sim_init_cfg(s, &c, 0U, 0U, poll_every);
}

static void compose(pose_t *p, const odom_delta_t *d)
{
    double dx = d->dx_mm_q16 / 65536.0;
    double dy = d->dy_mm_q16 / 65536.0;
    double dth = d->dtheta_deg_q16 / 65536.0 * PI / 180.0;
    double c = cos(p->th_rad);
    double sn = sin(p->th_rad);
    p->x_mm += dx * c - dy * sn;
    p->y_mm += dx * sn + dy * c;
    p->th_rad += dth;
}

static void model_step(pose_t *p, double dl_mm, double dr_mm, double r_mm)
{
    double ds = (dl_mm + dr_mm) / 2.0;
    double dth = (dr_mm - dl_mm) / (2.0 * r_mm);
    double chord = fabs(dth) < 1e-12 ? ds : 2.0 * ds / dth * sin(dth / 2.0);
    p->x_mm += chord * cos(p->th_rad + dth / 2.0);
    p->y_mm += chord * sin(p->th_rad + dth / 2.0);
    p->th_rad += dth;
}

static void sim_poll(sim_t *s)
{
    odom_delta_t d;
    odom_take_increment(&s->od, &d);
    assert_int_equal(d.timestamp_ms, s->now_ms); /* OD-7 */
    int32_t a = d.dx_mm_q16 < 0 ? -d.dx_mm_q16 : d.dx_mm_q16;
    if (a > s->max_abs_dx_q16) {
        s->max_abs_dx_q16 = a;
    }
    compose(&s->composed, &d);
    s->since_poll = 0U;
}

/* One control tick with the given count deltas. */
static void sim_tick(sim_t *s, int64_t dl, int64_t dr)
{
    s->pos_counts[0] += dl;
    s->pos_counts[1] += dr;
    s->now_ms += TICK_MS;
    odom_tick_in_t in = s->in;
    for (unsigned i = 0U; i < 2U; i++) {
        in.count[i] = (uint32_t)((uint64_t)s->start_count[i] + (uint64_t)s->pos_counts[i]);
    }
    in.now_ms = s->now_ms;
    odom_tick(&s->od, &in);
    double r_mm = s->cfg.half_track_mm_q16 / 65536.0;
    model_step(&s->model, (double)dl * s->cfg.um_per_count_q16[0] / 65536.0 / 1000.0,
               (double)dr * s->cfg.um_per_count_q16[1] / 65536.0 / 1000.0, r_mm);
    s->since_poll++;
    if (s->poll_every != 0U && s->since_poll >= s->poll_every) {
        sim_poll(s);
    }
}

/* Drive constant wheel speeds for duration_s; counts are the exact continuous
 * wheel positions rounded to whole counts at each tick (1 um per count), the
 * motion stops at duration_s (a last partial tick when it is not a multiple). */
static void sim_drive(sim_t *s, double vl_mm_s, double vr_mm_s, double duration_s)
{
    const int64_t base[2] = {s->pos_counts[0], s->pos_counts[1]};
    unsigned ticks = (unsigned)ceil(duration_s * 100.0 - 1e-9);
    for (unsigned k = 1U; k <= ticks; k++) {
        double t = fmin(k * 0.01, duration_s);
        int64_t tl = base[0] + llround(vl_mm_s * t * 1000.0);
        int64_t tr = base[1] + llround(vr_mm_s * t * 1000.0);
        sim_tick(s, tl - s->pos_counts[0], tr - s->pos_counts[1]);
    }
}

static void sim_finish(sim_t *s)
{
    sim_poll(s);
}

static double ang_diff_deg(double a_rad, double b_rad)
{
    double d = fmod((a_rad - b_rad) * 180.0 / PI, 360.0);
    if (d > 180.0) {
        d -= 360.0;
    } else if (d < -180.0) {
        d += 360.0;
    }
    return fabs(d);
}

static double pos_diff_mm(const pose_t *a, const pose_t *b)
{
    return hypot(a->x_mm - b->x_mm, a->y_mm - b->y_mm);
}

static void assert_close(double got, double want, double tol, const char *what)
{
    if (!(fabs(got - want) <= tol)) {
        fail_msg("%s: got %.9f want %.9f tol %.3g", what, got, want, tol);
    }
}

static void assert_pose_near(const pose_t *got, const pose_t *want, double tol_mm,
                             double tol_deg)
{
    double dp = pos_diff_mm(got, want);
    double da = ang_diff_deg(got->th_rad, want->th_rad);
    if (!(dp <= tol_mm) || !(da <= tol_deg)) {
        fail_msg("pose (%.6f, %.6f, %.7f deg) vs (%.6f, %.6f, %.7f deg): %.3g mm, %.3g deg",
                 got->x_mm, got->y_mm, got->th_rad * 180.0 / PI, want->x_mm, want->y_mm,
                 want->th_rad * 180.0 / PI, dp, da);
    }
}

/* Deterministic PRNG (xorshift64*), seeded per test. */
static uint64_t rng_next(uint64_t *st)
{
    *st ^= *st >> 12;
    *st ^= *st << 25;
    *st ^= *st >> 27;
    return *st * 2685821657736338717ULL;
}

static double rng_uniform(uint64_t *st, double lo, double hi)
{
    return lo + (hi - lo) * (double)(rng_next(st) >> 11) / 9007199254740992.0;
}

/* Random drive of total path length >= path_mm: piecewise targets with
 * bounded wheel acceleration, counts from the continuous positions. The per
 * tick deltas are written to dl/dr (caller sized); returns the tick count. */
static unsigned random_drive(uint64_t seed, double path_mm, int64_t *dl, int64_t *dr,
                             unsigned max_ticks)
{
    uint64_t st = seed;
    double vl = 0.0, vr = 0.0, tl = 0.0, tr = 0.0;
    double posl = 0.0, posr = 0.0, path = 0.0;
    int64_t cl = 0, cr = 0;
    unsigned n = 0U;
    while (path < path_mm && n < max_ticks) {
        if (n % 50U == 0U) {
            tl = rng_uniform(&st, -600.0, 600.0);
            tr = rng_uniform(&st, -600.0, 600.0);
        }
        vl += fmax(-15.0, fmin(15.0, tl - vl));
        vr += fmax(-15.0, fmin(15.0, tr - vr));
        posl += vl * 0.01 * 1000.0; /* um */
        posr += vr * 0.01 * 1000.0;
        int64_t nl = llround(posl);
        int64_t nr = llround(posr);
        dl[n] = nl - cl;
        dr[n] = nr - cr;
        cl = nl;
        cr = nr;
        path += fabs(vl + vr) / 2.0 * 0.01;
        n++;
    }
    return n;
}

/* ---- OD-5 numerics ------------------------------------------------------ */

/* Largest sin/cos error at the midpoints between 2^log2_n equally spaced
 * angles, and one bam either side of them. */
static double worst_at_midpoints(uint32_t log2_n)
{
    double worst = 0.0;
    uint32_t shift = 32U - log2_n;
    for (uint32_t k = 0U; k < (1U << log2_n); k++) {
        for (uint32_t e = 0U; e < 3U; e++) {
            uint32_t a = (k << shift) + (1U << (shift - 1U)) - 1U + e;
            double th = (double)a * (2.0 * PI / 4294967296.0);
            worst = fmax(worst, fabs(odom_sin_q30(a) / 1073741824.0 - sin(th)));
            worst = fmax(worst, fabs(odom_cos_q30(a) / 1073741824.0 - cos(th)));
        }
    }
    return worst;
}

static void test_OD_5_sin_cos_abs_error_le_3e_7(void **state)
{
    (void)state;
    double worst = 0.0;
    uint64_t st = 12345U;
    for (uint32_t i = 0U; i < 300000U; i++) {
        /* dense sweep plus random angles, including near the table nodes */
        uint32_t a = (i < 200000U) ? (uint32_t)((uint64_t)i * 21474U + (i & 7U))
                                   : (uint32_t)rng_next(&st);
        double th = (double)a * (2.0 * PI / 4294967296.0);
        double es = fabs(odom_sin_q30(a) / 1073741824.0 - sin(th));
        double ec = fabs(odom_cos_q30(a) / 1073741824.0 - cos(th));
        worst = fmax(worst, fmax(es, ec));
    }
    /* half-way between nodes 2^(32 - log2 n) apart (where the Taylor step is
     * worst) and either side of it: the 256 nodes of the old 65-entry table,
     * the 64 of the 17-entry one; then a finer grid of 4096 midpoints */
    worst = fmax(worst, worst_at_midpoints(8U));
    worst = fmax(worst, worst_at_midpoints(6U));
    for (uint32_t k = 0U; k < 4096U; k++) {
        uint32_t a = (k << 20) + (1U << 19);
        double th = (double)a * (2.0 * PI / 4294967296.0);
        worst = fmax(worst, fabs(odom_sin_q30(a) / 1073741824.0 - sin(th)));
    }
    assert_true(worst <= 3e-7); /* OD-5 */
    /* the implementation's own bound (17 nodes, Taylor step to d^5; 1.26e-9
     * measured over a 997-bam sweep of the whole turn) */
    assert_true(worst <= 2.5e-9);
    /* exact nodes from the spec's definition */
    assert_int_equal(odom_sin_q30(0U), 0);
    assert_int_equal(odom_sin_q30(0x40000000U), 1073741824);
    assert_int_equal(odom_sin_q30(0x80000000U), 0);
    assert_int_equal(odom_sin_q30(0xC0000000U), -1073741824);
    assert_int_equal(odom_cos_q30(0U), 1073741824);
    assert_int_equal(odom_cos_q30(0x80000000U), -1073741824);
}

static void test_OD_5_bam_to_deg_q16_exact_relation(void **state)
{
    (void)state;
    assert_int_equal(odom_bam_to_deg_q16(0U), 0);
    assert_int_equal(odom_bam_to_deg_q16(0x40000000U), 0x005A0000);  /* +90 */
    assert_int_equal(odom_bam_to_deg_q16(0xC0000000U), -0x005A0000); /* -90 */
    assert_int_equal(odom_bam_to_deg_q16(0x20000000U), 0x002D0000);  /* +45 */
    /* 1 deg = 2^32/360 = 11930464.7 bam; 11930465 * 45 / 8192 = 65536.0018 */
    assert_int_equal(odom_bam_to_deg_q16(11930465U), 65536);
    assert_int_equal(odom_bam_to_deg_q16((uint32_t)-11930465), -65536);
    /* ties: 91 bam * 45 / 8192 = 0.49988 -> 0; 92 -> 0.5054 -> 1 */
    assert_int_equal(odom_bam_to_deg_q16(91U), 0);
    assert_int_equal(odom_bam_to_deg_q16(92U), 1);
    assert_int_equal(odom_bam_to_deg_q16((uint32_t)-92), -1);
}

static void test_OD_6_minus_180_reported_as_plus_180(void **state)
{
    (void)state;
    /* Pure conversion: exactly -180 deg (0x80000000) and anything rounding to
     * it is sent as +180 = 0x00B40000. */
    assert_int_equal(odom_bam_to_deg_q16(0x80000000U), 0x00B40000);
    assert_int_equal(odom_bam_to_deg_q16(0x80000001U), 0x00B40000);
    assert_int_equal(odom_bam_to_deg_q16(0x7FFFFFFFU), 0x00B40000);
    assert_int_equal(odom_bam_to_deg_q16(0x80000000U + 200U), -0x00B40000 + 1);

    /* End to end: choose R (Q16) and a wheel travel a (um, both wheels in
     * opposite directions) with a / R == pi to 5e-8 rad, well inside half a
     * degree-Q16 LSB (1.33e-7 rad). Turning clockwise by exactly 180 deg must
     * be reported as +180; counter-clockwise too. */
    int32_t r_q16 = 0;
    int64_t a_um = 0;
    for (int32_t r = 118 * 65536; r < 119 * 65536; r++) {
        int64_t a = llround(PI * r * 1000.0 / 65536.0);
        if (fabs((double)a * 65.536 / (double)r - PI) < 5e-8) {
            r_q16 = r;
            a_um = a;
            break;
        }
    }
    assert_true(r_q16 != 0);
    for (int dir = -1; dir <= 1; dir += 2) {
        sim_t s;
        odom_cfg_t c = default_cfg();
        c.half_track_mm_q16 = r_q16;
        sim_init_cfg(&s, &c, 0U, 0U, 0U);
        int64_t done = 0;
        while (done < a_um) {
            int64_t step = a_um - done > 1000 ? 1000 : a_um - done;
            sim_tick(&s, -dir * step, dir * step);
            done += step;
        }
        odom_delta_t d;
        odom_take_increment(&s.od, &d);
        assert_int_equal(d.dtheta_deg_q16, 0x00B40000);
        assert_true(abs(d.dx_mm_q16) <= 1 && abs(d.dy_mm_q16) <= 1);
    }
}

/* ---- OD-11 acceptance ---------------------------------------------------- */

static void test_OD_11_1_quarter_circle(void **state)
{
    (void)state;
    sim_t s;
    sim_init(&s, 10U); /* 100 Hz control, 10 Hz poll */
    /* v 200 mm/s, w 0.5 rad/s, R 118: vl 141, vr 259 mm/s; pi seconds */
    sim_drive(&s, 141.0, 259.0, PI);
    sim_finish(&s);
    assert_close(s.composed.x_mm, 400.0, 0.1, "x");
    assert_close(s.composed.y_mm, 400.0, 0.1, "y");
    assert_close(s.composed.th_rad * 180.0 / PI, 90.0, 0.01, "theta");
    /* algorithm error alone, against the exact-arc model on the same counts */
    assert_pose_near(&s.composed, &s.model, 5e-3, 1e-4);
}

static void test_OD_11_2_poll_rate_independence_10_vs_50_hz(void **state)
{
    (void)state;
    sim_t a;
    sim_t b;
    sim_init(&a, 10U);
    sim_init(&b, 2U);
    const double seg[][3] = {{141.0, 259.0, 2.0}, {300.0, -100.0, 1.5}, {-200.0, -50.0, 2.25},
                             {400.0, 400.0, 1.0}, {0.0, 250.0, 3.0}};
    for (size_t i = 0; i < SB_ARRAY_LEN(seg); i++) {
        sim_drive(&a, seg[i][0], seg[i][1], seg[i][2]);
        sim_drive(&b, seg[i][0], seg[i][1], seg[i][2]);
    }
    sim_finish(&a);
    sim_finish(&b);
    assert_pose_near(&a.composed, &b.composed, 0.01, 0.001);
    assert_pose_near(&a.composed, &a.model, 5e-3, 1e-4);
}

static void test_OD_11_3_straight_1m_reverse(void **state)
{
    (void)state;
    sim_t s;
    odom_cfg_t c = default_cfg();
    /* start with non-zero totals so floor() of a negative total is exercised */
    sim_init_cfg(&s, &c, 5000U, 123456U, 10U);
    sim_drive(&s, 200.0, 200.0, 1.2525); /* +250.5 mm */
    sim_finish(&s);
    int32_t before_l = odom_cum_mm(&s.od, 0);
    int32_t before_r = odom_cum_mm(&s.od, 1);
    assert_int_equal(before_l, 250);
    s.composed = (pose_t){0};
    sim_drive(&s, -200.0, -200.0, 5.0); /* -1000 mm */
    sim_finish(&s);
    assert_close(s.composed.x_mm, -1000.0, 0.05, "sum dx");
    assert_close(s.composed.y_mm, 0.0, 0.05, "sum dy");
    int32_t after_l = odom_cum_mm(&s.od, 0);
    int32_t after_r = odom_cum_mm(&s.od, 1);
    assert_true(abs(before_l - after_l - 1000) <= 1);
    assert_true(abs(before_r - after_r - 1000) <= 1);
    /* -749.5 mm total: floor toward -inf gives -750 */
    assert_int_equal(after_l, -750);
}

static void test_OD_11_4_spin_in_place_360(void **state)
{
    (void)state;
    sim_t s;
    sim_init(&s, 10U);
    /* w 1 rad/s: wheels -/+118 mm/s for 2 pi s */
    sim_drive(&s, -118.0, 118.0, 2.0 * PI);
    sim_finish(&s);
    assert_close(s.composed.th_rad * 180.0 / PI, 360.0, 0.01, "sum dtheta");
    assert_true(hypot(s.composed.x_mm, s.composed.y_mm) <= 0.1);
    assert_pose_near(&s.composed, &s.model, 5e-3, 1e-4);
}

static void test_OD_11_5_ten_seconds_unpolled_one_answer(void **state)
{
    (void)state;
    sim_t s;
    sim_init(&s, 0U); /* SET_BASE_MOTOR only: nobody polls */
    sim_drive(&s, 100.0, 100.0, 5.0);
    sim_drive(&s, 80.0, 120.0, 5.0);
    odom_delta_t d;
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.timestamp_ms, 1000U + 10000U);
    compose(&s.composed, &d);
    /* one answer carries all 10 s: compare with the model and by hand:
     * 500 mm straight, then an arc of radius 118*200/40 = 590 mm over
     * 40/236 * 5 = 0.847458 rad */
    assert_pose_near(&s.composed, &s.model, 5e-3, 1e-4);
    double th = 40.0 / 236.0 * 5.0;
    assert_close(s.composed.x_mm, 500.0 + 590.0 * sin(th), 0.01, "x");
    assert_close(s.composed.y_mm, 590.0 * (1.0 - cos(th)), 0.01, "y");
    assert_close(d.dtheta_deg_q16 / 65536.0, th * 180.0 / PI, 0.001, "theta");
    /* and the next answer is empty */
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.dx_mm_q16, 0);
    assert_int_equal(d.dy_mm_q16, 0);
    assert_int_equal(d.dtheta_deg_q16, 0);
}

static void wrap_case(uint8_t bits, uint32_t c0, uint32_t c1, double vl, double vr)
{
    sim_t s;
    odom_cfg_t c = default_cfg();
    c.counter_bits = bits;
    sim_init_cfg(&s, &c, c0, c1, 10U);
    sim_drive(&s, vl, vr, 4.0);
    sim_finish(&s);
    assert_pose_near(&s.composed, &s.model, 5e-3, 1e-4);
    /* no jump: no answer larger than 10 ticks at the fastest wheel */
    double vmax = fmax(fabs(vl), fabs(vr));
    assert_true(s.max_abs_dx_q16 <= (int32_t)((vmax * 0.1 + 0.01) * 65536.0));
    assert_int_equal(odom_rejected_total(&s.od, 0), 0U);
    assert_int_equal(odom_rejected_total(&s.od, 1), 0U);
    assert_int_equal(odom_cum_mm(&s.od, 0), (int32_t)floor(vl * 4.0 + 1e-9));
    assert_int_equal(odom_cum_mm(&s.od, 1), (int32_t)floor(vr * 4.0 + 1e-9));
}

static void test_OD_11_6_counter_wrap_16bit_both_directions(void **state)
{
    (void)state;
    /* 1 um/count: 65536 counts = 65.5 mm, so 4 s at 300 mm/s wraps ~18 times */
    wrap_case(16U, 0xFFF0U, 0x0010U, 300.0, -280.0);
    wrap_case(16U, 0x0005U, 0xFFFAU, -250.0, 310.0);
    /* counts carrying garbage above the counter width are masked */
    wrap_case(16U, 0xABCDFFF0U, 0x12340010U, 300.0, 300.0);
}

static void test_OD_11_6_counter_wrap_32bit_both_directions(void **state)
{
    (void)state;
    wrap_case(32U, 0xFFFFF000U, 0x00000800U, 400.0, -400.0);
    wrap_case(32U, 0x00000800U, 0xFFFFF000U, -400.0, 350.0);
    wrap_case(32U, 0x7FFFF000U, 0x80000800U, 350.0, -350.0); /* signed boundary */
}

/* ---- property tests ------------------------------------------------------ */

#define RAND_MAX_TICKS 20000U
static int64_t g_dl[RAND_MAX_TICKS];
static int64_t g_dr[RAND_MAX_TICKS];

static void test_OD_prop_random_10m_drive_vs_exact_model(void **state)
{
    (void)state;
    /* Bounds: the spec budget (0.1 mm, 0.01 deg over 10 m), and a 20x
     * tighter algorithm bound (5 um, 1e-4 deg). Observed ~0.6 um / 3e-6 deg;
     * the a-priori worst case is the sin/cos error 3e-7 * 10 m = 3 um plus
     * one final dtheta rounding of 7.6e-6 deg. */
    const uint64_t seeds[] = {1U, 42U, 20240611U, 0xDEADBEEFU, 77777U};
    for (size_t k = 0; k < SB_ARRAY_LEN(seeds); k++) {
        unsigned n = random_drive(seeds[k], 10000.0, g_dl, g_dr, RAND_MAX_TICKS);
        assert_true(n < RAND_MAX_TICKS);
        sim_t s;
        sim_init(&s, 10U);
        uint64_t st = seeds[k] ^ 0x5555U;
        for (unsigned i = 0; i < n; i++) {
            sim_tick(&s, g_dl[i], g_dr[i]);
            if (rng_next(&st) % 17U == 0U) {
                sim_poll(&s); /* irregular extra polls */
            }
        }
        sim_finish(&s);
        assert_pose_near(&s.composed, &s.model, 0.1, 0.01);
        assert_pose_near(&s.composed, &s.model, 5e-3, 1e-4);
    }
}

static void test_OD_prop_poll_1_10_50_100_hz_same_pose(void **state)
{
    (void)state;
    unsigned n = random_drive(99U, 10000.0, g_dl, g_dr, RAND_MAX_TICKS);
    const unsigned every[] = {100U, 10U, 2U, 1U};
    pose_t res[4];
    for (size_t k = 0; k < 4; k++) {
        sim_t s;
        sim_init(&s, every[k]);
        for (unsigned i = 0; i < n; i++) {
            sim_tick(&s, g_dl[i], g_dr[i]);
        }
        sim_finish(&s);
        assert_pose_near(&s.composed, &s.model, 5e-3, 1e-4);
        res[k] = s.composed;
    }
    for (size_t k = 1; k < 4; k++) {
        assert_pose_near(&res[k], &res[0], 0.01, 0.001);
    }
}

static void test_OD_prop_random_default_scale_vs_model(void **state)
{
    (void)state;
    /* the production scale (156.4945 um/count) and a 16-bit counter */
    unsigned n = random_drive(7U, 10000.0, g_dl, g_dr, RAND_MAX_TICKS);
    sim_t s;
    odom_cfg_t c = default_cfg();
    c.um_per_count_q16[0] = ODOM_DEFAULT_UM_PER_COUNT_Q16;
    c.um_per_count_q16[1] = ODOM_DEFAULT_UM_PER_COUNT_Q16 + 1000U; /* unequal wheels */
    c.counter_bits = 16U;
    sim_init_cfg(&s, &c, 0xFF00U, 0x0100U, 5U);
    for (unsigned i = 0; i < n; i++) {
        /* reuse the drive as counts of ~156 um: same shape, 156x longer */
        sim_tick(&s, g_dl[i] / 156, g_dr[i] / 156);
    }
    sim_finish(&s);
    assert_pose_near(&s.composed, &s.model, 5e-3, 1e-4);
}

/* ---- OD-6 saturation, OD-7, OD-8, OD-3, OD-9, OD-1 ----------------------- */

static void test_OD_6_dx_dy_saturate_at_s32(void **state)
{
    (void)state;
    sim_t s;
    sim_init(&s, 0U);
    for (int i = 0; i < 5000; i++) {
        sim_tick(&s, 8000, 8000); /* 8 mm per tick: 40 m */
    }
    odom_delta_t d;
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.dx_mm_q16, INT32_MAX);
    assert_int_equal(d.dy_mm_q16, 0);
    assert_int_equal(d.dtheta_deg_q16, 0);
    /* the excess is not carried: the next answer holds only new motion */
    for (int i = 0; i < 125; i++) {
        sim_tick(&s, 8000, 8000); /* 1 m */
    }
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.dx_mm_q16, 1000 * 65536);

    for (int i = 0; i < 5000; i++) {
        sim_tick(&s, -8000, -8000);
    }
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.dx_mm_q16, INT32_MIN);

    /* turn +90 deg (a = pi/2 * 118 mm = 185353.95 um per wheel), then 40 m:
     * dy saturates positive, dx stays near 0 */
    odom_discard_increment(&s.od);
    for (int i = 0; i < 185; i++) {
        sim_tick(&s, -1000, 1000);
    }
    sim_tick(&s, -354, 354);
    for (int i = 0; i < 5000; i++) {
        sim_tick(&s, 8000, 8000);
    }
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.dy_mm_q16, INT32_MAX);
    assert_true(fabs(d.dx_mm_q16 / 65536.0) < 0.1); /* 40 m * 1e-6 rad */
    assert_close(d.dtheta_deg_q16 / 65536.0, 90.0, 0.0005, "theta");
}

static void test_OD_6_rounding_residual_carried_at_100_hz_poll(void **state)
{
    (void)state;
    /* A constant arc polled every tick gives the same increment every time,
     * so the rounding of dx/dy/dtheta repeats with the same sign: without
     * carrying the residual, 6000 polls drift by up to 6000 * 7.6 nm = 46 um
     * and 6000 * 7.6e-6 deg = 0.046 deg. Against the exact-arc model. */
    sim_t s;
    sim_init(&s, 1U);
    for (int i = 0; i < 6000; i++) {
        sim_tick(&s, 1234, 2345); /* identical counts every tick */
    }
    sim_finish(&s);
    assert_pose_near(&s.composed, &s.model, 2e-3, 1e-4);
}

static void test_OD_7_timestamp_is_last_tick(void **state)
{
    (void)state;
    sim_t s;
    sim_init(&s, 0U);
    odom_delta_t d;
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.timestamp_ms, 1000U); /* no tick yet: init time */
    sim_tick(&s, 10, 10);
    sim_tick(&s, 10, 10);
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.timestamp_ms, 1020U);
    /* u32 wrap of the time base */
    odom_cfg_t c = default_cfg();
    odom_init(&s.od, &c, 0U, 0U, 0xFFFFFFF6U);
    odom_tick_in_t in = {0};
    in.now_ms = 0xFFFFFFF6U + 10U; /* == 0 */
    in.count[0] = 100U;
    in.count[1] = 100U;
    odom_tick(&s.od, &in);
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.timestamp_ms, 0U);
    assert_int_equal(d.dx_mm_q16, 6554); /* 0.1 mm */
    assert_int_equal(odom_rejected_total(&s.od, 0), 0U);
}

static void test_OD_8_discard_increment_new_session(void **state)
{
    (void)state;
    sim_t s;
    sim_init(&s, 0U);
    sim_drive(&s, 100.0, 150.0, 1.0);
    odom_discard_increment(&s.od);
    sim_tick(&s, 1000, 1000); /* 1 mm straight after the discard */
    odom_delta_t d;
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.dx_mm_q16, 65536);
    assert_int_equal(d.dy_mm_q16, 0);
    assert_int_equal(d.dtheta_deg_q16, 0);
    /* cumulative distances are not reset (OD-9) */
    assert_int_equal(odom_cum_mm(&s.od, 0), 101);
    assert_int_equal(odom_cum_mm(&s.od, 1), 151);
}

static void test_OD_3_default_scale_carries_remainder(void **state)
{
    (void)state;
    sim_t s;
    odom_cfg_t c = default_cfg();
    c.um_per_count_q16[0] = ODOM_DEFAULT_UM_PER_COUNT_Q16;
    c.um_per_count_q16[1] = ODOM_DEFAULT_UM_PER_COUNT_Q16;
    sim_init_cfg(&s, &c, 0U, 0U, 0U);
    /* one count per tick: per tick 10256024/1000 = 10256.024 mm Q16; rounding
     * per tick would lose 0.024 LSB each time */
    for (int i = 0; i < 6390; i++) {
        sim_tick(&s, 1, 1);
    }
    odom_delta_t d;
    odom_take_increment(&s.od, &d);
    /* 6390 * 10256024 / 1000 = 65535993.36 mm Q16 = 999.99990 mm */
    assert_true(abs(d.dx_mm_q16 - 65535993) <= 1);
    assert_int_equal(odom_cum_mm(&s.od, 0), 999); /* floor */
    sim_tick(&s, 1, 1);
    assert_int_equal(odom_cum_mm(&s.od, 0), 1000);
}

static void test_OD_9_cum_mm_floor_negative_and_s32_wrap(void **state)
{
    (void)state;
    odom_t o;
    odom_cfg_t c = default_cfg();
    c.um_per_count_q16[0] = 10000U * 65536U; /* 10 mm per count */
    c.um_per_count_q16[1] = UM_Q16_1UM;
    c.wheel_max_mm_s = 5000;
    c.tick_ms = 100U;
    odom_init(&o, &c, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    in.count[1] = (uint32_t)-1; /* -1 um */
    in.now_ms = 100U;
    odom_tick(&o, &in);
    assert_int_equal(odom_cum_mm(&o, 1), -1); /* floor(-0.001) */
    /* left: 100 counts (1000 mm) per 200 ms tick until 2^31 mm is passed */
    uint32_t cnt = 0U;
    uint32_t now = 100U;
    for (uint32_t i = 0U; i < 2147484U; i++) {
        cnt += 100U;
        now += 200U;
        in.count[0] = cnt;
        in.now_ms = now;
        odom_tick(&o, &in);
    }
    /* 2147484000 mm truncated to s32 wraps to 2147484000 - 2^32 */
    assert_int_equal(odom_cum_mm(&o, 0), (int32_t)(2147484000LL - 4294967296LL));
    assert_int_equal(odom_rejected_total(&o, 0), 0U);
}

static void test_OD_1_direction_from_counts_not_command(void **state)
{
    (void)state;
    sim_t s;
    sim_init(&s, 0U);
    s.in.cmd_mm_s[0] = 200; /* commanded forward ... */
    s.in.cmd_mm_s[1] = 200;
    sim_drive(&s, -50.0, -50.0, 1.0); /* ... but pushed backward */
    odom_delta_t d;
    odom_take_increment(&s.od, &d);
    assert_int_equal(d.dx_mm_q16, -50 * 65536);
    assert_int_equal(odom_cum_mm(&s.od, 0), -50);
}

/* ---- OD-2 plausibility and ODOMETRY_DOWN --------------------------------- */

static void tick_counts(odom_t *o, odom_tick_in_t *in, uint32_t *now, int64_t dl, int64_t dr)
{
    *now += TICK_MS;
    in->now_ms = *now;
    in->count[0] += (uint32_t)dl;
    in->count[1] += (uint32_t)dr;
    odom_tick(o, in);
}

static void test_OD_2_rejection_threshold(void **state)
{
    (void)state;
    odom_t o;
    odom_cfg_t c = default_cfg();
    odom_init(&o, &c, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    uint32_t now = 0U;
    /* 2 * 800 mm/s * 10 ms = 16000 um + 2 counts = 16002 counts at 1 um */
    tick_counts(&o, &in, &now, 16002, -16002);
    assert_int_equal(odom_rejected_total(&o, 0), 0U);
    assert_int_equal(odom_rejected_total(&o, 1), 0U);
    tick_counts(&o, &in, &now, 16003, -16003);
    assert_int_equal(odom_rejected_total(&o, 0), 1U);
    assert_int_equal(odom_rejected_total(&o, 1), 1U);
    /* rejected travel counts as zero: 16.002 mm each way, so cum 16 / -17 */
    assert_int_equal(odom_cum_mm(&o, 0), 16);
    assert_int_equal(odom_cum_mm(&o, 1), -17);
    odom_delta_t d;
    odom_take_increment(&o, &d);
    assert_int_equal(d.dx_mm_q16, 0);
    /* a late tick (30 ms) allows 3x the travel */
    now += 20U;
    tick_counts(&o, &in, &now, 48002, 0);
    assert_int_equal(odom_rejected_total(&o, 0), 1U);
    /* a 16-bit counter jump of half the range is implausible, not a wrap */
    c.counter_bits = 16U;
    in.count[0] = 0U;
    in.count[1] = 0U;
    odom_init(&o, &c, 0U, 0U, now);
    tick_counts(&o, &in, &now, 0x8000, 0);
    assert_int_equal(odom_rejected_total(&o, 0), 1U);
    assert_false(odom_encoder_fault(&o, 0)); /* one rejection is not a fault */
}

static void test_OD_2_fault_three_rejects_in_1s_raise_and_clear_after_5s(void **state)
{
    (void)state;
    odom_t o;
    odom_cfg_t c = default_cfg();
    odom_init(&o, &c, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    uint32_t now = 0U;
    /* rejects at 10, 510 and 1010 ms: first and third 1000 ms apart: no */
    for (int i = 0; i < 101; i++) {
        bool bad = (i % 50) == 0;
        tick_counts(&o, &in, &now, bad ? 50000 : 0, 0);
    }
    assert_int_equal(odom_rejected_total(&o, 0), 3U);
    assert_false(odom_encoder_fault(&o, 0));
    /* a fourth at 1020 ms: 510, 1010, 1020 within 1 s -> raise */
    tick_counts(&o, &in, &now, 50000, 0);
    assert_int_equal(now, 1020U);
    assert_true(odom_encoder_fault(&o, 0));
    assert_false(odom_encoder_fault(&o, 1));
    /* clear 5 s after the last event: still set at 6010, clear at 6020 */
    while (now < 6010U) {
        tick_counts(&o, &in, &now, 100, 100);
        assert_true(odom_encoder_fault(&o, 0));
    }
    tick_counts(&o, &in, &now, 100, 100);
    assert_int_equal(now, 6020U);
    assert_false(odom_encoder_fault(&o, 0));
}

static void test_OD_2_fault_drive_encoder_fault(void **state)
{
    (void)state;
    odom_t o;
    odom_cfg_t c = default_cfg();
    odom_init(&o, &c, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    uint32_t now = 0U;
    in.drive_encoder_fault[1] = true;
    tick_counts(&o, &in, &now, 0, 0);
    assert_true(odom_encoder_fault(&o, 1));
    assert_false(odom_encoder_fault(&o, 0));
    in.drive_encoder_fault[1] = false;
    while (now < 5000U) {
        tick_counts(&o, &in, &now, 0, 0);
        assert_true(odom_encoder_fault(&o, 1));
    }
    tick_counts(&o, &in, &now, 0, 0); /* 5010: 5 s after the event at 10 */
    assert_false(odom_encoder_fault(&o, 1));
}

static void test_OD_2_fault_commanded_no_counts_with_current(void **state)
{
    (void)state;
    odom_t o;
    odom_cfg_t c = default_cfg();
    odom_init(&o, &c, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    uint32_t now = 0U;
    in.cmd_mm_s[0] = -50; /* exactly the threshold, either sign */
    in.drive_current[0] = true;
    tick_counts(&o, &in, &now, -500, 0); /* last counts at 10 ms */
    /* zero counts from then on; raise once 1 s has passed without counts */
    while (now < 1000U) {
        tick_counts(&o, &in, &now, 0, 0);
        assert_false(odom_encoder_fault(&o, 0));
    }
    tick_counts(&o, &in, &now, 0, 0);
    assert_int_equal(now, 1010U);
    assert_true(odom_encoder_fault(&o, 0));

    /* no current reported: not a fault (fault case of the fault logic) */
    odom_init(&o, &c, 0U, 0U, 0U);
    in.count[0] = 0U;
    in.drive_current[0] = false;
    now = 0U;
    for (int i = 0; i < 300; i++) {
        tick_counts(&o, &in, &now, 0, 0);
    }
    assert_false(odom_encoder_fault(&o, 0));
    /* commanded below 50 mm/s: not a fault either */
    in.drive_current[0] = true;
    in.cmd_mm_s[0] = 49;
    for (int i = 0; i < 300; i++) {
        tick_counts(&o, &in, &now, 0, 0);
    }
    assert_false(odom_encoder_fault(&o, 0));
}

/* ---- OD-10 status, KI-8 speed ------------------------------------------- */

static void test_KI_8_measured_speed_over_ticks(void **state)
{
    (void)state;
    odom_t o;
    odom_cfg_t c = default_cfg();
    odom_init(&o, &c, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    uint32_t now = 0U;
    tick_counts(&o, &in, &now, 1000, -2500);
    /* one tick is not enough (KI-8: >= 2 ticks) */
    assert_int_equal(odom_wheel_speed_mm_s_q16(&o, 0), 0);
    tick_counts(&o, &in, &now, 1000, -2500);
    /* 2 mm in 20 ms = 100 mm/s; -5 mm / 20 ms = -250 mm/s */
    assert_int_equal(odom_wheel_speed_mm_s_q16(&o, 0), 100 * 65536);
    assert_int_equal(odom_wheel_speed_mm_s_q16(&o, 1), -250 * 65536);
    for (int i = 0; i < 10; i++) {
        tick_counts(&o, &in, &now, 1000, -2500);
    }
    assert_int_equal(odom_wheel_speed_mm_s_q16(&o, 0), 100 * 65536);
    /* window of 4 ticks: 3 of 1 mm and one of 2 mm = 5 mm / 40 ms = 125 */
    tick_counts(&o, &in, &now, 2000, 0);
    assert_int_equal(odom_wheel_speed_mm_s_q16(&o, 0), 125 * 65536);
}

static void test_OD_10_stall_after_1s_clear_after_500ms_tracking(void **state)
{
    (void)state;
    odom_t o;
    odom_cfg_t c = default_cfg();
    odom_init(&o, &c, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    uint32_t now = 0U;
    in.cmd_mm_s[1] = 100;
    /* 0.9 mm/s measured < 10 mm/s: low from the first tick at 10 ms */
    for (int i = 0; i < 100; i++) {
        tick_counts(&o, &in, &now, 0, 9);
        assert_int_equal(odom_motor_status(&o) & ODOM_STATUS_STALL, 0);
    }
    tick_counts(&o, &in, &now, 0, 9); /* 1010 ms: 1 s after 10 ms */
    assert_int_equal(odom_motor_status(&o), ODOM_STATUS_STALL);
    /* 10.5 mm/s after the window fills is normal tracking (>= 10 %) */
    for (int i = 0; i < 4; i++) {
        tick_counts(&o, &in, &now, 0, 105);
    }
    /* 4-tick window: k ticks of 105 and 4-k of 9 um over 40 ms reach
     * 10 mm/s only at k = 4 (420 um / 40 ms = 10.5), so tracking starts now */
    assert_true(odom_wheel_speed_mm_s_q16(&o, 1) >= 10 * 65536);
    uint32_t t_first = now;
    while (now < t_first + 490U) {
        tick_counts(&o, &in, &now, 0, 105);
        assert_int_equal(odom_motor_status(&o) & ODOM_STATUS_STALL, ODOM_STATUS_STALL);
    }
    tick_counts(&o, &in, &now, 0, 105);
    assert_int_equal(now, t_first + 500U);
    assert_int_equal(odom_motor_status(&o) & ODOM_STATUS_STALL, 0);
}

static void test_OD_10_stall_from_drive_and_interrupted_tracking(void **state)
{
    (void)state;
    odom_t o;
    odom_cfg_t c = default_cfg();
    odom_init(&o, &c, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    uint32_t now = 0U;
    in.drive_stall[0] = true;
    tick_counts(&o, &in, &now, 0, 0);
    assert_int_equal(odom_motor_status(&o), ODOM_STATUS_STALL);
    in.drive_stall[0] = false;
    /* 300 ms normal, one more drive stall report, then 490 ms: still set */
    for (int i = 0; i < 30; i++) {
        tick_counts(&o, &in, &now, 0, 0);
    }
    in.drive_stall[0] = true;
    tick_counts(&o, &in, &now, 0, 0);
    in.drive_stall[0] = false;
    /* tracking from the first normal tick (330 ms); clear at 830 ms */
    for (int i = 0; i < 50; i++) {
        tick_counts(&o, &in, &now, 0, 0);
        assert_int_equal(odom_motor_status(&o), ODOM_STATUS_STALL);
    }
    tick_counts(&o, &in, &now, 0, 0);
    assert_int_equal(now, 830U);
    assert_int_equal(odom_motor_status(&o), 0);
    /* commanded below 50 mm/s never stalls */
    in.cmd_mm_s[0] = 49;
    for (int i = 0; i < 200; i++) {
        tick_counts(&o, &in, &now, 0, 0);
    }
    assert_int_equal(odom_motor_status(&o), 0);
}

static void test_OD_10_traction_lost_from_wheel_drop(void **state)
{
    (void)state;
    odom_t o;
    odom_cfg_t c = default_cfg();
    odom_init(&o, &c, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    uint32_t now = 0U;
    assert_int_equal(odom_motor_status(&o), 0);
    in.wheel_drop = true;
    tick_counts(&o, &in, &now, 0, 0);
    assert_int_equal(odom_motor_status(&o), ODOM_STATUS_TRACTION_LOST);
    in.wheel_drop = false;
    tick_counts(&o, &in, &now, 0, 0);
    assert_int_equal(odom_motor_status(&o), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_OD_5_sin_cos_abs_error_le_3e_7),
        cmocka_unit_test(test_OD_5_bam_to_deg_q16_exact_relation),
        cmocka_unit_test(test_OD_6_minus_180_reported_as_plus_180),
        cmocka_unit_test(test_OD_11_1_quarter_circle),
        cmocka_unit_test(test_OD_11_2_poll_rate_independence_10_vs_50_hz),
        cmocka_unit_test(test_OD_11_3_straight_1m_reverse),
        cmocka_unit_test(test_OD_11_4_spin_in_place_360),
        cmocka_unit_test(test_OD_11_5_ten_seconds_unpolled_one_answer),
        cmocka_unit_test(test_OD_11_6_counter_wrap_16bit_both_directions),
        cmocka_unit_test(test_OD_11_6_counter_wrap_32bit_both_directions),
        cmocka_unit_test(test_OD_prop_random_10m_drive_vs_exact_model),
        cmocka_unit_test(test_OD_prop_poll_1_10_50_100_hz_same_pose),
        cmocka_unit_test(test_OD_prop_random_default_scale_vs_model),
        cmocka_unit_test(test_OD_6_dx_dy_saturate_at_s32),
        cmocka_unit_test(test_OD_6_rounding_residual_carried_at_100_hz_poll),
        cmocka_unit_test(test_OD_7_timestamp_is_last_tick),
        cmocka_unit_test(test_OD_8_discard_increment_new_session),
        cmocka_unit_test(test_OD_3_default_scale_carries_remainder),
        cmocka_unit_test(test_OD_9_cum_mm_floor_negative_and_s32_wrap),
        cmocka_unit_test(test_OD_1_direction_from_counts_not_command),
        cmocka_unit_test(test_OD_2_rejection_threshold),
        cmocka_unit_test(test_OD_2_fault_three_rejects_in_1s_raise_and_clear_after_5s),
        cmocka_unit_test(test_OD_2_fault_drive_encoder_fault),
        cmocka_unit_test(test_OD_2_fault_commanded_no_counts_with_current),
        cmocka_unit_test(test_KI_8_measured_speed_over_ticks),
        cmocka_unit_test(test_OD_10_stall_after_1s_clear_after_500ms_tracking),
        cmocka_unit_test(test_OD_10_stall_from_drive_and_interrupted_tracking),
        cmocka_unit_test(test_OD_10_traction_lost_from_wheel_drop),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
